// EnvDistribution: the tables (built in double), and one dispatch per call to the scalar
// reference or an ISA's kernels, oneTBB over fixed chunks.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "batchtex/env_sampling.h"

#include "base/env_tables.h"
#include "base/isa_check.h"
#include "base/parallel.h"
#include "env/env_impl.h"
#include "kernels/kernels.h"
#include "reference/env_sample.h"

namespace batchtex {

const char* env_method_name(EnvSampleMethod m) noexcept {
    return m == EnvSampleMethod::Cdf ? "cdf" : "alias";
}

EnvSampleMethod parse_env_method(std::string_view name) {
    if (name == "alias") return EnvSampleMethod::Alias;
    if (name == "cdf") return EnvSampleMethod::Cdf;
    throw Error("unknown sampling method '" + std::string(name) + "' (expected alias or cdf)");
}

namespace {

constexpr size_t kChunk = 4096;  // a multiple of every SIMD width

// Weight of one pixel (luminance, sanitised), counting what it found.
double pixel_luminance(const float* p, int nc, EnvBuildStats& st) {
    double c[3];
    bool nan = false, inf = false;
    for (int k = 0; k < 3; ++k) {
        const float v = p[nc >= 3 ? k : 0];
        if (std::isnan(v)) nan = true;
        if (v == INFINITY) inf = true;
        c[k] = v == INFINITY ? double(FLT_MAX) : double(v);
    }
    if (nan) {
        ++st.nan;
        return 0;
    }
    if (inf) ++st.inf;
    const double y = nc >= 3 ? 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2] : c[0];
    if (y < 0) {
        ++st.negative;
        return 0;
    }
    return y;  // (-Inf in one channel, +Inf in another: -inf + inf cannot occur, clamped)
}

// Walker/Vose alias table in double from unnormalised weights (the robust recipe: scale by
// n / sum, update the large entry as (large + small) - 1, leftovers keep themselves).
void build_alias(const std::vector<double>& w, double sum, std::vector<uint32_t>& table) {
    const size_t n = w.size();
    table.assign(2 * n, 0);
    std::vector<double> scaled(n);
    std::vector<uint32_t> small, large;
    size_t heaviest = 0;
    for (size_t i = 0; i < n; ++i) {
        scaled[i] = w[i] * (double(n) / sum);
        (scaled[i] < 1 ? small : large).push_back(uint32_t(i));
        if (w[i] > w[heaviest]) heaviest = i;
        table[2 * i] = UINT32_MAX;  // full threshold, alias = self
        table[2 * i + 1] = uint32_t(i);
    }
    while (!small.empty() && !large.empty()) {
        const uint32_t l = small.back(), g = large.back();
        small.pop_back();
        // Keep probability as a 32-bit threshold (coin < thr): 0 for weight 0, never 2^32.
        const double q = std::ldexp(scaled[l], 32);
        table[2 * size_t(l)] = q >= 4294967295.0 ? UINT32_MAX : uint32_t(std::nearbyint(q));
        table[2 * size_t(l) + 1] = g;
        scaled[g] = (scaled[g] + scaled[l]) - 1;
        if (scaled[g] < 1) {
            large.pop_back();
            small.push_back(g);
        }
    }
    // Leftovers (rounding): they keep themselves; one of weight 0 (cannot happen with a
    // double build, but never let it be returned) goes to the heaviest pixel.
    for (uint32_t l : small)
        if (w[l] == 0) table[2 * size_t(l)] = 0, table[2 * size_t(l) + 1] = uint32_t(heaviest);
}

// A cdf over bins of weight w (double, cumulative), 0 .. 1 exactly at the ends.
void build_cdf(const double* w, size_t bins, double* cdf) {
    cdf[0] = 0;
    for (size_t i = 0; i < bins; ++i) cdf[i + 1] = cdf[i] + w[i];
    const double total = cdf[bins];
    for (size_t i = 1; i <= bins; ++i) cdf[i] = total > 0 ? cdf[i] / total : double(i) / bins;
    cdf[bins] = 1;
    // A bin of weight 0 must stay empty after the division.
    for (size_t i = 0; i < bins; ++i)
        if (w[i] == 0) cdf[i + 1] = cdf[i];
    cdf[bins] = 1;
}

// A cdf of `bins` bins as the kernels' integer thresholds (env_tables.h): p words (p the
// power of two >= bins) from thr, and the bin that u = 2^32 - 1 takes.
uint32_t build_thresholds(const double* cdf, uint32_t bins, uint32_t p, uint32_t* thr) {
    uint32_t last = bins - 1;
    for (uint32_t j = 1; j < p; ++j) {
        const double c = j < bins ? std::ceil(std::ldexp(cdf[j], 32)) : 4294967296.0;
        if (c >= 4294967296.0 && last == bins - 1 && j < bins) last = j - 1;
        thr[j - 1] = c >= 4294967295.0 ? UINT32_MAX : uint32_t(c);
    }
    thr[p - 1] = UINT32_MAX;
    return last;
}

uint32_t pow2_at_least(uint32_t n) {
    uint32_t p = 1;
    while (p < n) p *= 2;
    return p;
}

}  // namespace

