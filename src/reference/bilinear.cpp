// Bilinear: the four texels around (s, t) on the nearest level.
#include "reference/reference.h"

namespace batchtex::reference {

void bilinear(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out, float* ds,
              float* dt) noexcept {
    bilinear_at(tex, nearest_level(tex, opt, r), r.s, r.t, opt, out, ds, dt);
}

}  // namespace batchtex::reference
