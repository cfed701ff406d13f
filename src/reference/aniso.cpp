// Aniso: probes along the ellipse's major axis whose weighted sum has the covariance of the
// truth's Gaussian pixel filter, 0.25 J J^T (on top of level 0's bilinear tent).
// - Ellipse from the singular values of J in level-0 texels; minor axis raised to
//   major / max_anisotropy (the eccentricity cap).
// - Each probe blurs like the minor axis in every direction: its texel size is
//   sqrt(minor^2 + 1) level-0 texels times 2^bias (a level-l trilinear probe blurs by
//   4^l / 4 - 1/12 texel^2 per axis, the truth by minor^2 / 4 + 1/6), raised where the
//   line would need more than fpm::aniso_max_probes (2 max_anisotropy) probes one such
//   texel apart. The level and the blend toward the next come from that size in each
//   level's real texels (split_real_level), the counts from the footprint in the chosen
//   level's texels.
// - The line adds the rest along the major axis: a standard deviation of
//   sd = 0.5 sqrt(major^2 - minor^2) texels. On each of the two levels, n bilinear probes
//   at x_i = (i + 0.5) / n - 0.5 of a line sd / std_n long, weighted exp(-8 x^2) (a
//   Gaussian of a quarter of the line, cut at +-2 sigma), std_n being the standard
//   deviation of those n weighted positions (fpm::aniso_line_table): the probes spread
//   by sd exactly, whatever n. n is the least count that keeps neighbours at most one
//   texel of their level apart, on the lower level and on the upper (about half as many
//   there), so content at a level's Nyquist limit averages out instead of aliasing; at
//   the cap of 2 max_anisotropy probes the lower level's are up to one probe texel apart.
//   The two levels' means are blended by the lod's fraction.
// - So a magnified footprint is blurred as the truth blurs it too (a few probes on
//   level 0, blended a little toward level 1), and an isotropic one is one trilinear
//   probe.
// - Under mirror wrap the footprint is reflected with the centre (reduce_request), so a
//   request in an odd tile probes along the mirrored line.
// (fpm::aniso_plan and fpm::AnisoWalk hold these decisions, shared with the kernels.)
#include <algorithm>
#include <cmath>

#include "batchtex/footprint.h"

#include "base/footprint_math.h"
#include "reference/reference.h"