EnvDistribution::EnvDistribution(const EnvMap& map, const EnvDistributionOptions& options)
    : impl_(std::make_unique<Impl>()) {
    Impl& m = *impl_;
    detail::EnvTables& t = m.t;
    if (map.nfaces() == 0 || map.width() < 1 || map.height() < 1)
        throw Error("environment sampling: empty map");
    t.cube = map.layout() == EnvLayout::Cube;
    const uint64_t w = uint64_t(map.width()), h = uint64_t(map.height());
    const uint64_t n = t.cube ? 6 * w * w : w * h;
    if (n >= (uint64_t(1) << 31))
        throw Error("environment sampling: map of " + std::to_string(n) +
                    " pixels (at most 2^31 - 1)");
    t.n = uint32_t(n);
    t.width = uint32_t(w);
    t.height = t.cube ? uint32_t(6 * w) : uint32_t(h);
    const int nc = map.nchannels();
    t.rad_channels = nc >= 3 ? 3 : 1;
    m.radiance.resize(size_t(n) * t.rad_channels + 3);  // + 3: a 16-byte load at any pixel

    // Weights = luminance x exact solid angle, in double.
    EnvBuildStats& st = m.stats;
    st.pixels = n;
    std::vector<double> lum(n), weight(n);
    m.solid_angle.resize(n);
    for (uint32_t row = 0; row < t.height; ++row) {
        const float* src = t.cube ? map.face(int(row / w)).level(0).texel(0, int(row % w))
                                  : map.face(0).level(0).texel(0, int(row));
        for (uint32_t col = 0; col < t.width; ++col) {
            const size_t k = size_t(row) * w + col;
            m.solid_angle[k] = t.cube ? cube_texel_solid_angle(int(col), int(row % w), int(w))
                                      : latlong_pixel_solid_angle(int(row), int(w), int(h));
            const float* p = src + size_t(col) * nc;
            lum[k] = pixel_luminance(p, nc, st);
            for (int c = 0; c < t.rad_channels; ++c) m.radiance[k * t.rad_channels + c] = p[c];
        }
    }
    // Compensated (Neumaier) sum: a sun next to a dim sky must not stall the additions.
    auto compensated_sum = [](const std::vector<double>& v) {
        double s = 0, c = 0;
        for (double x : v) {
            const double tt = s + x;
            c += std::fabs(s) >= std::fabs(x) ? (s - tt) + x : (x - tt) + s;
            s = tt;
        }
        return s + c;
    };
    for (size_t k = 0; k < n; ++k) weight[k] = lum[k] * m.solid_angle[k];
    double sum = compensated_sum(weight);
    if (!(sum > 0) || !std::isfinite(sum)) {
        // Black (or, with +Inf clamped, impossible overflow): uniform over solid angle.
        st.black = !(sum > 0);
        for (size_t k = 0; k < n; ++k) lum[k] = 1, weight[k] = m.solid_angle[k];
        sum = compensated_sum(weight);
    }
    st.integral = st.black ? 0 : sum;
    if (options.mis_compensation && !st.black) {
        double solid = 0;
        for (double a : m.solid_angle) solid += a;
        const double mean = sum / solid;
        std::vector<double> lc(n), wc(n);
        for (size_t k = 0; k < n; ++k) {
            lc[k] = std::max(lum[k] - mean, 0.0);
            wc[k] = lc[k] * m.solid_angle[k];
        }
        const double sc = compensated_sum(wc);
        if (sc > 0) {
            lum.swap(lc), weight.swap(wc), sum = sc;
            st.compensated = true;
        }
    }
    m.prob.resize(n);
    m.pdf.resize(n);
    for (size_t k = 0; k < n; ++k) {
        m.pdf[k] = float(lum[k] / sum);
        // A pixel whose float pdf underflows to 0 (next to a huge one: +Inf clamped to
        // FLT_MAX) must not be sampled either (the cdf method's u = 0 finds the first bin
        // of any positive weight): weight 0. What it takes off the sum is below double
        // rounding (weight / sum < 2^-149 x 4 pi).
        if (weight[k] > 0 && !(m.pdf[k] > 0.0f)) weight[k] = 0, lum[k] = 0, m.pdf[k] = 0.0f;
        if (weight[k] == 0) ++st.zero;
        m.prob[k] = weight[k] / sum;
    }
    {
        std::vector<uint32_t> two;
        build_alias(weight, sum, two);
        constexpr int kS = detail::EnvTables::kAliasStride;
        m.alias.resize(size_t(n) * kS);
        for (size_t k = 0; k < n; ++k) {
            const uint32_t a = two[2 * k + 1];
            m.alias[kS * k] = two[2 * k];
            m.alias[kS * k + 1] = a;
            std::memcpy(&m.alias[kS * k + 2], &m.pdf[k], 4);
            std::memcpy(&m.alias[kS * k + 3], &m.pdf[a], 4);
        }
    }

    // CDF method: marginal over rows, conditional per row (both in double).
    std::vector<double> row_w(t.height);
    m.col_cdf.resize(size_t(t.height) * (t.width + 1));
    for (uint32_t row = 0; row < t.height; ++row) {
        const double* wr = weight.data() + size_t(row) * t.width;
        double s = 0;
        for (uint32_t col = 0; col < t.width; ++col) s += wr[col];
        row_w[row] = s;
        build_cdf(wr, t.width, m.col_cdf.data() + size_t(row) * (t.width + 1));
    }
    m.row_cdf.resize(t.height + 1);
    build_cdf(row_w.data(), t.height, m.row_cdf.data());
    t.row_p = pow2_at_least(t.height);
    t.col_p = pow2_at_least(t.width);
    m.row_thr.resize(t.row_p);
    t.row_last = build_thresholds(m.row_cdf.data(), t.height, t.row_p, m.row_thr.data());
    m.col_thr.resize(size_t(t.height) * t.col_p);
    m.col_last.resize(t.height);
    for (uint32_t row = 0; row < t.height; ++row)
        m.col_last[row] = build_thresholds(m.col_cdf.data() + size_t(row) * (t.width + 1), t.width,
                                           t.col_p, m.col_thr.data() + size_t(row) * t.col_p);

    // Lat-long warp tables (floats from double).
    if (!t.cube) {
        t.dphi = 2 * kPi / double(w);
        m.rows.assign(4 * size_t(h), 0.0f);
        for (uint32_t row = 0; row < h; ++row) {
            const double half0 = 0.5 * kPi * row / double(h),
                         half1 = 0.5 * kPi * (row + 1) / double(h);
            double e0, e1;
            if (2 * row + 1 <= h) {
                e0 = 2 * std::sin(half0) * std::sin(half0),
                e1 = 2 * std::sin(half1) * std::sin(half1);
            } else {
                e0 = 2 * std::cos(half0) * std::cos(half0),
                e1 = 2 * std::cos(half1) * std::cos(half1);
            }
            // (ea, eb) >= 0 (env_tables.h): from the top edge in the north, the bottom in the
            // south.
            const bool north = 2 * row + 1 <= h;
            m.rows[4 * row] = float(north ? e0 : e1);
            m.rows[4 * row + 1] = float(north ? e1 - e0 : e0 - e1);
        }
        // Error of the kernels' warp plus lookup of a sampled point, in pixels, summed
        // worst case (each float rounding 2^-24 relative): azimuth: col + u (6e-8 W), the
        // product with float(dphi) (1.2e-7 W), the shift by float(pi) and its rounding
        // (3.3e-8 W), sin/cos 1.2e-7 (2.7e-8 W), x and z (1.3e-8 W), atan2 2.5e-7 rad
        // (4e-8 W), the scale by 1 / 2 pi, the wrap and s * W (2.4e-7 W): < 5.5e-7 W.
        // Polar: e = e0 + de v (8e-8 H), h and y (4e-8 H), atan2 (8e-8 H), the scale by
        // 1 / pi and t * H (1.8e-7 H): < 4e-7 H, and a margin dv in v is at least dv / 2
        // pixel in theta (pole rows included). The guard band (clamp of su, sv) is about
        // four times that; the kernels' quick interior test at least 2^-10 on top.
        // (The reference's point is exact up to its float rounding, so its lookup by the
        // kernels' pdf() errs less than this.)
        const double mu = std::min(0.25, 2e-6 * double(w)),
                     mv = std::min(0.25, 2 * 4 * 4e-7 * double(h));
        t.lo_u = float(mu), t.hi_u = float(1 - mu);
        t.lo_v = float(mv), t.hi_v = float(1 - mv);
        t.edge_u = float(std::max(0x1.0p-10, mu));
        t.edge_v = float(std::max(0x1.0p-10, mv));
    }
    if (t.cube) {
        // The cube warp's guard band (see the lat-long one above): the kernels' float warp
        // (a series in the texel, or Newton below 32 texels a face, env-inl.h) places a point
        // within 1e-6 of the reference's in face-plane units (measured: tests/env_sample_test.cpp),
        // the float direction and the double lookup add 2e-7, so 1.2e-6 in all, against texels 2 /
        // n wide whose warp compresses a margin by at most 0.35 (the density ratio across a texel,
        // n = 1): a margin dm in su or sv is >= 0.7 dm / n in the plane. The band is about five
        // times the need.
        const double mc = std::min(0.25, 8e-6 * double(w));
        t.lo_u = t.lo_v = float(mc);
        t.hi_u = t.hi_v = float(1 - mc);
        t.edge_u = t.edge_v = float(std::max(0x1.0p-10, mc));
    }
    t.radiance = m.radiance.data();
    t.alias = m.alias.data();
    t.pdf = m.pdf.data();
    t.rows = m.rows.data();
    t.row_cdf = m.row_cdf.data();
    t.col_cdf = m.col_cdf.data();
    t.row_thr = m.row_thr.data();
    t.col_thr = m.col_thr.data();
    t.col_last = m.col_last.data();
}

