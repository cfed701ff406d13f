// Bilinear: the four texels around (s, t) on the nearest level.
#include "reference/reference.h"

namespace batchtex::reference {

void bilinear(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out) noexcept {
    bilinear_at(tex, nearest_level(tex, opt, r), r.s, r.t, opt, out);
}

}  // namespace batchtex::reference
