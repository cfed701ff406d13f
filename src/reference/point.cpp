// Point: the texel under (s, t) on the nearest level.
#include <cmath>

#include "reference/reference.h"

namespace batchtex::reference {

void point(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out, float* ds,
           float* dt) noexcept {
    const ImageView lv = tex.level(nearest_level(tex, opt, r));
    const int x = int(std::floor(reduce_coord(r.s, opt.swrap) * lv.width));
    const int y = int(std::floor(reduce_coord(r.t, opt.twrap) * lv.height));
    for (int c = 0; c < lv.nchannels; ++c) out[c] = 0.0f;
    add_texel(lv, x, y, opt, 1.0f, out);
    // Piecewise constant: the derivative is 0 wherever it exists.
    if (ds)
        for (int c = 0; c < lv.nchannels; ++c) ds[c] = dt[c] = 0.0f;
}

}  // namespace batchtex::reference