EnvDistribution::~EnvDistribution() = default;
EnvDistribution::EnvDistribution(EnvDistribution&&) noexcept = default;
EnvDistribution& EnvDistribution::operator=(EnvDistribution&&) noexcept = default;

const EnvBuildStats& EnvDistribution::stats() const noexcept {
    return impl_->stats;
}
EnvLayout EnvDistribution::layout() const noexcept {
    return impl_->t.cube ? EnvLayout::Cube : EnvLayout::LatLong;
}
uint32_t EnvDistribution::size() const noexcept {
    return impl_->t.n;
}

namespace {

// The ISA a call runs: the kernels cover both layouts and both methods, within their
// 32-bit gather offsets (radiance 3 k and alias entries 4 k in floats, the cdf method's
// conditional thresholds row * col_p + col); larger maps run the scalar reference.
Isa resolve(const detail::EnvTables& t, const EnvSampleConfig& c, bool sampling) {
    const Isa isa = base::checked_isa(c.isa, "environment sampling: ");
    if (uint64_t(t.n) * 4 >= (uint64_t(1) << 31)) return Isa::Scalar;
    if (sampling && c.method == EnvSampleMethod::Cdf &&
        uint64_t(t.height) * t.col_p >= (uint64_t(1) << 31))
        return Isa::Scalar;
    return isa;
}

}  // namespace

