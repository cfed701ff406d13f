// The stochastic filters (see src/reference/stochastic.cpp for how each one draws its
// texel): one template source, compiled once per ISA with the exact filters
// (kernels_isa.cpp). Every decision is the reference's operation for operation (the
// footprint math of base/footprint_math.h, the draws of base/stochastic_math.h, no FMA),
// so a request and its uniform give the reference's texel on every ISA, bit for bit.
#pragma once

#include "base/stochastic_math.h"
#include "kernels/filters-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

using U = xsimd::batch<uint32_t, Arch>;

/// 0, 1, ..., W - 1.
BATCHTEX_HOT U lane_index() {
    alignas(64) static constexpr uint32_t kLanes[16] = {0, 1, 2,  3,  4,  5,  6,  7,
                                                        8, 9, 10, 11, 12, 13, 14, 15};
    return U::load_aligned(kLanes);
}

/// Where a block's uniforms come from: the caller's (draw k at u + k * u_stride), or the
/// counter hash of (seed, request index, draw) for requests index .. index + W - 1 (a block
/// never straddles a multiple of 2^32: blocks start at multiples of W).
/// `valid` < W in the tail: only that many of the caller's uniforms are read (the rest 0).
struct DrawSource {
    const float* u;
    size_t u_stride;
    uint64_t index;
    size_t valid;
};

BATCHTEX_HOT F draw_uniform(const KernelArgs& a, const DrawSource& src, int k) {
    if (src.u) {
        const float* p = src.u + size_t(k) * src.u_stride;
        if (src.valid >= size_t(W)) return stf::sanitize_uniform(F::load_unaligned(p));
        alignas(64) float pad[W] = {};
        for (size_t j = 0; j < src.valid; ++j) pad[j] = p[j];
        return stf::sanitize_uniform(F::load_aligned(pad));
    }
    const uint32_t key = stf::stream_key(a.seed, uint32_t(k), uint32_t(src.index >> 32));
    const U h = stf::counter_hash(U(uint32_t(src.index)) + lane_index(), key);
    return xsimd::to_float(xsimd::bitwise_cast<I>(h >> 8)) * F(0x1p-24f);
}

/// The texel at wrapped (xi, yi) of each lane's level, 0 outside a black edge.
BATCHTEX_HOT Rgba texel_or_zero(const KernelArgs& a, const LevelGeo& g, const I& xi, const I& yi,
                                const M& inside) {
    Rgba r = zero4();
    add_weighted(a, texel_offset(a, g, xi, yi), xsimd::select(inside, F(1.0f), F(0.0f)), r);
    return r;
}

BATCHTEX_HOT I one_where(const M& m) {
    return xsimd::select(xsimd::bool_cast(m), I(1), I(0));
}

/// Bilinear's draw: a coin of fu picks the column, then a coin of fv the row.
BATCHTEX_HOT Rgba bilinear_draw(const KernelArgs& a, const LevelGeo& g, const F& s, const F& t,
                                F& u) {
    const F x = fpm::reduce_coord(s, a.swrap, base::kFarCoord) * g.w - F(0.5f);
    const F y = fpm::reduce_coord(t, a.twrap, base::kFarCoord) * g.h - F(0.5f);
    const F x0 = xsimd::floor(x), y0 = xsimd::floor(y);
    const M right = stf::coin(u, x - x0);
    const M down = stf::coin(u, y - y0);
    MI inside(true);
    const I xi = wrap_near(xsimd::to_int(x0) + one_where(right), g.wi, a.swrap, inside);
    const I yi = wrap_near(xsimd::to_int(y0) + one_where(down), g.hi, a.twrap, inside);
    return texel_or_zero(a, g, xi, yi, to_fmask(inside));
}

/// Trilinear's draw: a coin of the blend picks the upper level, then bilinear there.
BATCHTEX_HOT Rgba trilinear_draw(const KernelArgs& a, const F& level, const F& f, const F& s,
                                 const F& t, F& u) {
    const M up = stf::coin(u, f);
    const F l = xsimd::select(up, xsimd::min(level + F(1.0f), F(float(a.nlevels - 1))), level);
    return bilinear_draw(a, level_geo(a, l), s, t, u);
}

