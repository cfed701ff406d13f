// Aniso: GPU-style probes (the D3D 11.3 rule, as Dr.Jit and SwiftShader do it).
// - Ellipse from the singular values of J in level-0 texels; minor axis raised to
//   major / max_anisotropy (the eccentricity cap).
// - lod = log2(minor) + bias; n = ceil(major / 2^lod) probes, 1..max_anisotropy
//   (fpm::aniso_plan, shared with the kernels).
// - Probes at d = ((i + 0.5) / n - 0.5) * kAnisoSpan pixel steps along the major axis, each
//   a trilinear lookup at lod, weighted exp(-2 d^2) (the sigma = 0.5 px Gaussian pixel
//   filter, as OIIO weighs its probes) and normalised. The span is +-1 pixel step (+-2
//   sigma), not D3D's +-0.5 with equal weights: on the ground plane that cut aniso's RMSE
//   against the truth by 29-32% (0.01653 -> 0.01174 on 1024^2, 0.01399 -> 0.00949 on 2048^2)
//   for the same probe count.
#include <algorithm>
#include <cmath>

#include "batchtex/footprint.h"
#include "plan/footprint_math.h"
#include "reference/reference.h"

namespace batchtex::reference {

void aniso(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out) noexcept {
    const int w = tex.width(), h = tex.height(), nc = tex.nchannels();
    const FootprintEllipse e =
        footprint_ellipse(texel_jacobian(r.dsdx, r.dtdx, r.dsdy, r.dtdy, w, h));
    float lod, nprobes;
    fpm::aniso_plan(fpm::Ellipse<float>{e.major, e.minor, e.dir_u, e.dir_v}, max_anisotropy(opt),
                    opt.lod_bias, std::exp2(opt.lod_bias), tex.nlevels(), lod, nprobes);
    const int n = int(nprobes);

    // Major axis in s, t units, scaled to the probe span.
    const float span_s = e.dir_u * e.major * kAnisoSpan / float(w);
    const float span_t = e.dir_v * e.major * kAnisoSpan / float(h);
    // Reduce first so that offsets are added at full precision (s = 1e7 is s = 0).
    const float s = reduce_coord(r.s, opt.swrap), t = reduce_coord(r.t, opt.twrap);
    float acc[4] = {0, 0, 0, 0}, probe[4], wsum = 0;
    for (int i = 0; i < n; ++i) {
        const float x = (float(i) + 0.5f) / float(n) - 0.5f;
        trilinear_at(tex, lod, s + x * span_s, t + x * span_t, opt, probe);
        const float d = x * kAnisoSpan;
        const float wt = std::exp(-2.0f * d * d);
        for (int c = 0; c < nc; ++c) acc[c] += wt * probe[c];
        wsum += wt;
    }
    for (int c = 0; c < nc; ++c) out[c] = acc[c] / wsum;
}

}  // namespace batchtex::reference
