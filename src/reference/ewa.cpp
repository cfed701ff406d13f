// EWA: the elliptical Gaussian of Greene and Heckbert, on mip levels.
// - Footprint covariance in level-0 texels: Sigma = 0.25 J J^T (a sigma = 0.5 px Gaussian
//   pixel filter), its minor axis raised to major / max_anisotropy keeping the orientation
//   (eigen clamp). At level l it is Sigma / 4^l + 0.25 I: a 0.5-texel reconstruction
//   Gaussian keeps at least one texel under any footprint.
// - Level: lod = log2(minor semi-axis) + bias, so the minor semi-axis is 1-2 texels of
//   level floor(lod); the result blends that level and the next by frac(lod). Levels are
//   measured in their real texels, per axis (split_real_level).
// - Under mirror wrap the footprint is reflected with its centre (reduce_request).
// - Weight exp(-q/2) - exp(-kEwaCutoff), q = x^T Sigma^-1 x, zero past q/2 = kEwaCutoff
//   (the offset makes the weight reach 0 continuously at the cut, as pbrt's table does),
//   normalised by the sum of weights (black wrap texels count with value 0). The cut
//   drops 1.8% of the Gaussian's mass and the offset another 7.3%; the weight's variance
//   is (1 - (1 + c + c^2/2) e^-c) / (1 - (1 + c) e^-c) = 0.839 of Sigma's (c = 4), so the
//   effective filter is a Gaussian-like bump of about 0.92 x the nominal sigma (0.46 px,
//   0.46 texel reconstruction). Scaling Sigma by 1 / 0.839 to make it the nominal 0.5 px
//   was measured against the truth and lost on every scene (RMSE 0.0069 -> 0.0104 on the
//   ground plane, 0.0177 -> 0.0314 on white noise): the sharper filter stays.
// - Texels are visited row by row over the exact span of the cut ellipse; semi-axes are
//   capped (kEwaMaxAxis, kEwaMaxAxisTop) so no input makes the loop run away.
#include <algorithm>
#include <cmath>

#include "batchtex/footprint.h"

#include "base/footprint_math.h"
#include "reference/reference.h"