void EnvDistribution::sample(const EnvSampleInput& in, const EnvSampleOutput& out,
                             const EnvSampleConfig& config) const {
    const detail::EnvTables& t = impl_->t;
    const Isa isa = resolve(t, config, true);
    if (in.n == 0) return;
    if (!in.u0 || !in.u1 || !in.u2 || !in.u3)
        throw Error("envsample: a uniform array (u0..u3) is null");
    if (!out.dx || !out.dy || !out.dz || !out.pdf)
        throw Error("envsample: an output array (dx, dy, dz, pdf) is null");
    const detail::EnvKernels* kern = detail::env_kernels_for(isa);
    const bool cdf = config.method == EnvSampleMethod::Cdf;
    base::parallel_chunks(in.n, kChunk, config.threads, [&](size_t b, size_t e) {
        if (kern) return (cdf ? kern->sample_cdf : kern->sample)(t, in, out, b, e);
        for (size_t i = b; i < e; ++i) {
            const reference::EnvSampleOne s =
                reference::env_sample(t, cdf, in.u0[i], in.u1[i], in.u2[i], in.u3[i]);
            out.dx[i] = s.d[0], out.dy[i] = s.d[1], out.dz[i] = s.d[2], out.pdf[i] = s.pdf;
            if (out.r) out.r[i] = s.rgb[0];
            if (out.g) out.g[i] = s.rgb[1];
            if (out.b) out.b[i] = s.rgb[2];
            if (out.pixel) out.pixel[i] = s.pixel;
        }
    });
}

