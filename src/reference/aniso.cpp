// Aniso: probes along the ellipse's major axis, each a trilinear lookup.
// - Ellipse from the singular values of J in level-0 texels; minor axis raised to
//   major / max_anisotropy (the eccentricity cap).
// - The probes' texel size is the minor axis times 2^bias (lod = its log2), raised where
//   needed so that at most fpm::aniso_max_probes (2 max_anisotropy) probes lie at most
//   one texel of it apart; cover = major / that size. With the real level sizes: the level
//   is chosen from that lod of J in each level's texels (split_real_level), and the count
//   and span from J in the chosen level's texels.
// - Under mirror wrap the footprint is reflected with the centre (reduce_request), so a
//   request in an odd tile probes along the mirrored line.
// - n = ceil(span * cover) probes at d = ((i + 0.5) / n - 0.5) * span pixel steps along the
//   major axis, span = kAnisoSpan sqrt(1 - 1 / cover^2) (+-1 px for long footprints), so
//   neighbours are at most one probe texel apart and content at the probe level's Nyquist
//   limit averages out instead of aliasing (probes two texels apart passed it at full
//   amplitude). An isotropic footprint is one probe: trilinear.
// - Weights exp(-8 x^2), x = d / span in (-1/2, 1/2): a Gaussian of sigma = span / 4 =
//   0.5 sqrt(1 - 1 / cover^2) px truncated at +-2 sigma, normalised. With the probe's own
//   blur (0.5 texel: 0.5 / cover px along the major axis) the variances add up to the
//   0.5 px Gaussian pixel filter of the truth (less the truncation: the cut Gaussian's
//   standard deviation is 0.88 sigma). OIIO weighs its 2 aspect - 1 probes exp(-2 x^2)
//   over a wider line (sigma about 0.8-1 px).
// (fpm::aniso_plan holds these decisions, shared with the kernels.)
#include <algorithm>
#include <cmath>

#include "batchtex/footprint.h"

#include "base/footprint_math.h"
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
    const float max_aniso = max_anisotropy(opt), exp2_bias = std::exp2(opt.lod_bias);
    // The probes' level from the real level sizes, and their count and span from the
    // footprint in that level's texels (J with its axes scaled by the level's level_scale:
    // J itself where levels have their nominal sizes).
    int level;
    float frac;
    split_real_level(
        tex, j,
        [&](const Jacobian& k) {
            const FootprintEllipse ek = footprint_ellipse(k);
            return fpm::aniso_lod(fpm::Ellipse<float>{ek.major, ek.minor, ek.dir_u, ek.dir_v},
                                  max_aniso, exp2_bias);
        },
        level, frac);
    const float ks = fpm::level_scale(w, level, tex.nlevels()),
                kt = fpm::level_scale(h, level, tex.nlevels());
    const FootprintEllipse el =
        footprint_ellipse(Jacobian{j.ux * ks, j.vx * kt, j.uy * ks, j.vy * kt});
    float lod_unused, nprobes, span;
    fpm::aniso_plan(fpm::Ellipse<float>{el.major, el.minor, el.dir_u, el.dir_v}, max_aniso,
                    exp2_bias, tex.nlevels(), lod_unused, nprobes, span);
    const int n = int(nprobes);

    // Major axis in s, t units, scaled to the probe span.
    const float span_s = e.dir_u * e.major * span / float(w);
    const float span_t = e.dir_v * e.major * span / float(h);
    // The sum in double, as ewa's: finite probes near FLT_MAX must not overflow it.
    double acc[4] = {0, 0, 0, 0}, wsum = 0;
    float probe[4];
    for (int i = 0; i < n; ++i) {
        const float x = (float(i) + 0.5f) / float(n) - 0.5f;
        trilinear_at(tex, level, frac, s + x * span_s, t + x * span_t, opt, probe);
        const float wt = std::exp(-8.0f * x * x);
        for (int c = 0; c < nc; ++c) acc[c] += double(wt) * probe[c];
        wsum += wt;
    }
    for (int c = 0; c < nc; ++c) out[c] = float(acc[c] / wsum);
}

}  // namespace batchtex::reference