namespace batchtex::reference {

namespace {
fpm::Ellipse<float> fpm_ellipse(const Jacobian& j) {
    const FootprintEllipse e = footprint_ellipse(j);
    return {e.major, e.minor, e.dir_u, e.dir_v};
}

// n bilinear probes on one level along the major axis (du, dv), spread by sd level-0
// texels: a line of sd / std_n texels, positions x_i = (i + 0.5) / n - 0.5 of it, weights
// exp(-8 x_i^2) (both by fpm::AnisoWalk), normalised. With ds, dt: the derivatives in the
// centre (s, t), the probes moving with it: the weighted mean of the probes' bilinear
// derivatives.
void probe_line(const MipPyramid& tex, int level, int n, float sd, const fpm::Ellipse<float>& e,
                float s, float t, const TextureOpt& opt, float* out, float* ds, float* dt) {
    const fpm::AnisoLineRow& line = fpm::aniso_line_table().row[n];
    const float length = sd * line.inv_std;
    const float line_s = e.du * length / float(tex.width()),
                line_t = e.dv * length / float(tex.height());
    // The sum in double, as ewa's: finite probes near FLT_MAX must not overflow it.
    double acc[4] = {0, 0, 0, 0}, acc_s[4] = {0, 0, 0, 0}, acc_t[4] = {0, 0, 0, 0}, wsum = 0;
    float probe[4], probe_s[4], probe_t[4];
    fpm::AnisoWalk<float> walk = fpm::aniso_walk(float(n), line.w0, line.r0, line.q);
    for (int i = 0; i < n; ++i, walk.step()) {
        bilinear_at(tex, level, s + walk.x * line_s, t + walk.x * line_t, opt, probe,
                    ds ? probe_s : nullptr, ds ? probe_t : nullptr);
        for (int c = 0; c < tex.nchannels(); ++c) acc[c] += double(walk.w) * probe[c];
        if (ds)
            for (int c = 0; c < tex.nchannels(); ++c) {
                acc_s[c] += double(walk.w) * probe_s[c];
                acc_t[c] += double(walk.w) * probe_t[c];
            }
        wsum += walk.w;
    }
    for (int c = 0; c < tex.nchannels(); ++c) out[c] = float(acc[c] / wsum);
    if (ds)
        for (int c = 0; c < tex.nchannels(); ++c) {
            ds[c] = float(acc_s[c] / wsum);
            dt[c] = float(acc_t[c] / wsum);
        }
}
}  // namespace

AnisoSetup aniso_setup(const MipPyramid& tex, const TextureOpt& opt, const Request& r) noexcept {
    const int w = tex.width(), h = tex.height();
    AnisoSetup a;
    // Reduce first so that offsets are added at full precision (s = 1e7 is s = 0), and
    // reflect the footprint with the centre: in a mirrored tile the probe line is mirrored.
    a.s = r.s, a.t = r.t;
    Jacobian j = texel_jacobian(r.dsdx, r.dtdx, r.dsdy, r.dtdy, w, h);
    reduce_request(a.s, a.t, j, opt);
    const fpm::Ellipse<float> e = fpm_ellipse(j);
    a.major = e.major, a.minor = e.minor, a.du = e.du, a.dv = e.dv;
    const float max_aniso = max_anisotropy(opt), exp2_bias = std::exp2(opt.lod_bias);
    // The probes' level from the real level sizes, and their count from the footprint in
    // that level's texels (J with its axes scaled by the level's level_scale: J itself
    // where levels have their nominal sizes).
    split_real_level(
        tex, j,
        [&](const Jacobian& k, float ks, float kt) {
            const fpm::Ellipse<float> ek = fpm_ellipse(k);
            return fpm::aniso_lod(ek, max_aniso, exp2_bias, fpm::aniso_tent2(ek, ks, kt));
        },
        a.level, a.frac);
    const float ks = fpm::level_scale(w, a.level, tex.nlevels()),
                kt = fpm::level_scale(h, a.level, tex.nlevels());
    const fpm::Ellipse<float> el =
        fpm_ellipse(Jacobian{j.ux * ks, j.vx * kt, j.uy * ks, j.vy * kt});
    fpm::aniso_plan(el, max_aniso, exp2_bias, fpm::aniso_tent2(el, ks, kt), tex.nlevels(),
                    std::ldexp(1.0f, a.level + 1), a.lower, a.upper);
    a.sd = fpm::aniso_line_sd(e, max_aniso);
    return a;
}

void aniso(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out, float* ds,
           float* dt) noexcept {
    const AnisoSetup a = aniso_setup(tex, opt, r);
    const fpm::Ellipse<float> e{a.major, a.minor, a.du, a.dv};
    probe_line(tex, a.level, int(a.lower), a.sd, e, a.s, a.t, opt, out, ds, dt);
    if (a.frac > 0.0f && a.level + 1 < tex.nlevels()) {
        float hi[4], hi_s[4], hi_t[4];
        probe_line(tex, a.level + 1, int(a.upper), a.sd, e, a.s, a.t, opt, hi, ds ? hi_s : nullptr,
                   ds ? hi_t : nullptr);
        for (int c = 0; c < tex.nchannels(); ++c) out[c] = (1 - a.frac) * out[c] + a.frac * hi[c];
        if (ds)
            for (int c = 0; c < tex.nchannels(); ++c) {
                ds[c] = (1 - a.frac) * ds[c] + a.frac * hi_s[c];
                dt[c] = (1 - a.frac) * dt[c] + a.frac * hi_t[c];
            }
    }
    if (!ds) return;
    // The probes are placed around the reduced centre: its slope in s and t.
    const float ks = coord_slope(r.s, opt.swrap), kt = coord_slope(r.t, opt.twrap);
    for (int c = 0; c < tex.nchannels(); ++c) ds[c] = ds[c] * ks, dt[c] = dt[c] * kt;
}

}  // namespace batchtex::reference
