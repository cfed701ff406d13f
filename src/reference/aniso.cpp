// Aniso: GPU-style probes (the D3D 11.3 rule, as Dr.Jit and SwiftShader do it).
// - Ellipse from the singular values of J in level-0 texels; minor axis raised to
//   major / max_anisotropy (the eccentricity cap).
// - lod = log2(minor) + bias; n = ceil(major / 2^lod) probes, 1..max_anisotropy
//   (fpm::aniso_plan, shared with the kernels). With the real level sizes: the level is
//   chosen by the minor axis of J in each level's texels (split_real_level), and the count
//   from J in the chosen level's texels.
// - Under mirror wrap the footprint is reflected with the centre (reduce_request), so a
//   request in an odd tile probes along the mirrored line.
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
    // Reduce first so that offsets are added at full precision (s = 1e7 is s = 0), and
    // reflect the footprint with the centre: in a mirrored tile the probe line is mirrored.
    float s = r.s, t = r.t;
    Jacobian j = texel_jacobian(r.dsdx, r.dtdx, r.dsdy, r.dtdy, w, h);
    reduce_request(s, t, j, opt);
    const FootprintEllipse e = footprint_ellipse(j);
    const float max_aniso = max_anisotropy(opt);
    // The probes' level from the real level sizes, and their count from the footprint in
    // that level's texels (J with its axes scaled by the level's level_scale: J itself
    // where levels have their nominal sizes).
    int level;
    float frac;
    split_real_level(tex, j, [&](const Jacobian& k) {
        const FootprintEllipse ek = footprint_ellipse(k);
        return fpm::minor_lod(fpm::Ellipse<float>{ek.major, ek.minor, ek.dir_u, ek.dir_v}, max_aniso,
                              opt.lod_bias);
    }, level, frac);
    const float ks = fpm::level_scale(w, level, tex.nlevels()), kt = fpm::level_scale(h, level, tex.nlevels());
    const FootprintEllipse el = footprint_ellipse(Jacobian{j.ux * ks, j.vx * kt, j.uy * ks, j.vy * kt});
    float lod_unused, nprobes;
    fpm::aniso_plan(fpm::Ellipse<float>{el.major, el.minor, el.dir_u, el.dir_v}, max_aniso, opt.lod_bias,
                    std::exp2(opt.lod_bias), tex.nlevels(), lod_unused, nprobes);
    const int n = int(nprobes);

    // Major axis in s, t units, scaled to the probe span.
    const float span_s = e.dir_u * e.major * kAnisoSpan / float(w);
    const float span_t = e.dir_v * e.major * kAnisoSpan / float(h);
    float acc[4] = {0, 0, 0, 0}, probe[4], wsum = 0;
    for (int i = 0; i < n; ++i) {
        const float x = (float(i) + 0.5f) / float(n) - 0.5f;
        trilinear_at(tex, level, frac, s + x * span_s, t + x * span_t, opt, probe);
        const float d = x * kAnisoSpan;
        const float wt = std::exp(-2.0f * d * d);
        for (int c = 0; c < nc; ++c) acc[c] += wt * probe[c];
        wsum += wt;
    }
    for (int c = 0; c < nc; ++c) out[c] = acc[c] / wsum;
}

}  // namespace batchtex::reference
