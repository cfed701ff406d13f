// Trilinear: bilinear on the two levels around the level of detail, blended linearly in
// lod (from level 0 up: no jump at lod = 1). lod <= 0 is bilinear on level 0. The levels
// are chosen with their real sizes (a 255-texel axis has 127, 63, ..., 1: texels up to 2x
// the nominal 2^l), per axis: split_real_level.
#include "batchtex/footprint.h"

#include "reference/reference.h"

namespace batchtex::reference {

void trilinear_level(const MipPyramid& tex, const TextureOpt& opt, const Request& r, int& level,
                     float& frac) noexcept {
    const Jacobian j = texel_jacobian(r.dsdx, r.dtdx, r.dsdy, r.dtdy, tex.width(), tex.height());
    split_real_level(
        tex, j,
        [&](const Jacobian& k, float, float) {
            return level_of_detail(k, resolved_norm(opt.filter, opt.norm), opt.lod_bias);
        },
        level, frac);
}

void trilinear(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out,
               float* ds, float* dt) noexcept {
    int level;
    float frac;
    trilinear_level(tex, opt, r, level, frac);
    // The level and blend depend on the Jacobian only: the derivative blends the two
    // levels' bilinear derivatives.
    trilinear_at(tex, level, frac, r.s, r.t, opt, out, ds, dt);
}

}  // namespace batchtex::reference
