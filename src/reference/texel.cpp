// Texel access under the wrap modes, and the level lookups the filters share.
#include <algorithm>
#include <cmath>

#include "batchtex/footprint.h"

#include "base/footprint_math.h"
#include "reference/reference.h"

namespace batchtex::reference {

float reduce_coord(float s, Wrap w) noexcept {
    return fpm::reduce_coord(s, w, kFarCoord);
}

void reduce_request(float& s, float& t, Jacobian& j, const TextureOpt& opt) noexcept {
    fpm::reduce_request(s, t, j.ux, j.vx, j.uy, j.vy, opt.swrap, opt.twrap, kFarCoord);
}

int wrap_index(int i, int n, Wrap w) noexcept {
    switch (w) {
        case Wrap::Black:
            return (i >= 0 && i < n) ? i : -1;
        case Wrap::Clamp:
            return std::clamp(i, 0, n - 1);
        case Wrap::Periodic:
            return ((i % n) + n) % n;
        case Wrap::Mirror: {
            const int m = ((i % (2 * n)) + 2 * n) % (2 * n);
            return m < n ? m : 2 * n - 1 - m;
        }
    }
    return 0;
}

float max_anisotropy(const TextureOpt& opt) noexcept {
    return opt.anisotropic >= 1.0f ? std::min(opt.anisotropic, kMaxAnisotropy) : 1.0f;
}

void add_texel(const ImageView& lv, int x, int y, const TextureOpt& opt, float w,
               float* acc) noexcept {
    if (w == 0.0f) return;
    const int xi = wrap_index(x, lv.width, opt.swrap), yi = wrap_index(y, lv.height, opt.twrap);
    if (xi < 0 || yi < 0) return;
    float texel[4];  // decoded to linear float, whatever the level's format
    lv.load(xi, yi, texel);
    for (int c = 0; c < lv.nchannels; ++c) acc[c] += w * texel[c];
}

float coord_slope(float s, Wrap w) noexcept {
    return fpm::coord_slope(s, w, kFarCoord);
}

void bilinear_at(const MipPyramid& tex, int level, float s, float t, const TextureOpt& opt,
                 float* out, float* ds, float* dt) noexcept {
    const ImageView lv = tex.level(level);
    const float u = reduce_coord(s, opt.swrap) * lv.width - 0.5f;
    const float v = reduce_coord(t, opt.twrap) * lv.height - 0.5f;
    const float u0 = std::floor(u), v0 = std::floor(v);
    const float fu = u - u0, fv = v - v0;
    const int x = int(u0), y = int(v0);
    for (int c = 0; c < lv.nchannels; ++c) out[c] = 0.0f;
    add_texel(lv, x, y, opt, (1 - fu) * (1 - fv), out);
    add_texel(lv, x + 1, y, opt, fu * (1 - fv), out);
    add_texel(lv, x, y + 1, opt, (1 - fu) * fv, out);
    add_texel(lv, x + 1, y + 1, opt, fu * fv, out);
    if (!ds) return;
    // The weights' derivatives in s and t: du/ds = width times the reduction's slope.
    const float ks = float(lv.width) * coord_slope(s, opt.swrap),
                kt = float(lv.height) * coord_slope(t, opt.twrap);
    for (int c = 0; c < lv.nchannels; ++c) ds[c] = dt[c] = 0.0f;
    add_texel(lv, x, y, opt, -(1 - fv) * ks, ds);
    add_texel(lv, x + 1, y, opt, (1 - fv) * ks, ds);
    add_texel(lv, x, y + 1, opt, -fv * ks, ds);
    add_texel(lv, x + 1, y + 1, opt, fv * ks, ds);
    add_texel(lv, x, y, opt, -(1 - fu) * kt, dt);
    add_texel(lv, x + 1, y, opt, -fu * kt, dt);
    add_texel(lv, x, y + 1, opt, (1 - fu) * kt, dt);
    add_texel(lv, x + 1, y + 1, opt, fu * kt, dt);
}

void trilinear_at(const MipPyramid& tex, int level, float frac, float s, float t,
                  const TextureOpt& opt, float* out, float* ds, float* dt) noexcept {
    bilinear_at(tex, level, s, t, opt, out, ds, dt);
    if (frac > 0.0f && level + 1 < tex.nlevels()) {
        float hi[4], hi_ds[4], hi_dt[4];
        bilinear_at(tex, level + 1, s, t, opt, hi, ds ? hi_ds : nullptr, ds ? hi_dt : nullptr);
        for (int c = 0; c < tex.nchannels(); ++c) out[c] = (1 - frac) * out[c] + frac * hi[c];
        if (ds)
            for (int c = 0; c < tex.nchannels(); ++c) {
                ds[c] = (1 - frac) * ds[c] + frac * hi_ds[c];
                dt[c] = (1 - frac) * dt[c] + frac * hi_dt[c];
            }
    }
}

int nearest_level(const MipPyramid& tex, const TextureOpt& opt, const Request& r) noexcept {
    if (!opt.mipmap) return 0;
    const Jacobian j = texel_jacobian(r.dsdx, r.dtdx, r.dsdy, r.dtdy, tex.width(), tex.height());
    return int(fpm::nearest_level(
        level_of_detail(j, resolved_norm(opt.filter, opt.norm), opt.lod_bias), tex.nlevels()));
}

}  // namespace batchtex::reference