namespace batchtex::reference {

namespace {

// One EWA pass on a level; s, t already reduced. major/minor are semi-axes in level-0
// texels along (du, dv) and its perpendicular.
// With ds, dt: the result's derivatives in the (reduced) centre s, t, from the weights'
// derivatives, the normaliser's included.
void ewa_level(const MipPyramid& tex, int level, float s, float t, double major, double minor,
               double du, double dv, const TextureOpt& opt, float* out, float* ds, float* dt) {
    const ImageView lv = tex.level(level);
    const int nc = lv.nchannels;
    const double scale = std::ldexp(1.0, -level);
    const double cap = level == tex.nlevels() - 1 ? kEwaMaxAxisTop : kEwaMaxAxis;
    const double a1 = std::min(major * scale, cap), a2 = std::min(minor * scale, cap);
    // Covariance: 0.25 (a1^2 e1 e1^T + a2^2 e2 e2^T) + 0.25 I, with e1 = (du, dv).
    const double l1 = 0.25 * a1 * a1, l2 = 0.25 * a2 * a2;
    // The level's real size differs from the nominal 2^-l scale (75 -> 37): rescale.
    const double rx = double(lv.width) / tex.width() / scale;
    const double ry = double(lv.height) / tex.height() / scale;
    double suu = rx * rx * (l1 * du * du + l2 * dv * dv) + 0.25;
    double svv = ry * ry * (l1 * dv * dv + l2 * du * du) + 0.25;
    double suv = rx * ry * (l1 - l2) * du * dv;
    // An axis that has reached 1 texel while the other has not (the top levels of a
    // 4096x1 texture) has rx or ry up to 2^level, and its span would grow with the
    // texture's aspect ratio (10^5 rows a request). On such an axis (rx > 1 exactly when
    // the level is 1 texel across) the extent is capped as on the 1x1 level, by scaling
    // that axis (S -> D S D: the ellipse stays an ellipse).
    const double vmax = 0.25 * kEwaMaxAxisTop * kEwaMaxAxisTop + 0.25;
    if (rx > 1.0 && suu > vmax) {
        suv *= std::sqrt(vmax / suu);
        suu = vmax;
    }
    if (ry > 1.0 && svv > vmax) {
        suv *= std::sqrt(vmax / svv);
        svv = vmax;
    }
    const double det = suu * svv - suv * suv;
    // Inverse covariance: q = a x^2 + 2 b x y + c y^2.
    const double ia = svv / det, ib = -suv / det, ic = suu / det;
    const double qmax = 2.0 * kEwaCutoff;
    const double kEdgeWeight = std::exp(-kEwaCutoff);

    const double uc = double(s) * lv.width - 0.5, vc = double(t) * lv.height - 0.5;
    const double ext_v = std::sqrt(qmax * svv);
    const int y0 = int(std::ceil(vc - ext_v)), y1 = int(std::floor(vc + ext_v));
    double acc[4] = {0, 0, 0, 0}, wsum = 0;
    // d/duc and d/dvc of the weighted sums and of the weight sum.
    double acc_u[4] = {0, 0, 0, 0}, acc_v[4] = {0, 0, 0, 0}, wsum_u = 0, wsum_v = 0;
    for (int y = y0; y <= y1; ++y) {
        // Span of the row: a x^2 + 2 b y x + c y^2 < qmax.
        const double dy = y - vc;
        const double disc = ib * ib * dy * dy - ia * (ic * dy * dy - qmax);
        if (disc <= 0) continue;
        const double root = std::sqrt(disc);
        const int x0 = int(std::ceil(uc + (-ib * dy - root) / ia));
        const int x1 = int(std::floor(uc + (-ib * dy + root) / ia));
        const int yi = wrap_index(y, lv.height, opt.twrap);
        for (int x = x0; x <= x1; ++x) {
            const double dx = x - uc;
            const double q = ia * dx * dx + 2 * ib * dx * dy + ic * dy * dy;
            const double g = std::exp(-0.5 * q);
            const double w = std::max(0.0, g - kEdgeWeight);
            wsum += w;
            // Where w > 0, dw/duc = -g dq/duc / 2 = g (a dx + b dy) (dx = x - uc), and
            // likewise in vc; 0 where the cut holds w at 0.
            const double wu = w > 0 ? g * (ia * dx + ib * dy) : 0.0,
                         wv = w > 0 ? g * (ib * dx + ic * dy) : 0.0;
            wsum_u += wu, wsum_v += wv;
            const int xi = wrap_index(x, lv.width, opt.swrap);
            if (xi < 0 || yi < 0) continue;
            float texel[4];
            lv.load(xi, yi, texel);
            for (int c = 0; c < nc; ++c) acc[c] += w * texel[c];
            if (ds)
                for (int c = 0; c < nc; ++c) acc_u[c] += wu * texel[c], acc_v[c] += wv * texel[c];
        }
    }
    // Sigma >= 0.25 I, so the texel nearest the centre has q <= 2 < 2 kEwaCutoff: it is
    // always visited and wsum >= e^-1 - e^-4.
    for (int c = 0; c < nc; ++c) out[c] = float(acc[c] / wsum);
    if (!ds) return;
    // d(A / S) = (dA - (A / S) dS) / S, and duc/ds = width, dvc/dt = height.
    for (int c = 0; c < nc; ++c) {
        const double mean = acc[c] / wsum;
        ds[c] = float((acc_u[c] - mean * wsum_u) / wsum * lv.width);
        dt[c] = float((acc_v[c] - mean * wsum_v) / wsum * lv.height);
    }
}

}  // namespace

EwaSetup ewa_setup(const MipPyramid& tex, const TextureOpt& opt, const Request& r) noexcept {
    EwaSetup a;
    // The footprint reflected with its centre under mirror wrap (see aniso).
    a.s = r.s, a.t = r.t;
    Jacobian j = texel_jacobian(r.dsdx, r.dtdx, r.dsdy, r.dtdy, tex.width(), tex.height());
    reduce_request(a.s, a.t, j, opt);
    const FootprintEllipse e = footprint_ellipse(j);
    const fpm::Ellipse<float> fe{e.major, e.minor, e.dir_u, e.dir_v};
    const float max_aniso = max_anisotropy(opt);
    a.major = e.major, a.minor = fpm::ewa_minor(fe, max_aniso), a.du = e.dir_u, a.dv = e.dir_v;
    split_real_level(
        tex, j,
        [&](const Jacobian& k, float, float) {
            const FootprintEllipse ek = footprint_ellipse(k);
            return fpm::minor_lod(fpm::Ellipse<float>{ek.major, ek.minor, ek.dir_u, ek.dir_v},
                                  max_aniso, opt.lod_bias);
        },
        a.level, a.frac);
    return a;
}

void ewa(const MipPyramid& tex, const TextureOpt& opt, const Request& r, float* out, float* ds,
         float* dt) noexcept {
    const EwaSetup a = ewa_setup(tex, opt, r);
    const double major = a.major, minor = a.minor;
    ewa_level(tex, a.level, a.s, a.t, major, minor, a.du, a.dv, opt, out, ds, dt);
    if (a.frac > 0.0f && a.level + 1 < tex.nlevels()) {
        float hi[4], hi_s[4], hi_t[4];
        ewa_level(tex, a.level + 1, a.s, a.t, major, minor, a.du, a.dv, opt, hi,
                  ds ? hi_s : nullptr, ds ? hi_t : nullptr);
        const float f = a.frac;
        for (int c = 0; c < tex.nchannels(); ++c) out[c] = (1 - f) * out[c] + f * hi[c];
        if (ds)
            for (int c = 0; c < tex.nchannels(); ++c) {
                ds[c] = (1 - f) * ds[c] + f * hi_s[c];
                dt[c] = (1 - f) * dt[c] + f * hi_t[c];
            }
    }
    if (!ds) return;
    // The ellipse is centred on the reduced s, t: their slopes.
    const float ks = coord_slope(r.s, opt.swrap), kt = coord_slope(r.t, opt.twrap);
    for (int c = 0; c < tex.nchannels(); ++c) ds[c] = ds[c] * ks, dt[c] = dt[c] * kt;
}

}  // namespace batchtex::reference
