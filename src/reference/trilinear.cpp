// Trilinear: bilinear on the two levels around the level of detail, blended linearly in
// lod (from level 0 up: no jump at lod = 1). lod <= 0 is bilinear on level 0.
#include "batchtex/footprint.h"
#include "reference/reference.h"

namespace batchtex::reference {

void trilinear(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out) noexcept {
    const Jacobian j = texel_jacobian(r.dsdx, r.dtdx, r.dsdy, r.dtdy, tex.width(), tex.height());
    trilinear_at(tex, level_of_detail(j, opt.norm, opt.lod_bias), r.s, r.t, opt, out);
}

}  // namespace batchtex::reference
