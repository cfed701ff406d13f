// Bicubic: the Catmull-Rom spline (interpolating, a = -0.5) over the 4x4 texels around
// (s, t) on the nearest level. It reproduces texel values at texel centres and overshoots
// a little at edges (it can leave [0, 1] by up to ~12.5% of a step).
#include <cmath>

#include "reference/reference.h"

namespace batchtex::reference {

namespace {
void catmull_rom_weights(float f, float w[4]) {
    const float f2 = f * f, f3 = f2 * f;
    w[0] = 0.5f * (-f3 + 2 * f2 - f);
    w[1] = 0.5f * (3 * f3 - 5 * f2 + 2);
    w[2] = 0.5f * (-3 * f3 + 4 * f2 + f);
    w[3] = 0.5f * (f3 - f2);
}
}  // namespace

void bicubic(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out) noexcept {
    const ImageView lv = tex.level(nearest_level(tex, opt, r));
    const float u = reduce_coord(r.s, opt.swrap) * lv.width - 0.5f;
    const float v = reduce_coord(r.t, opt.twrap) * lv.height - 0.5f;
    const float u0 = std::floor(u), v0 = std::floor(v);
    float wu[4], wv[4];
    catmull_rom_weights(u - u0, wu);
    catmull_rom_weights(v - v0, wv);
    for (int c = 0; c < lv.nchannels; ++c) out[c] = 0.0f;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i)
            add_texel(lv, int(u0) - 1 + i, int(v0) - 1 + j, opt, wu[i] * wv[j], out);
}

}  // namespace batchtex::reference