void EnvDistribution::pdf(const float* dx, const float* dy, const float* dz, size_t n, float* pdf,
                          const EnvSampleConfig& config) const {
    const detail::EnvTables& t = impl_->t;
    const Isa isa = resolve(t, config, false);
    if (n == 0) return;
    if (!dx || !dy || !dz || !pdf) throw Error("envpdf: a direction or pdf array is null");
    const detail::EnvKernels* kern = detail::env_kernels_for(isa);
    base::parallel_chunks(n, kChunk, config.threads, [&](size_t b, size_t e) {
        if (kern) return kern->pdf(t, dx, dy, dz, pdf, b, e);
        for (size_t i = b; i < e; ++i) pdf[i] = reference::env_pdf(t, dx[i], dy[i], dz[i]);
    });
}

uint32_t EnvDistribution::pixel_of(float x, float y, float z) const noexcept {
    return reference::env_pixel_of(impl_->t, x, y, z);
}
void EnvDistribution::pixel_direction(uint32_t pixel, double su, double sv,
                                      double d[3]) const noexcept {
    reference::env_pixel_direction(impl_->t, pixel, su, sv, d);
}
double EnvDistribution::pixel_probability(uint32_t pixel) const noexcept {
    return impl_->prob[pixel];
}
double EnvDistribution::pixel_solid_angle(uint32_t pixel) const noexcept {
    return impl_->solid_angle[pixel];
}
float EnvDistribution::pixel_pdf(uint32_t pixel) const noexcept {
    return impl_->pdf[pixel];
}
uint32_t EnvDistribution::alias_threshold(uint32_t i) const noexcept {
    return impl_->alias[size_t(i) * detail::EnvTables::kAliasStride];
}
uint32_t EnvDistribution::alias_of(uint32_t i) const noexcept {
    return impl_->alias[size_t(i) * detail::EnvTables::kAliasStride + 1];
}

}  // namespace batchtex