/// Aniso's draw (reference stochastic aniso): a coin of the blend picks the upper line
/// (below the top level only), then the probe whose CDF interval holds u (the first i with
/// cdf[i] > u, by a binary search: 7 halvings cover 128 probes), then bilinear there.
BATCHTEX_HOT Rgba aniso_draw(const KernelArgs& a, const AnisoSetup& d, F& u) {
    static_assert(stf::kMaxProbes <= 128, "7 halvings");
    const F below_top = xsimd::select(d.level + F(1.0f) < F(float(a.nlevels)), d.f, F(0.0f));
    const M up = stf::coin(u, below_top);
    const F n = xsimd::select(up, d.upper, d.lower);
    const F level = xsimd::select(up, d.level + F(1.0f), d.level);
    const I ni = xsimd::to_int(n);
    const I cdf_offset = (ni * (ni - I(1))) >> 1;
    I base(0), len = ni;
    BATCHTEX_UNROLL for (int step = 0; step < 7; ++step) {
        const I half = len >> 1;
        const MI go = half > I(0);
        const I at = xsimd::max(base + half - I(1), I(0));
        const F c = F::gather(a.probe_cdf, cdf_offset + at);
        const MI below = go & xsimd::bool_cast(c <= u);
        base = xsimd::select(below, base + half, base);
        len = xsimd::select(go, len - half, len);
    }
    const F hi = F::gather(a.probe_cdf, cdf_offset + base);
    const F lo =
        xsimd::select(to_fmask(base > I(0)),
                      F::gather(a.probe_cdf, cdf_offset + xsimd::max(base - I(1), I(0))), F(0.0f));
    u = stf::remap_interval(u, lo, hi);
    const F x = (xsimd::to_float(base) + F(0.5f)) / n - F(0.5f);
    F inv_std, w0, r0, q;  // the walk's seeds unused: the draw takes one probe
    aniso_line_row(n, inv_std, w0, r0, q);
    const F length = d.sd * inv_std;
    const F line_s = d.e.du * length / F(a.width0), line_t = d.e.dv * length / F(a.height0);
    return bilinear_draw(a, level_geo(a, level), d.b.s + x * line_s, d.b.t + x * line_t, u);
}

/// EWA on one level of each lane: the conic, the rows and pass 1's row sums and total
/// (reference ewa_level_draw).
struct EwaLevel {
    LevelGeo g;
    stf::EwaConic<F> c;
    F uc, vc, y0, total;
    int rows;  ///< the most rows of any lane (rowsum is 0 past a lane's own)
    F rowsum[stf::kEwaMaxRows];
};

constexpr float kEwaQmax = float(2.0 * base::kEwaCutoff);
/// e^-cutoff, the weight's offset (a constant the compiler folds).
inline float ewa_edge() {
    return float(std::exp(-base::kEwaCutoff));
}

inline void ewa_level(const KernelArgs& a, const F& level, const F& s, const F& t, const F& major,
                      const F& minor, const F& du, const F& dv, EwaLevel& p) {
    p.g = level_geo(a, level);
    const F scale = exp2_neg(p.g.level);
    const F cap = xsimd::select(level == F(float(a.nlevels - 1)), F(float(base::kEwaMaxAxisTop)),
                                F(float(base::kEwaMaxAxis)));
    const F rx = p.g.w / F(a.width0) / scale, ry = p.g.h / F(a.height0) / scale;
    const float vmax = float(0.25 * base::kEwaMaxAxisTop * base::kEwaMaxAxisTop + 0.25);
    p.c = stf::ewa_conic(scale, cap, rx, ry, major, minor, du, dv, vmax);
    p.uc = s * p.g.w - F(0.5f), p.vc = t * p.g.h - F(0.5f);
    const F ext_v = xsimd::sqrt(F(kEwaQmax) * p.c.svv);
    p.y0 = xsimd::ceil(p.vc - ext_v);
    const F y1 = xsimd::floor(p.vc + ext_v);
    const F rows = xsimd::min(y1 - p.y0 + F(1.0f), F(float(stf::kEwaMaxRows)));
    p.rows = max_lane(rows);
    p.total = F(0.0f);
    const float edge = ewa_edge();
    for (int r = 0; r < p.rows; ++r) {
        const F dy = (p.y0 + F(float(r))) - p.vc;
        F x0, x1;
        const M active = stf::ewa_row_span(p.c, p.uc, dy, kEwaQmax, x0, x1) & (F(float(r)) < rows);
        const F b2dy = F(2.0f) * p.c.ib * dy, cyy = p.c.ic * dy * dy;
        const int cols = max_lane(xsimd::select(active, x1 - x0 + F(1.0f), F(0.0f)));
        F sum(0.0f);
        for (int k = 0; k < cols; ++k) {
            const F x = x0 + F(float(k));
            const F w = stf::ewa_weight(p.c, x - p.uc, b2dy, cyy, edge);
            sum = sum + xsimd::select(active & (x <= x1), w, F(0.0f));
        }
        p.rowsum[r] = sum;
        p.total = p.total + sum;
    }
}

