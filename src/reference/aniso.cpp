// Aniso: GPU-style probes (the D3D 11.3 rule, as Dr.Jit and SwiftShader do it).
// - Ellipse from the singular values of J in level-0 texels; minor axis raised to
//   major / max_anisotropy (the eccentricity cap).
// - lod = log2(minor) + bias; n = ceil(major / 2^lod) probes, 1..max_anisotropy
//   (fpm::aniso_plan, shared with the kernels).
// - Probes at ((i + 0.5) / n - 0.5) * kAnisoSpan pixel steps along the major axis, equal
//   weights, each a trilinear lookup at lod. The span is sqrt(3) pixel steps, not D3D's 1,
//   so the probe set has the variance of the sigma = 0.5 px Gaussian pixel filter.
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
    float acc[4] = {0, 0, 0, 0}, probe[4];
    for (int i = 0; i < n; ++i) {
        const float x = (float(i) + 0.5f) / float(n) - 0.5f;
        trilinear_at(tex, lod, s + x * span_s, t + x * span_t, opt, probe);
        for (int c = 0; c < nc; ++c) acc[c] += probe[c];
    }
    for (int c = 0; c < nc; ++c) out[c] = acc[c] / float(n);
}

}  // namespace batchtex::reference
