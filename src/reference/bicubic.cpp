// Bicubic: the Catmull-Rom spline (interpolating, a = -0.5) over the 4x4 texels around
// (s, t) on the nearest level. It reproduces texel values at texel centres and overshoots
// at edges: by 2/27 (7.4%) of a step edge's height on each side (the weight f^2 (f - 1) / 2
// at f = 2/3). The most texels in [0, 1] can give is 9/32 outside it (1/8 per axis:
// 9/8 x 9/8 + 1/8 x 1/8 = 41/32 at f = 1/2, texels 1 where both weights have one sign).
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
// The weights' derivatives in f.
void catmull_rom_slopes(float f, float w[4]) {
    const float f2 = f * f;
    w[0] = 0.5f * (-3 * f2 + 4 * f - 1);
    w[1] = 0.5f * (9 * f2 - 10 * f);
    w[2] = 0.5f * (-9 * f2 + 8 * f + 1);
    w[3] = 0.5f * (3 * f2 - 2 * f);
}
}  // namespace

void bicubic(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out, float* ds,
             float* dt) noexcept {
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
    if (!ds) return;
    float du[4], dv[4];
    catmull_rom_slopes(u - u0, du);
    catmull_rom_slopes(v - v0, dv);
    const float ks = float(lv.width) * coord_slope(r.s, opt.swrap),
                kt = float(lv.height) * coord_slope(r.t, opt.twrap);
    for (int c = 0; c < lv.nchannels; ++c) ds[c] = dt[c] = 0.0f;
    for (int j = 0; j < 4; ++j)
        for (int i = 0; i < 4; ++i) {
            const int x = int(u0) - 1 + i, y = int(v0) - 1 + j;
            add_texel(lv, x, y, opt, du[i] * ks * wv[j], ds);
            add_texel(lv, x, y, opt, wu[i] * dv[j] * kt, dt);
        }
}

}  // namespace batchtex::reference