BATCHTEX_HOT LevelGeo select_geo(const M& m, const LevelGeo& x, const LevelGeo& y) {
    const MI mi = xsimd::bool_cast(m);
    return {xsimd::select(mi, x.level, y.level), xsimd::select(m, x.w, y.w),
            xsimd::select(m, x.h, y.h),          xsimd::select(mi, x.wi, y.wi),
            xsimd::select(mi, x.hi, y.hi),       xsimd::select(mi, x.base, y.base)};
}

/// EWA's draw on each lane's level (hi where `up`, else lo): the row whose running sum
/// first exceeds u * total, then the texel of that row whose running sum first exceeds the
/// rest (the last row / texel with weight where rounding leaves none).
inline Rgba ewa_draw(const KernelArgs& a, const EwaLevel& lo, const EwaLevel& hi, const M& up,
                     const F& u) {
    const LevelGeo g = select_geo(up, hi.g, lo.g);
    stf::EwaConic<F> c;
    c.ia = xsimd::select(up, hi.c.ia, lo.c.ia);
    c.ib = xsimd::select(up, hi.c.ib, lo.c.ib);
    c.ic = xsimd::select(up, hi.c.ic, lo.c.ic);
    c.svv = xsimd::select(up, hi.c.svv, lo.c.svv);
    const F uc = xsimd::select(up, hi.uc, lo.uc), vc = xsimd::select(up, hi.vc, lo.vc);
    const F y0 = xsimd::select(up, hi.y0, lo.y0);
    const F target = u * xsimd::select(up, hi.total, lo.total);
    const int rows = lo.rows > hi.rows ? lo.rows : hi.rows;
    M found(false);
    F row(0.0f), before(0.0f), run(0.0f), last_row(0.0f);
    for (int r = 0; r < rows; ++r) {
        const F rs = xsimd::select(up, r < hi.rows ? hi.rowsum[r] : F(0.0f),
                                   r < lo.rows ? lo.rowsum[r] : F(0.0f));
        const F next = run + rs;
        const M hit = (!found) & (next > target);
        row = xsimd::select(hit, F(float(r)), row);
        before = xsimd::select(hit, run, before);
        found = found | hit;
        last_row = xsimd::select(rs > F(0.0f), F(float(r)), last_row);
        run = next;
    }
    const F rest = xsimd::select(found, target - before, F(INFINITY));
    row = xsimd::select(found, row, last_row);
    const F y = y0 + row, dy = y - vc;
    F x0, x1;
    stf::ewa_row_span(c, uc, dy, kEwaQmax, x0, x1);
    const F b2dy = F(2.0f) * c.ib * dy, cyy = c.ic * dy * dy;
    const int cols = max_lane(x1 - x0 + F(1.0f));
    const float edge = ewa_edge();
    F xs = x0, last = x0, run2(0.0f);
    M found2(false);
    for (int k = 0; k < cols; ++k) {
        const F x = x0 + F(float(k));
        const M in = x <= x1;
        const F w = xsimd::select(in, stf::ewa_weight(c, x - uc, b2dy, cyy, edge), F(0.0f));
        run2 = run2 + w;
        const M hit = (!found2) & in & (run2 > rest);
        xs = xsimd::select(hit, x, xs);
        found2 = found2 | hit;
        last = xsimd::select(in & (w > F(0.0f)), x, last);
    }
    xs = xsimd::select(found2, xs, last);
    M inside(true);
    const F xi = wrap_index(xs, g.w, a.swrap, inside);
    const F yi = wrap_index(y, g.h, a.twrap, inside);
    return texel_or_zero(a, g, xsimd::to_int(xi), xsimd::to_int(yi), inside);
}

/// acc += v * w, unfused: the mean of K draws is the sum of each draw times 1/K, which
/// cannot overflow for finite texels (a sum of the draws could, near FLT_MAX).
BATCHTEX_HOT void add_into(Rgba& acc, const Rgba& v, const F& w) {
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) acc.c[c] = acc.c[c] + v.c[c] * w;
}

/// A block's mean of a.draws draws of filter Fl (point: the point lookup itself).
template <Filter Fl>
BATCHTEX_FLATTEN inline void stochastic_block(const KernelArgs& a, const float* const in[6],
                                              size_t i, const DrawSource& src, float* out,
                                              size_t stride) {
    const Block b = load_block(a, in[0] + i, in[1] + i, in[2] + i, in[3] + i, in[4] + i, in[5] + i);
    Rgba sum = zero4();
    const F inv(1.0f / float(a.draws));
    if constexpr (Fl == Filter::Point) {
        store_block(a, b, point_block(a, b), out, stride);
        return;
    } else if constexpr (Fl == Filter::Bilinear) {
        const LevelGeo g = level_geo(a, nearest_level(a, b));
        for (int k = 0; k < a.draws; ++k) {
            F u = draw_uniform(a, src, k);
            add_into(sum, bilinear_draw(a, g, b.s, b.t, u), inv);
        }
    } else if constexpr (Fl == Filter::Trilinear) {
        F level, f;
        split_real_level(
            a, b,
            [&](const F& ux, const F& vx, const F& uy, const F& vy, const F&, const F&) {
                return fpm::level_of_detail(fpm::footprint_size(ux, vx, uy, vy, a.norm),
                                            a.lod_bias);
            },
            level, f);
        for (int k = 0; k < a.draws; ++k) {
            F u = draw_uniform(a, src, k);
            add_into(sum, trilinear_draw(a, level, f, b.s, b.t, u), inv);
        }
    } else if constexpr (Fl == Filter::Aniso) {
        const AnisoSetup d = aniso_setup(a, b);
        for (int k = 0; k < a.draws; ++k) {
            F u = draw_uniform(a, src, k);
            add_into(sum, aniso_draw(a, d, u), inv);
        }
    } else if constexpr (Fl == Filter::EWA) {
        const Block r = reduce_block(a, b);
        const fpm::Ellipse<F> e = fpm::ellipse(r.ux, r.vx, r.uy, r.vy);
        const F minor = fpm::ewa_minor(e, a.max_aniso);
        F level, f;
        split_real_level(a, r, MinorLod{a.max_aniso, a.lod_bias}, level, f);
        const F next = xsimd::min(level + F(1.0f), F(float(a.nlevels - 1)));
        EwaLevel lo, hi;
        if (a.draws == 1) {
            // One draw: pass 1 on each lane's drawn level only.
            F u = draw_uniform(a, src, 0);
            const M up = stf::coin(u, f);
            ewa_level(a, xsimd::select(up, next, level), r.s, r.t, e.major, minor, e.du, e.dv, lo);
            add_into(sum, ewa_draw(a, lo, lo, M(false), u), inv);
            store_block(a, b, sum, out, stride);
            return;
        }
        // Pass 1 once per level for every draw; the upper level only where some lane
        // can take it.
        ewa_level(a, level, r.s, r.t, e.major, minor, e.du, e.dv, lo);
        const bool blend = xsimd::any(f > F(0.0f));
        if (blend) ewa_level(a, next, r.s, r.t, e.major, minor, e.du, e.dv, hi);
        for (int k = 0; k < a.draws; ++k) {
            F u = draw_uniform(a, src, k);
            const M up = stf::coin(u, f);
            add_into(sum, ewa_draw(a, lo, blend ? hi : lo, up, u), inv);
        }
    }
    store_block(a, b, sum, out, stride);
}

/// The table entry: requests [begin, end) in blocks of W; the tail through the same block
/// function on a padded copy (s = t = 0.5, zero derivatives, uniforms 0), its first r
/// results copied back.
template <Filter Fl>
void run_stochastic(const KernelArgs& a, size_t begin, size_t end) noexcept {
    const float* const src[6] = {a.s, a.t, a.dsdx, a.dtdx, a.dsdy, a.dtdy};
    size_t i = begin;
    for (; i + W <= end; i += W) {
        prefetch_inputs(src, 6, i, size_t(W), end);
        stochastic_block<Fl>(a, src, i,
                             DrawSource{a.uniforms ? a.uniforms + i : nullptr, a.n, i, size_t(W)},
                             a.result + i, a.n);
    }
    if (i == end) return;
    const size_t r = end - i;
    alignas(64) float in[6][W];
    for (int k = 0; k < 6; ++k)
        for (int j = 0; j < W; ++j)
            in[k][j] = size_t(j) < r ? src[k][i + j] : (k < 2 ? 0.5f : 0.0f);
    const float* const tin[6] = {in[0], in[1], in[2], in[3], in[4], in[5]};
    constexpr int kTailChannels = 64;
    alignas(64) float tail[kTailChannels * W];
    const int nc = a.nchannels_out < kTailChannels ? a.nchannels_out : kTailChannels;
    KernelArgs ta = a;
    ta.nchannels_out = nc;
    stochastic_block<Fl>(ta, tin, 0, DrawSource{a.uniforms ? a.uniforms + i : nullptr, a.n, i, r},
                         tail, W);
    for (int c = 0; c < nc; ++c)
        for (size_t j = 0; j < r; ++j) a.result[c * a.n + i + j] = tail[c * W + j];
    for (int c = nc; c < a.nchannels_out; ++c)
        for (size_t j = 0; j < r; ++j) a.result[c * a.n + i + j] = a.fill;
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
