// The SIMD filters: one template source, compiled once per ISA (kernels_isa.cpp). Each
// mirrors its scalar reference in src/reference/ operation for operation; the footprint
// decisions come from the same generic code (base/footprint_math.h), so level, blend and
// probe choices are identical, and only FMA in the texel sums makes results differ
// (within the tolerances tests/kernel_test.cpp states).
#pragma once

#include <cmath>

#include "base/filter_limits.h"
#include "kernels/kernel_args.h"
#include "kernels/simd-inl.h"
#include "kernels/texel-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

struct Rgba {
    F c[4];
};

BATCHTEX_HOT Rgba zero4() {
    return {{F(0.0f), F(0.0f), F(0.0f), F(0.0f)}};
}

/// The largest lane of v, finite lanes holding integers (a loop's bound).
BATCHTEX_HOT int max_lane(const F& v) {
    return int(hmax(v));
}

/// A lane's level: its index, real size and first texel in the buffer.
struct LevelGeo {
    I level;
    F w, h;
    I wi, hi, base;
};

BATCHTEX_HOT LevelGeo level_geo(const KernelArgs& a, const F& level) {
    const I l = xsimd::to_int(level);
    const F w = level_size(a.width0, l), h = level_size(a.height0, l);
    return {l, w, h, xsimd::to_int(w), xsimd::to_int(h), lookup(a.level_offset, l)};
}

/// The level above g's (clamped to the top): each size halved, at least 1, as the
/// pyramid builds them, so exactly level_geo of the next level. (The top level is 1x1.)
BATCHTEX_HOT LevelGeo next_level_geo(const KernelArgs& a, const LevelGeo& g) {
    const I l = xsimd::min(g.level + I(1), I(a.nlevels - 1));
    const I wi = xsimd::max(g.wi >> 1, I(1)), hi = xsimd::max(g.hi >> 1, I(1));
    return {l, xsimd::to_float(wi), xsimd::to_float(hi), wi, hi, lookup(a.level_offset, l)};
}

// Every texel offset comes from texel_offset, texel_grid (bilinear's and bicubic's taps) or
// row_offset + column_offset (ewa's rows): row-major, or in a tiled pyramid (a.tiled, one
// uniform branch per fetch or grid of fetches) the tiled layout's tiled_index, split into
// the row's part and the column's; add_taps_tiled_inside (aniso's probes inside the level)
// steps from a probe's first texel to its other taps.

/// Offset in values of the start of wrapped row yi of a lane's level, in a tiled pyramid:
/// the tile row's first tile plus row yi % 64 within a tile. The level's tiles across
/// (KernelArgs::level_tiles_x) come from its width here, so a linear pyramid's LevelGeo
/// carries nothing for the tiled layout.
BATCHTEX_HOT I tiled_row(const LevelGeo& g, const I& yi) {
    const I tiles_x = (g.wi + I(kTileSize - 1)) >> kTileShift;
    return (((yi >> kTileShift) * tiles_x) << (2 * kTileShift)) +
           ((yi & I(kTileSize - 1)) << kTileShift);
}
/// The column's part: its tile's start plus column xi % 64 within a tile.
BATCHTEX_HOT I tiled_column(const I& xi) {
    return ((xi >> kTileShift) << (2 * kTileShift)) + (xi & I(kTileSize - 1));
}

/// Offset in values of wrapped row yi of a lane's level (add column_offset for a texel).
BATCHTEX_HOT I row_offset(const KernelArgs& a, const LevelGeo& g, const I& yi) {
    if (a.tiled) return g.base + tiled_row(g, yi) * I(a.nchannels);
    return g.base + yi * g.wi * I(a.nchannels);
}
BATCHTEX_HOT I column_offset(const KernelArgs& a, const I& xi) {
    if (a.tiled) return tiled_column(xi) * I(a.nchannels);
    return xi * I(a.nchannels);
}

/// Offset in values of wrapped texel (xi, yi) of a lane's level.
BATCHTEX_HOT I texel_offset(const KernelArgs& a, const LevelGeo& g, const I& xi, const I& yi) {
    if (a.tiled) return g.base + (tiled_row(g, yi) + tiled_column(xi)) * I(a.nchannels);
    return g.base + (yi * g.wi + xi) * I(a.nchannels);
}
BATCHTEX_HOT I texel_offset(const KernelArgs& a, const LevelGeo& g, const F& xi, const F& yi) {
    return texel_offset(a, g, xsimd::to_int(xi), xsimd::to_int(yi));
}

/// The offsets of a grid of texels (columns xs, rows ys) in parts, one layout branch for
/// all: texel (xs[i], ys[j]) is at rows[j] + cols[i], row_offset and column_offset's sum.
template <int NX, int NY>
BATCHTEX_HOT void texel_grid(const KernelArgs& a, const LevelGeo& g, const I (&xs)[NX],
                             const I (&ys)[NY], I (&cols)[NX], I (&rows)[NY]) {
    const I nc(a.nchannels);
    if (a.tiled) {
        BATCHTEX_UNROLL for (int i = 0; i < NX; ++i) cols[i] = tiled_column(xs[i]) * nc;
        BATCHTEX_UNROLL for (int j = 0; j < NY; ++j) rows[j] = g.base + tiled_row(g, ys[j]) * nc;
        return;
    }
    const I stride = g.wi * nc;
    BATCHTEX_UNROLL for (int i = 0; i < NX; ++i) cols[i] = xs[i] * nc;
    BATCHTEX_UNROLL for (int j = 0; j < NY; ++j) rows[j] = g.base + ys[j] * stride;
}

BATCHTEX_HOT M to_fmask(const MI& m) {
    return xsimd::bool_cast(m);
}

/// acc += w * texel, where w != 0 (a zero weight adds nothing, even for a NaN texel).
BATCHTEX_HOT void add_weighted(const KernelArgs& a, const I& off, const F& w, Rgba& acc) {
    F t[4];
    fetch_texel4(a, off, t);
    const M use = w != F(0.0f);
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) acc.c[c] =
        xsimd::select(use, fmadd(w, t[c], acc.c[c]), acc.c[c]);
}

/// The derivative sums: ds += ws * texel and dt += wt * texel, each where its weight != 0.
BATCHTEX_HOT void add_slopes(const F t[4], const F& ws, const F& wt, Rgba& ds, Rgba& dt) {
    const M us = ws != F(0.0f), ut = wt != F(0.0f);
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) {
        ds.c[c] = xsimd::select(us, fmadd(ws, t[c], ds.c[c]), ds.c[c]);
        dt.c[c] = xsimd::select(ut, fmadd(wt, t[c], dt.c[c]), dt.c[c]);
    }
}

/// add_weighted (the same bits in acc) and add_slopes of the same texels, fetched once.
BATCHTEX_HOT void add_weighted_slopes(const KernelArgs& a, const I& off, const F& w, const F& ws,
                                      const F& wt, Rgba& acc, Rgba& ds, Rgba& dt) {
    F t[4];
    fetch_texel4(a, off, t);
    const M use = w != F(0.0f);
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) acc.c[c] =
        xsimd::select(use, fmadd(w, t[c], acc.c[c]), acc.c[c]);
    add_slopes(t, ws, wt, ds, dt);
}

/// Two texel sums of one row's adjacent texels, kept in pair layout (see pair_layout):
/// the first texels' sum and the second texels' sum of every lane, as add_weighted would
/// give them in two accumulators. fold() adds the two.
struct PairAcc {
    F c[4], d[4];
};

BATCHTEX_HOT PairAcc zero_pairs() {
    PairAcc p;
    BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) p.c[k] = p.d[k] = F(0.0f);
    return p;
}

/// acc += (wc * tc, wd * td), texels and weights in pair layout, each where its weight != 0.
BATCHTEX_HOT void add_pair_layout(const F tc[4], const F td[4], const F& wc, const F& wd,
                                  PairAcc& acc) {
    const M uc = wc != F(0.0f), ud = wd != F(0.0f);
    if (xsimd::all(uc & ud)) {  // the same bits without the selects
        BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) {
            acc.c[k] = fmadd(wc, tc[k], acc.c[k]);
            acc.d[k] = fmadd(wd, td[k], acc.d[k]);
        }
        return;
    }
    BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) {
        acc.c[k] = xsimd::select(uc, fmadd(wc, tc[k], acc.c[k]), acc.c[k]);
        acc.d[k] = xsimd::select(ud, fmadd(wd, td[k], acc.d[k]), acc.d[k]);
    }
}

/// acc += (wa * texel(off), wb * texel(off + 1 texel)), each where its weight != 0. RGBA
/// only, and texel x + 1 must lie in the same row (of the same tile, in a tiled pyramid).
BATCHTEX_HOT void add_pair(const KernelArgs& a, const I& off, const F& wa, const F& wb,
                           PairAcc& acc) {
    F tc[4], td[4], wc, wd;
    fetch_texel_pair4(a, off, tc, td);
    pair_layout(wa, wb, wc, wd);
    add_pair_layout(tc, td, wc, wd, acc);
}

/// The same for texels at any two offsets, on the general path (any channel count,
/// hardware gathers): fetch_pair4 gives what pair_layout makes of the two texels' channels,
/// so the sums are add_pair's bits.
BATCHTEX_HOT void add_pair_at(const KernelArgs& a, const I& off0, const I& off1, const F& wa,
                              const F& wb, PairAcc& acc) {
    F t0[4], t1[4], tc[4], td[4], wc, wd;
    fetch_texel4(a, off0, t0);
    fetch_texel4(a, off1, t1);
    BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) pair_layout(t0[k], t1[k], tc[k], td[k]);
    pair_layout(wa, wb, wc, wd);
    add_pair_layout(tc, td, wc, wd, acc);
}

/// first + second per lane, in lane order.
BATCHTEX_HOT Rgba fold(const PairAcc& p) {
    Rgba r;
    BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) {
        F x, y;
        pair_layout(p.c[k], p.d[k], x, y);
        r.c[k] = x + y;
    }
    return r;
}

BATCHTEX_HOT Rgba add4(const Rgba& x, const Rgba& y) {
    Rgba r;
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) r.c[c] = x.c[c] + y.c[c];
    return r;
}

/// Columns (or rows) i and i + 1 wrapped into [0, n), for i = floor(c * n - 0.5) of a
/// coordinate c reduced by fpm::reduce_coord: exactly wrap_near. Periodic and mirror
/// coordinates reduce into [0, 1], so i lies in [-1, n - 1]: one conditional step for
/// periodic, and mirror is clamp there.
BATCHTEX_HOT void wrap_pair(const I& i, const I& n, Wrap w, I& i0, I& i1, MI& in0, MI& in1) {
    switch (w) {
        case Wrap::Periodic: {
            const I j = i + I(1);
            i0 = xsimd::select(i < I(0), i + n, i);
            i1 = xsimd::select(j == n, I(0), j);
            return;
        }
        case Wrap::Mirror:
            i0 = xsimd::max(i, I(0));
            i1 = xsimd::min(i + I(1), n - I(1));
            return;
        default:
            i0 = wrap_near(i, n, w, in0);
            i1 = wrap_near(i + I(1), n, w, in1);
    }
}

/// A bilinear lookup's taps: columns x0, x1 and rows y0, y1 (wrapped) and their weights
/// (zero outside a black edge).
struct BilinearTaps {
    I x0, x1, y0, y1;
    F w00, w10, w01, w11;
};

/// The taps on each lane's level; s, t not yet reduced. With `scale` (trilinear's level
/// weight) every weight is multiplied by it.
BATCHTEX_HOT BilinearTaps bilinear_taps(const KernelArgs& a, const LevelGeo& g, const F& s,
                                        const F& t, const F* scale) {
    const F u = fpm::reduce_coord(s, a.swrap, base::kFarCoord) * g.w - F(0.5f);
    const F v = fpm::reduce_coord(t, a.twrap, base::kFarCoord) * g.h - F(0.5f);
    const F u0 = xsimd::floor(u), v0 = xsimd::floor(v);
    const F fu = u - u0, fv = v - v0;
    BilinearTaps k;
    MI in_x0(true), in_x1(true), in_y0(true), in_y1(true);
    wrap_pair(xsimd::to_int(u0), g.wi, a.swrap, k.x0, k.x1, in_x0, in_x1);
    wrap_pair(xsimd::to_int(v0), g.hi, a.twrap, k.y0, k.y1, in_y0, in_y1);
    const F one(1.0f), zero(0.0f);
    F wv0 = one - fv, wv1 = fv;
    if (scale) wv0 = wv0 * *scale, wv1 = wv1 * *scale;
    k.w00 = xsimd::select(to_fmask(in_x0 & in_y0), (one - fu) * wv0, zero);
    k.w10 = xsimd::select(to_fmask(in_x1 & in_y0), fu * wv0, zero);
    k.w01 = xsimd::select(to_fmask(in_x0 & in_y1), (one - fu) * wv1, zero);
    k.w11 = xsimd::select(to_fmask(in_x1 & in_y1), fu * wv1, zero);
    return k;
}

/// bilinear_taps (the same bits) where every lane's cell lies inside the level, s and t in
/// [0, 1): every wrap mode is the identity there (reduce_coord returns s, wrap_pair i and
/// i + 1, nothing is outside a black edge), so none is applied.
BATCHTEX_HOT BilinearTaps bilinear_taps_inside(const LevelGeo& g, const F& s, const F& t,
                                               const F& scale) {
    const F u = s * g.w - F(0.5f), v = t * g.h - F(0.5f);
    const F u0 = xsimd::floor(u), v0 = xsimd::floor(v);
    const F fu = u - u0, fv = v - v0;
    BilinearTaps k;
    k.x0 = xsimd::to_int(u0), k.y0 = xsimd::to_int(v0);
    k.x1 = k.x0 + I(1), k.y1 = k.y0 + I(1);
    const F one(1.0f);
    const F wv0 = (one - fv) * scale, wv1 = fv * scale;
    k.w00 = (one - fu) * wv0, k.w10 = fu * wv0;
    k.w01 = (one - fu) * wv1, k.w11 = fu * wv1;
    return k;
}

/// Whether texel x1 follows x0 in memory: the next column, and in a tiled pyramid in the
/// same tile (x0 not a tile's last column).
BATCHTEX_HOT MI pairs_adjacent(const KernelArgs& a, const BilinearTaps& k) {
    const MI next = k.x1 == k.x0 + I(1);
    if (a.tiled) return next & ((k.x0 & I(kTileSize - 1)) != I(kTileSize - 1));
    return next;
}

/// Whether a block may take the paired path: RGBA texels, loads (hardware gathers take
/// the general path, which gives the same bits), and x1 the texel after x0 in memory in
/// every lane.
BATCHTEX_HOT bool pairs_ok(const KernelArgs& a, const MI& adjacent) {
    return kPairFetch && a.nchannels == 4 && !a.hw_gather && xsimd::all(adjacent);
}

BATCHTEX_HOT void add_taps(const KernelArgs& a, const LevelGeo& g, const BilinearTaps& k,
                           PairAcc& p) {
    I col[1], row[2];
    texel_grid(a, g, {k.x0}, {k.y0, k.y1}, col, row);
    add_pair(a, row[0] + col[0], k.w00, k.w10, p);
    add_pair(a, row[1] + col[0], k.w01, k.w11, p);
}

/// Column x0's taps to c0, column x1's to c1.
BATCHTEX_HOT void add_taps(const KernelArgs& a, const LevelGeo& g, const BilinearTaps& k, Rgba& c0,
                           Rgba& c1) {
    I col[2], row[2];
    texel_grid(a, g, {k.x0, k.x1}, {k.y0, k.y1}, col, row);
    add_weighted(a, row[0] + col[0], k.w00, c0);
    add_weighted(a, row[1] + col[0], k.w01, c0);
    add_weighted(a, row[0] + col[1], k.w10, c1);
    add_weighted(a, row[1] + col[1], k.w11, c1);
}

/// The taps as add_taps' paired sums, on the general path (see add_pair_at).
BATCHTEX_HOT void add_taps_general(const KernelArgs& a, const LevelGeo& g, const BilinearTaps& k,
                                   PairAcc& p) {
    I col[2], row[2];
    texel_grid(a, g, {k.x0, k.x1}, {k.y0, k.y1}, col, row);
    add_pair_at(a, row[0] + col[0], row[0] + col[1], k.w00, k.w10, p);
    add_pair_at(a, row[1] + col[0], row[1] + col[1], k.w01, k.w11, p);
}

/// add_taps' sums (the same bits) of taps inside the level (x1 = x0 + 1, y1 = y0 + 1, as
/// bilinear_taps_inside gives them) in a tiled RGBA pyramid without hardware gathers: the
/// second row's offset follows from the first's (the next row of the tile, or the first
/// row of the tile below), and a block takes the general path (add_taps_general's bits)
/// only where some lane's x0 is a tile's last column, found by one test instead of
/// texel_grid's two rows and pairs_adjacent's tests for every probe.
BATCHTEX_HOT void add_taps_tiled_inside(const KernelArgs& a, const LevelGeo& g,
                                        const BilinearTaps& k, PairAcc& p) {
    constexpr int kTileTexels = kTileSize * kTileSize;
    const I last(kTileSize - 1);
    const I tiles_x = (g.wi + last) >> kTileShift;
    const I ylo = k.y0 & last, xlo = k.x0 & last;
    const I off0 = g.base + ((tiled_row(g, k.y0) + tiled_column(k.x0)) << 2);
    const I down = xsimd::select(
        ylo == last, (tiles_x << (2 * kTileShift)) - I(kTileTexels - kTileSize), I(kTileSize));
    const I off1 = off0 + (down << 2);
    const MI split = xlo == last;
    if (!xsimd::any(split)) {
        add_pair(a, off0, k.w00, k.w10, p);
        add_pair(a, off1, k.w01, k.w11, p);
        return;
    }
    // x1 is the first column of the next tile: kTileTexels - (kTileSize - 1) texels on.
    const I right = xsimd::select(split, I((kTileTexels - kTileSize + 1) * 4), I(4));
    add_pair_at(a, off0, off0 + right, k.w00, k.w10, p);
    add_pair_at(a, off1, off1 + right, k.w01, k.w11, p);
}

/// Bilinear lookup on each lane's level; s, t not yet reduced.
// Summed as (column x0 taps) + (column x1 taps) on both paths, so the paired and the
// general path give the same bits for a lane whatever the rest of the block does.
BATCHTEX_HOT Rgba bilinear_at(const KernelArgs& a, const LevelGeo& g, const F& s, const F& t) {
    const BilinearTaps k = bilinear_taps(a, g, s, t, nullptr);
    if (pairs_ok(a, pairs_adjacent(a, k))) {
        PairAcc p = zero_pairs();
        add_taps(a, g, k, p);
        return fold(p);
    }
    Rgba c0 = zero4(), c1 = zero4();
    add_taps(a, g, k, c0, c1);
    return add4(c0, c1);
}

/// The derivatives' weights of a bilinear lookup's taps on each lane's level (s, t not yet
/// reduced), times `scale`, in add_taps' order (x0 y0, x0 y1, x1 y0, x1 y1): the tap
/// weights' derivatives in the cell (du/ds = width times the reduction's slope,
/// fpm::coord_slope), zero outside a black edge.
BATCHTEX_HOT void bilinear_slope_weights(const KernelArgs& a, const LevelGeo& g, const F& s,
                                         const F& t, const F& scale, I off[4], F ws[4], F wt[4]) {
    const F u = fpm::reduce_coord(s, a.swrap, base::kFarCoord) * g.w - F(0.5f);
    const F v = fpm::reduce_coord(t, a.twrap, base::kFarCoord) * g.h - F(0.5f);
    const F u0 = xsimd::floor(u), v0 = xsimd::floor(v);
    const F fu = u - u0, fv = v - v0;
    I x0, x1, y0, y1;
    MI in_x0(true), in_x1(true), in_y0(true), in_y1(true);
    wrap_pair(xsimd::to_int(u0), g.wi, a.swrap, x0, x1, in_x0, in_x1);
    wrap_pair(xsimd::to_int(v0), g.hi, a.twrap, y0, y1, in_y0, in_y1);
    const F ks = g.w * fpm::coord_slope(s, a.swrap, base::kFarCoord) * scale;
    const F kt = g.h * fpm::coord_slope(t, a.twrap, base::kFarCoord) * scale;
    const F one(1.0f), zero(0.0f);
    const I xs[2] = {x0, x1}, ys[2] = {y0, y1};
    const MI inx[2] = {in_x0, in_x1}, iny[2] = {in_y0, in_y1};
    I cols[2], rows[2];
    texel_grid(a, g, xs, ys, cols, rows);
    // d/du of (1 - fu, fu) is (-1, 1); d/dv likewise.
    const F wu[2] = {one - fu, fu}, wv[2] = {one - fv, fv}, sign[2] = {F(-1.0f), one};
    BATCHTEX_UNROLL for (int i = 0; i < 2; ++i) BATCHTEX_UNROLL for (int j = 0; j < 2; ++j) {
        const M in = to_fmask(inx[i] & iny[j]);
        off[2 * i + j] = rows[j] + cols[i];
        ws[2 * i + j] = xsimd::select(in, sign[i] * wv[j] * ks, zero);
        wt[2 * i + j] = xsimd::select(in, sign[j] * wu[i] * kt, zero);
    }
}

/// acc += (wa, wb) x (tc, td) in pair layout for the value, (sa, sb) for d/ds and (ta, tb)
/// for d/dt, each where its weight != 0.
BATCHTEX_HOT void add_pair_layout_slopes(const F tc[4], const F td[4], const F& wa, const F& wb,
                                         const F& sa, const F& sb, const F& ta, const F& tb,
                                         PairAcc& v, PairAcc& ps, PairAcc& pt) {
    F c, d;
    pair_layout(wa, wb, c, d);
    add_pair_layout(tc, td, c, d, v);
    pair_layout(sa, sb, c, d);
    add_pair_layout(tc, td, c, d, ps);
    pair_layout(ta, tb, c, d);
    add_pair_layout(tc, td, c, d, pt);
}

/// A bilinear lookup's taps into the paired sums v (add_taps' bits) and its derivatives
/// times `scale` into ps, pt, each texel fetched once: with fetch_pair4 where `paired`
/// (pairs_ok), else texel by texel (any channel count, hardware gathers), the two giving
/// the same bits as for the value (see add_pair_at).
BATCHTEX_HOT void add_taps_slopes(const KernelArgs& a, const LevelGeo& g, const BilinearTaps& k,
                                  const F& s, const F& t, const F& scale, bool paired, PairAcc& v,
                                  PairAcc& ps, PairAcc& pt) {
    I off[4];
    F ws[4], wt[4];  // x0 y0, x0 y1, x1 y0, x1 y1
    bilinear_slope_weights(a, g, s, t, scale, off, ws, wt);
    const F w[4] = {k.w00, k.w01, k.w10, k.w11};
    BATCHTEX_UNROLL for (int j = 0; j < 2; ++j) {
        F tc[4], td[4];
        if (paired) {
            fetch_texel_pair4(a, off[j], tc, td);
        } else {
            F t0[4], t1[4];
            fetch_texel4(a, off[j], t0);
            fetch_texel4(a, off[2 + j], t1);
            BATCHTEX_UNROLL for (int q = 0; q < 4; ++q) pair_layout(t0[q], t1[q], tc[q], td[q]);
        }
        add_pair_layout_slopes(tc, td, w[j], w[2 + j], ws[j], ws[2 + j], wt[j], wt[2 + j], v, ps,
                               pt);
    }
}

/// bilinear_at (the same bits) and its derivatives to ds, dt.
BATCHTEX_HOT Rgba bilinear_slopes_at(const KernelArgs& a, const LevelGeo& g, const F& s, const F& t,
                                     Rgba& ds, Rgba& dt) {
    const BilinearTaps k = bilinear_taps(a, g, s, t, nullptr);
    PairAcc v = zero_pairs(), ps = zero_pairs(), pt = zero_pairs();
    add_taps_slopes(a, g, k, s, t, F(1.0f), pairs_ok(a, pairs_adjacent(a, k)), v, ps, pt);
    ds = fold(ps);
    dt = fold(pt);
    return fold(v);
}

/// (1 - f) lo + f hi, as the reference blends levels; lo itself where f = 0 (the reference
/// skips the next level there, and 0 * hi would turn an Inf or NaN texel of the next level,
/// or of a lane the block computed it for, into NaN).
BATCHTEX_HOT Rgba blend(const Rgba& lo, const Rgba& hi, const F& f) {
    Rgba r;
    const M use = f > F(0.0f);
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) r.c[c] =
        xsimd::select(use, (F(1.0f) - f) * lo.c[c] + f * hi.c[c], lo.c[c]);
    return r;
}

/// A block of requests after the checks every filter shares.
struct Block {
    F s, t;
    F ux, vx, uy, vy;  ///< Jacobian in level-0 texels
    M valid;           ///< s and t finite
};

inline Block load_block(const KernelArgs& a, const float* s, const float* t, const float* dsdx,
                        const float* dtdx, const float* dsdy, const float* dtdy) {
    Block b;
    const F fs = F::load_unaligned(s), ft = F::load_unaligned(t);
    b.valid = ((fs - fs) == F(0.0f)) & ((ft - ft) == F(0.0f));  // NaN and +-Inf fail
    b.s = xsimd::select(b.valid, fs, F(0.5f));
    b.t = xsimd::select(b.valid, ft, F(0.5f));
    b.ux = fpm::sanitize_derivative(F::load_unaligned(dsdx)) * F(a.width0);
    b.vx = fpm::sanitize_derivative(F::load_unaligned(dtdx)) * F(a.height0);
    b.uy = fpm::sanitize_derivative(F::load_unaligned(dsdy)) * F(a.width0);
    b.vy = fpm::sanitize_derivative(F::load_unaligned(dtdy)) * F(a.height0);
    return b;
}

/// Trilinear's two levels for a level of detail (their geometry computed once).
struct TriLevels {
    F f;
    LevelGeo lo, hi;
    bool blend;  ///< some lane has f > 0
};

inline TriLevels tri_levels_at(const KernelArgs& a, const F& level, const F& f) {
    TriLevels r;
    r.f = f;
    r.lo = level_geo(a, level);
    r.blend = xsimd::any(r.f > F(0.0f));
    if (r.blend) r.hi = next_level_geo(a, r.lo);
    return r;
}

/// A lane's level and blend from the real level sizes (reference::split_real_level):
/// lod_at(ux, vx, uy, vy, ks, kt) is the footprint's level of detail for a Jacobian in
/// nominal texels, its axes scaled by ks and kt (1 for J itself). A texture whose levels
/// all have their nominal sizes skips the per-level scaling (the same bits, see
/// fpm::split_real_level), and so does a block whose every lane's level and the next are
/// nominal (lod0 < first_scaled_level - 1: NaN fails): the cube's padded faces of 320, the
/// 256² faces' size, are nominal down to 5 x 5.
template <class LodAt>
BATCHTEX_HOT void split_real_level(const KernelArgs& a, const Block& b, LodAt&& lod_at, F& level,
                                   F& f) {
    const F lod0 = lod_at(b.ux, b.vx, b.uy, b.vy, F(1.0f), F(1.0f));
    if (!a.real_levels || xsimd::all(lod0 < F(float(a.first_scaled_level - 1)))) {
        fpm::split_level(lod0, a.nlevels, level, f);
        return;
    }
    fpm::split_real_level(
        lod0, a.nlevels,
        [&](const F& l) {
            const I li = xsimd::to_int(l);
            const F ks = bits_to_float(lookup(a.level_scale_s, li)),
                    kt = bits_to_float(lookup(a.level_scale_t, li));
            return lod_at(b.ux * ks, b.vx * kt, b.uy * ks, b.vy * kt, ks, kt);
        },
        level, f);
}

/// Both levels' taps in one sum, the blend weights folded into the tap weights: where
/// f = 0 the lower level's weights are bilinear's bits and the upper level's are zero, so
/// such a lane gets bilinear's result whatever the rest of the block does.
BATCHTEX_HOT Rgba trilinear_at(const KernelArgs& a, const TriLevels& l, const F& s, const F& t) {
    if (!l.blend) return bilinear_at(a, l.lo, s, t);
    const F f0 = F(1.0f) - l.f;
    const BilinearTaps lo = bilinear_taps(a, l.lo, s, t, &f0);
    const BilinearTaps hi = bilinear_taps(a, l.hi, s, t, &l.f);
    if (pairs_ok(a, pairs_adjacent(a, lo) & pairs_adjacent(a, hi))) {
        PairAcc p = zero_pairs();
        add_taps(a, l.lo, lo, p);
        add_taps(a, l.hi, hi, p);
        return fold(p);
    }
    Rgba c0 = zero4(), c1 = zero4();
    add_taps(a, l.lo, lo, c0, c1);
    add_taps(a, l.hi, hi, c0, c1);
    return add4(c0, c1);
}

/// trilinear_at (the same bits) and its derivatives, both levels' bilinear derivatives
/// blended, to ds, dt.
BATCHTEX_HOT Rgba trilinear_slopes_at(const KernelArgs& a, const TriLevels& l, const F& s,
                                      const F& t, Rgba& ds, Rgba& dt) {
    if (!l.blend) return bilinear_slopes_at(a, l.lo, s, t, ds, dt);
    const F f0 = F(1.0f) - l.f;
    const BilinearTaps lo = bilinear_taps(a, l.lo, s, t, &f0);
    const BilinearTaps hi = bilinear_taps(a, l.hi, s, t, &l.f);
    const bool paired = pairs_ok(a, pairs_adjacent(a, lo) & pairs_adjacent(a, hi));
    PairAcc v = zero_pairs(), ps = zero_pairs(), pt = zero_pairs();
    add_taps_slopes(a, l.lo, lo, s, t, f0, paired, v, ps, pt);
    add_taps_slopes(a, l.hi, hi, s, t, l.f, paired, v, ps, pt);
    ds = fold(ps);
    dt = fold(pt);
    return fold(v);
}

inline F nearest_level(const KernelArgs& a, const Block& b) {
    if (!a.mipmap) return F(0.0f);
    const F size = fpm::footprint_size(b.ux, b.vx, b.uy, b.vy, a.norm);
    return fpm::nearest_level(fpm::level_of_detail(size, a.lod_bias), a.nlevels);
}

// The filters (see the matching file in src/reference/ for each one's definition).

inline Rgba point_block(const KernelArgs& a, const Block& b) {
    const LevelGeo g = level_geo(a, nearest_level(a, b));
    const F x = xsimd::floor(fpm::reduce_coord(b.s, a.swrap, base::kFarCoord) * g.w);
    const F y = xsimd::floor(fpm::reduce_coord(b.t, a.twrap, base::kFarCoord) * g.h);
    MI inside(true);
    const I xi = wrap_near(xsimd::to_int(x), g.wi, a.swrap, inside);
    const I yi = wrap_near(xsimd::to_int(y), g.hi, a.twrap, inside);
    Rgba acc = zero4();
    add_weighted(a, texel_offset(a, g, xi, yi), xsimd::select(to_fmask(inside), F(1.0f), F(0.0f)),
                 acc);
    return acc;
}

inline void catmull_rom_weights(const F& f, F w[4]) {
    const F f2 = f * f, f3 = f2 * f, h(0.5f);
    w[0] = h * (-f3 + F(2.0f) * f2 - f);
    w[1] = h * (F(3.0f) * f3 - F(5.0f) * f2 + F(2.0f));
    w[2] = h * (F(-3.0f) * f3 + F(4.0f) * f2 + f);
    w[3] = h * (f3 - f2);
}

/// The weights' derivatives in f.
inline void catmull_rom_slopes(const F& f, F w[4]) {
    const F f2 = f * f, h(0.5f);
    w[0] = h * (F(-3.0f) * f2 + F(4.0f) * f - F(1.0f));
    w[1] = h * (F(9.0f) * f2 - F(10.0f) * f);
    w[2] = h * (F(-9.0f) * f2 + F(8.0f) * f + F(1.0f));
    w[3] = h * (F(3.0f) * f2 - F(2.0f) * f);
}

/// With D, also the derivatives in s and t to ds, dt (each texel fetched once).
template <bool D>
inline Rgba bicubic_block(const KernelArgs& a, const Block& b, Rgba* ds, Rgba* dt) {
    const LevelGeo g = level_geo(a, nearest_level(a, b));
    const F u = fpm::reduce_coord(b.s, a.swrap, base::kFarCoord) * g.w - F(0.5f);
    const F v = fpm::reduce_coord(b.t, a.twrap, base::kFarCoord) * g.h - F(0.5f);
    const F u0 = xsimd::floor(u), v0 = xsimd::floor(v);
    F wu[4], wv[4];
    catmull_rom_weights(u - u0, wu);
    catmull_rom_weights(v - v0, wv);
    const I iu = xsimd::to_int(u0), iv = xsimd::to_int(v0), hi = g.hi;
    F su[4], sv[4], ks, kt;
    if constexpr (D) {
        catmull_rom_slopes(u - u0, su);
        catmull_rom_slopes(v - v0, sv);
        ks = g.w * fpm::coord_slope(b.s, a.swrap, base::kFarCoord);
        kt = g.h * fpm::coord_slope(b.t, a.twrap, base::kFarCoord);
    }
    // The 16 taps from columns xs and rows ys (wrapped), zero-weighted outside a black edge
    // (inx, iny). Each row's taps as two pairs, columns (0, 1) and (2, 3), in paired sums:
    // with fetch_pair4 where every lane's pairs are adjacent texels in memory (pairs_ok),
    // else texel by texel, the same bits either way (see add_pair_at). kAll: every tap of
    // every lane inside (no weight to clear).
    auto sum = [&](const I(&xs)[4], const I(&ys)[4], const MI(&inx)[4], const MI(&iny)[4],
                   bool paired, auto all_inside) {
        constexpr bool kAll = decltype(all_inside)::value;
        I cols[4], rows[4];
        texel_grid(a, g, xs, ys, cols, rows);
        PairAcc val = zero_pairs(), ps = zero_pairs(), pt = zero_pairs();
        const F zero(0.0f);
        auto in = [&](const M& m, const F& w) { return kAll ? w : xsimd::select(m, w, zero); };
        BATCHTEX_UNROLL for (int j = 0; j < 4; ++j) BATCHTEX_UNROLL for (int h = 0; h < 2; ++h) {
            const int i0 = 2 * h, i1 = 2 * h + 1;
            M in0(true), in1(true);
            if constexpr (!kAll) in0 = to_fmask(inx[i0] & iny[j]), in1 = to_fmask(inx[i1] & iny[j]);
            const F w0 = in(in0, wu[i0] * wv[j]), w1 = in(in1, wu[i1] * wv[j]);
            F tc[4], td[4];
            if (paired) {
                fetch_texel_pair4(a, rows[j] + cols[i0], tc, td);
            } else {
                F t0[4], t1[4];
                fetch_texel4(a, rows[j] + cols[i0], t0);
                fetch_texel4(a, rows[j] + cols[i1], t1);
                BATCHTEX_UNROLL for (int q = 0; q < 4; ++q) pair_layout(t0[q], t1[q], tc[q], td[q]);
            }
            if constexpr (D) {
                add_pair_layout_slopes(tc, td, w0, w1, in(in0, su[i0] * ks * wv[j]),
                                       in(in1, su[i1] * ks * wv[j]), in(in0, wu[i0] * (sv[j] * kt)),
                                       in(in1, wu[i1] * (sv[j] * kt)), val, ps, pt);
            } else {
                F wc, wd;
                pair_layout(w0, w1, wc, wd);
                add_pair_layout(tc, td, wc, wd, val);
            }
        }
        if constexpr (D) *ds = fold(ps), *dt = fold(pt);
        return fold(val);
    };
    I xs[4], ys[4];
    MI inx[4] = {MI(true), MI(true), MI(true), MI(true)}, iny[4] = {inx[0], inx[0], inx[0], inx[0]};
    // Every lane's 4 x 4 cell inside the level: every wrap mode is the identity there
    // (wrap_near's bits), nothing is outside a black edge, and each pair is two adjacent
    // columns.
    const bool inside =
        xsimd::all((iu >= I(1)) & (iu + I(2) < g.wi) & (iv >= I(1)) & (iv + I(2) < hi));
    // Pairs (0, 1) and (2, 3) not split by a tile's end, where the pyramid is tiled.
    auto in_one_tile = [&](MI adjacent) {
        if (!a.tiled) return adjacent;
        return adjacent & ((xs[0] & I(kTileSize - 1)) != I(kTileSize - 1)) &
               ((xs[2] & I(kTileSize - 1)) != I(kTileSize - 1));
    };
    if (inside) {
        BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) xs[k] = iu + I(k - 1), ys[k] = iv + I(k - 1);
        return sum(xs, ys, inx, iny, pairs_ok(a, in_one_tile(MI(true))), std::true_type{});
    }
    BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) {
        xs[k] = wrap_near(iu + I(k - 1), g.wi, a.swrap, inx[k]);
        ys[k] = wrap_near(iv + I(k - 1), hi, a.twrap, iny[k]);
    }
    const MI adjacent = (xs[1] == xs[0] + I(1)) & (xs[3] == xs[2] + I(1));
    return sum(xs, ys, inx, iny, pairs_ok(a, in_one_tile(adjacent)), std::false_type{});
}

/// The block reduced for the wrap modes, its footprints reflected with their centres
/// (fpm::reduce_request), for the filters whose footprint has a direction.
BATCHTEX_HOT Block reduce_block(const KernelArgs& a, Block b) {
    fpm::reduce_request(b.s, b.t, b.ux, b.vx, b.uy, b.vy, a.swrap, a.twrap, base::kFarCoord);
    return b;
}

/// ewa's level of detail for a Jacobian (fpm::minor_lod).
struct MinorLod {
    float max_aniso, bias;
    BATCHTEX_HOT F operator()(const F& ux, const F& vx, const F& uy, const F& vy, const F&,
                              const F&) const {
        return fpm::minor_lod(fpm::ellipse(ux, vx, uy, vy), max_aniso, bias);
    }
};

/// aniso's level of detail for a Jacobian (fpm::aniso_lod).
struct AnisoLod {
    float max_aniso, exp2_bias;
    BATCHTEX_HOT F operator()(const F& ux, const F& vx, const F& uy, const F& vy, const F& ks,
                              const F& kt) const {
        const fpm::Ellipse<F> e = fpm::ellipse(ux, vx, uy, vy);
        return fpm::aniso_lod(e, max_aniso, exp2_bias, fpm::aniso_tent2(e, ks, kt));
    }
};

/// Row n (per lane, n a probe count) of aniso's line table: one 16-byte load a lane.
BATCHTEX_HOT void aniso_line_row(const F& n, F& inv_std, F& w0, F& r0, F& q) {
    static_assert(sizeof(fpm::AnisoLineRow) == 4 * sizeof(float), "rows of four floats");
    fetch4(&fpm::aniso_line_table().row[0].inv_std, xsimd::to_int(n) * I(4), false, inv_std, w0, r0,
           q);
}

/// n bilinear probes on each lane's level g along the major axis, spread by sd level-0
/// texels (reference probe_line): the weighted mean. Each probe's weight is folded into its
/// taps' weights, and the taps are summed over the whole line before one fold. With D, also
/// the derivatives in the centre (the probes' bilinear derivatives' weighted mean) to ds, dt.
template <bool D>
BATCHTEX_HOT Rgba probe_line(const KernelArgs& a, const LevelGeo& g, const F& n, const F& sd,
                             const fpm::Ellipse<F>& e, const F& s, const F& t, Rgba* ds, Rgba* dt) {
    F inv_std, w0, r0, q;
    aniso_line_row(n, inv_std, w0, r0, q);
    const F length = sd * inv_std;
    const F line_s = e.du * length / F(a.width0), line_t = e.dv * length / F(a.height0);
    fpm::AnisoWalk<F> walk = fpm::aniso_walk(n, w0, r0, q);
    PairAcc pairs = zero_pairs();
    PairAcc slope_s = zero_pairs(), slope_t = zero_pairs();  // with D
    F wsum(0.0f);
    const int count = max_lane(n);
    // A line whose probes' cells all lie a texel or more inside the level (a probe lies
    // within half the line of s, t): no wrap to apply, in a linear pyramid every pair of
    // taps adjacent, and in a tiled one each probe's rows and pairs found from its first
    // texel (add_taps_tiled_inside). (Without derivatives; those take the general loop. The two
    // loops are kept apart: one loop with the choice inside measured 511 instructions a request on
    // the ground plane against 479.)
    const F half_s = F(0.5f) * xsimd::abs(line_s), half_t = F(0.5f) * xsimd::abs(line_t);
    if (!D && xsimd::all(((s - half_s) * g.w >= F(1.0f)) & ((s + half_s) * g.w <= g.w - F(1.0f)) &
                         ((t - half_t) * g.h >= F(1.0f)) & ((t + half_t) * g.h <= g.h - F(1.0f)))) {
        const bool rgba_loads = kPairFetch && a.nchannels == 4 && !a.hw_gather;
        const bool paired = rgba_loads && !a.tiled, tiled_pairs = rgba_loads && a.tiled;
        for (int i = 0; i < count; ++i, walk.step()) {
            // Lanes past their probe count weigh 0 and fetch at the centre: their walk runs
            // on past the line's end, out of the level.
            const M live = F(float(i)) < n;
            const F wt = xsimd::select(live, walk.w, F(0.0f));
            wsum = wsum + wt;
            const F ps = xsimd::select(live, s + walk.x * line_s, s),
                    pt = xsimd::select(live, t + walk.x * line_t, t);
            const BilinearTaps k = bilinear_taps_inside(g, ps, pt, wt);
            // (Without RGBA loads pairs_ok is false: the general path.)
            if (paired)
                add_taps(a, g, k, pairs);
            else if (tiled_pairs)
                add_taps_tiled_inside(a, g, k, pairs);
            else
                add_taps_general(a, g, k, pairs);
        }
    } else {
        for (int i = 0; i < count; ++i, walk.step()) {
            // Lanes past their probe count weigh 0, and zero-weight taps add nothing (their
            // probe may hold a NaN texel).
            const F wt = xsimd::select(F(float(i)) < n, walk.w, F(0.0f));
            wsum = wsum + wt;
            const F ps = s + walk.x * line_s, pt = t + walk.x * line_t;
            const BilinearTaps k = bilinear_taps(a, g, ps, pt, &wt);
            if constexpr (D)
                add_taps_slopes(a, g, k, ps, pt, wt, pairs_ok(a, pairs_adjacent(a, k)), pairs,
                                slope_s, slope_t);
            else if (pairs_ok(a, pairs_adjacent(a, k)))
                add_taps(a, g, k, pairs);
            else
                add_taps_general(a, g, k, pairs);
        }
    }
    Rgba r = fold(pairs);
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) r.c[c] = r.c[c] / wsum;
    if constexpr (D) {
        const Rgba gs = fold(slope_s), gt = fold(slope_t);
        BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) {
            ds->c[c] = gs.c[c] / wsum;
            dt->c[c] = gt.c[c] / wsum;
        }
    }
    return r;
}

/// Aniso's footprint decisions for a block (reference::aniso_setup; shared with its
/// stochastic draw): the reduced block, the level-0 ellipse, the lower level and the blend,
/// the two levels' probe counts and the line's spread.
struct AnisoSetup {
    Block b;
    fpm::Ellipse<F> e;
    F level, f, lower, upper, sd;
};

BATCHTEX_HOT AnisoSetup aniso_setup(const KernelArgs& a, const Block& in) {
    AnisoSetup d;
    d.b = reduce_block(a, in);
    const Block& b = d.b;
    d.e = fpm::ellipse(b.ux, b.vx, b.uy, b.vy);
    split_real_level(a, b, AnisoLod{a.max_aniso, a.exp2_bias}, d.level, d.f);
    // The counts from J in the chosen level's texels (reference::aniso).
    fpm::Ellipse<F> el = d.e;
    F ks(1.0f), kt(1.0f);
    const I li = xsimd::to_int(d.level);
    if (a.real_levels) {
        ks = bits_to_float(lookup(a.level_scale_s, li));
        kt = bits_to_float(lookup(a.level_scale_t, li));
        el = fpm::ellipse(b.ux * ks, b.vx * kt, b.uy * ks, b.vy * kt);
    }
    const F next_texel = bits_to_float((li + I(128)) << 23);  // 2^(level + 1)
    fpm::aniso_plan(el, a.max_aniso, a.exp2_bias, fpm::aniso_tent2(el, ks, kt), a.nlevels,
                    next_texel, d.lower, d.upper);
    d.sd = fpm::aniso_line_sd(d.e, a.max_aniso);
    return d;
}

/// ds, dt in the reduced coordinates times the reductions' slopes at the request's s, t.
BATCHTEX_HOT void apply_coord_slopes(const KernelArgs& a, const Block& in, Rgba& ds, Rgba& dt) {
    const F ks = fpm::coord_slope(in.s, a.swrap, base::kFarCoord);
    const F kt = fpm::coord_slope(in.t, a.twrap, base::kFarCoord);
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) ds.c[c] = ds.c[c] * ks, dt.c[c] = dt.c[c] * kt;
}

template <bool D>
inline Rgba aniso_block(const KernelArgs& a, const Block& in, Rgba* ds, Rgba* dt) {
    const AnisoSetup d = aniso_setup(a, in);
    const TriLevels levels = tri_levels_at(a, d.level, d.f);
    const Rgba lo = probe_line<D>(a, levels.lo, d.lower, d.sd, d.e, d.b.s, d.b.t, ds, dt);
    if constexpr (D) {
        Rgba r = lo;
        if (levels.blend) {
            Rgba hi_ds = zero4(), hi_dt = zero4();
            const Rgba hi =
                probe_line<D>(a, levels.hi, d.upper, d.sd, d.e, d.b.s, d.b.t, &hi_ds, &hi_dt);
            r = blend(lo, hi, d.f);
            *ds = blend(*ds, hi_ds, d.f);
            *dt = blend(*dt, hi_dt, d.f);
        }
        apply_coord_slopes(a, in, *ds, *dt);
        return r;
    }
    if (!levels.blend) return lo;
    return blend(lo, probe_line<D>(a, levels.hi, d.upper, d.sd, d.e, d.b.s, d.b.t, ds, dt), d.f);
}

/// EWA's texel columns x0, x0 + 1, ... of a row, wrapped: the first with wrap_index, the
/// rest by stepping (periodic: i, mirror: i mod 2n, clamp and black: the raw index).
struct EwaColumns {
    Wrap w;
    I i, n;
    BATCHTEX_HOT EwaColumns(const F& x0, const LevelGeo& g, Wrap wrap) : w(wrap), n(g.wi) {
        M unused(true);
        switch (w) {
            case Wrap::Periodic:
                i = xsimd::to_int(wrap_index(x0, g.w, Wrap::Periodic, unused));
                break;
            case Wrap::Mirror: {
                const F n2 = g.w + g.w;
                i = xsimd::to_int(x0 - n2 * xsimd::floor(x0 / n2));
                break;
            }
            default:
                i = xsimd::to_int(x0);
                break;
        }
    }
    BATCHTEX_HOT void step() {
        i = i + I(1);
        if (w == Wrap::Periodic) i = xsimd::select(i == n, I(0), i);
        if (w == Wrap::Mirror) i = xsimd::select(i == n + n, I(0), i);
    }
    BATCHTEX_HOT I index(M& inside) const {
        switch (w) {
            case Wrap::Periodic:
                return i;
            case Wrap::Mirror:
                return xsimd::select(i < n, i, n + n - I(1) - i);
            case Wrap::Black:
                inside = inside & to_fmask((i >= I(0)) & (i < n));
                [[fallthrough]];
            case Wrap::Clamp:
                return xsimd::min(xsimd::max(i, I(0)), n - I(1));
        }
        return i;
    }
};

/// EWA's Gaussian along a row: exp at every kEwaWalk-th column, and between them the exact
/// ratios of neighbours (exp(-q/2) is a Gaussian in the column: each ratio is the last
/// times exp(-ia)), two multiplies a texel instead of an exp. The steps' rounding is below
/// that of q itself in float, whose large terms cancel far from the centre: in a float
/// simulation of 30000 random rows the walk's worst weight was 8e-5 relative off the exact
/// Gaussian, an exp of each column's float q 1.6e-4.
constexpr int kEwaWalk = 8;

/// One EWA pass on each lane's level (see reference::ewa_level). With D, also the
/// derivatives in the (reduced) centre s, t to ds, dt, the normaliser's included.
template <bool D>
inline Rgba ewa_at(const KernelArgs& a, const F& level, const F& s, const F& t, const F& major,
                   const F& minor, const F& du, const F& dv, Rgba* ds, Rgba* dt) {
    const LevelGeo g = level_geo(a, level);
    const F scale = exp2_neg(g.level);
    const F cap = xsimd::select(level == F(float(a.nlevels - 1)), F(float(base::kEwaMaxAxisTop)),
                                F(float(base::kEwaMaxAxis)));
    const F a1 = xsimd::min(major * scale, cap), a2 = xsimd::min(minor * scale, cap);
    const F l1 = F(0.25f) * a1 * a1, l2 = F(0.25f) * a2 * a2;
    const F rx = g.w / F(a.width0) / scale, ry = g.h / F(a.height0) / scale;
    F suu = rx * rx * (l1 * du * du + l2 * dv * dv) + F(0.25f);
    F svv = ry * ry * (l1 * dv * dv + l2 * du * du) + F(0.25f);
    F suv = rx * ry * (l1 - l2) * du * dv;
    // An axis already 1 texel across (rx or ry > 1): its extent capped as on the 1x1 level,
    // as the reference does.
    const F vmax(float(0.25 * base::kEwaMaxAxisTop * base::kEwaMaxAxisTop + 0.25));
    const auto cu = (rx > F(1.0f)) & (suu > vmax), cv = (ry > F(1.0f)) & (svv > vmax);
    suv = xsimd::select(cu, suv * xsimd::sqrt(vmax / suu), suv);
    suu = xsimd::select(cu, vmax, suu);
    suv = xsimd::select(cv, suv * xsimd::sqrt(vmax / svv), suv);
    svv = xsimd::select(cv, vmax, svv);
    const F det = suu * svv - suv * suv;
    const F ia = svv / det, ib = -suv / det, ic = suu / det;
    const F qmax(float(2.0 * base::kEwaCutoff));
    const F edge(float(std::exp(-base::kEwaCutoff)));

    // Along a row q grows by ia (2 dx + 1) + b2 dy a column, and that by 2 ia: the Gaussian's
    // ratio between neighbours changes by exp(-ia) a column.
    const F ratio_step = exp_fast(-ia);
    // The walk's values are held at e^-34 and up: inside a span every weight is above e^-4
    // and every ratio above e^-8, so only lanes past their span are held, where their
    // products would otherwise fall into subnormals (a microcode assist an operation).
    const F kWalkFloor(-34.0f), kWalkMin(1.7e-15f);

    const F uc = s * g.w - F(0.5f), vc = t * g.h - F(0.5f);
    const F ext_v = xsimd::sqrt(qmax * svv);
    const F y0 = xsimd::ceil(vc - ext_v), y1 = xsimd::floor(vc + ext_v);
    Rgba acc = zero4();
    F wsum(0.0f);
    // With D: the weighted sums' and the weight sum's derivatives in uc and vc.
    Rgba acc_u = zero4(), acc_v = zero4();
    F wsum_u(0.0f), wsum_v(0.0f);
    const int rows = max_lane(y1 - y0 + F(1.0f));
    for (int r = 0; r < rows; ++r) {
        const F y = y0 + F(float(r));
        const F dy = y - vc;
        const F disc = ib * ib * dy * dy - ia * (ic * dy * dy - qmax);
        const M row_active = (y <= y1) & (disc > F(0.0f));
        const F root = xsimd::sqrt(xsimd::max(disc, F(0.0f)));
        const F x0 = xsimd::ceil(uc + (-ib * dy - root) / ia);
        const F x1 = xsimd::floor(uc + (-ib * dy + root) / ia);
        const int cols = max_lane(xsimd::select(row_active, x1 - x0 + F(1.0f), F(0.0f)));
        M in_y(true);
        const F yi = wrap_index(y, g.h, a.twrap, in_y);
        if (cols <= 0) continue;
        const I row = row_offset(a, g, xsimd::to_int(yi));
        const F b2 = F(2.0f) * ib, cyy = ic * dy * dy;
        F gauss(0.0f), ratio(0.0f);  // set at k = 0
        // Column k's weight (the walk) and, where some lane's is non-zero, its texel: index
        // (inside) gives the column's wrapped index, clearing inside outside a black edge.
        auto column = [&](int k, auto&& index) {
            const F x = x0 + F(float(k));
            const F dx = x - uc;
            if (k % kEwaWalk == 0) {
                const F q = ia * dx * dx + b2 * dx * dy + cyy;
                gauss = exp_fast(xsimd::max(F(-0.5f) * q, kWalkFloor));
                ratio = exp_fast(xsimd::min(
                    xsimd::max(F(-0.5f) * (ia * (dx + dx + F(1.0f)) + b2 * dy), kWalkFloor),
                    F(80.0f)));
            } else {
                gauss = xsimd::max(gauss * ratio, kWalkMin);
                ratio = xsimd::max(ratio * ratio_step, kWalkMin);
            }
            const F w =
                xsimd::select(row_active & (x <= x1), xsimd::max(gauss - edge, F(0.0f)), F(0.0f));
            if (!xsimd::any(w != F(0.0f))) return;  // adds nothing anywhere
            wsum = wsum + w;
            M inside = in_y;
            const I xi = index(inside);
            if constexpr (D) {
                // dw/duc = gauss (a dx + b dy), dw/dvc = gauss (b dx + c dy) where w > 0.
                const M pos = w > F(0.0f);
                const F wu = xsimd::select(pos, gauss * (ia * dx + ib * dy), F(0.0f));
                const F wv = xsimd::select(pos, gauss * (ib * dx + ic * dy), F(0.0f));
                wsum_u = wsum_u + wu, wsum_v = wsum_v + wv;
                add_weighted_slopes(a, row + column_offset(a, xi),
                                    xsimd::select(inside, w, F(0.0f)),
                                    xsimd::select(inside, wu, F(0.0f)),
                                    xsimd::select(inside, wv, F(0.0f)), acc, acc_u, acc_v);
            } else {
                add_weighted(a, row + column_offset(a, xi), xsimd::select(inside, w, F(0.0f)), acc);
            }
        };
        if (xsimd::all((x0 >= F(0.0f)) & (x0 + F(float(cols - 1)) < g.w))) {
            // Every lane's columns inside the level: there every wrap mode is the identity
            // (EwaColumns' indices exactly), so the columns step with no wrap.
            const I xi0 = xsimd::to_int(x0);
            for (int k = 0; k < cols; ++k) column(k, [&](M&) { return xi0 + I(k); });
        } else {
            // Column indices step by one from x0: wrapped once with the general wrap, then
            // incrementally (exactly reference::wrap_index for every x).
            EwaColumns col(x0, g, a.swrap);
            for (int k = 0; k < cols; ++k, col.step())
                column(k, [&](M& inside) { return col.index(inside); });
        }
    }
    if constexpr (D) {
        // d(A / S) = (dA - (A / S) dS) / S; duc/ds = width, dvc/dt = height.
        BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) {
            const F mean = acc.c[c] / wsum;
            ds->c[c] = (acc_u.c[c] - mean * wsum_u) / wsum * g.w;
            dt->c[c] = (acc_v.c[c] - mean * wsum_v) / wsum * g.h;
        }
    }
    BATCHTEX_UNROLL for (int c = 0; c < 4; ++c) acc.c[c] = acc.c[c] / wsum;
    return acc;
}

template <bool D>
inline Rgba ewa_block(const KernelArgs& a, const Block& in, Rgba* ds, Rgba* dt) {
    const Block b = reduce_block(a, in);
    const fpm::Ellipse<F> e = fpm::ellipse(b.ux, b.vx, b.uy, b.vy);
    const F minor = fpm::ewa_minor(e, a.max_aniso);
    F level, f;
    split_real_level(a, b, MinorLod{a.max_aniso, a.lod_bias}, level, f);
    const F s = b.s, t = b.t;
    const Rgba lo = ewa_at<D>(a, level, s, t, e.major, minor, e.du, e.dv, ds, dt);
    if constexpr (D) {
        Rgba r = lo;
        if (xsimd::any(f > F(0.0f))) {
            const F next = xsimd::min(level + F(1.0f), F(float(a.nlevels - 1)));
            Rgba hi_ds, hi_dt;
            const Rgba hi = ewa_at<D>(a, next, s, t, e.major, minor, e.du, e.dv, &hi_ds, &hi_dt);
            r = blend(lo, hi, f);
            *ds = blend(*ds, hi_ds, f);
            *dt = blend(*dt, hi_dt, f);
        }
        apply_coord_slopes(a, in, *ds, *dt);
        return r;
    }
    if (!xsimd::any(f > F(0.0f))) return lo;
    const F next = xsimd::min(level + F(1.0f), F(float(a.nlevels - 1)));
    return blend(lo, ewa_at<D>(a, next, s, t, e.major, minor, e.du, e.dv, ds, dt), f);
}

/// The filter's result; with D, its derivatives in s and t to ds, dt (zeroed here).
template <Filter Fl, bool D>
inline Rgba filter_block(const KernelArgs& a, const Block& b, Rgba* ds, Rgba* dt) {
    if constexpr (D) *ds = zero4(), *dt = zero4();  // point: piecewise constant, 0
    if constexpr (Fl == Filter::Point) return point_block(a, b);
    if constexpr (Fl == Filter::Bicubic) return bicubic_block<D>(a, b, ds, dt);
    if constexpr (Fl == Filter::Aniso) return aniso_block<D>(a, b, ds, dt);
    if constexpr (Fl == Filter::EWA) return ewa_block<D>(a, b, ds, dt);
}

/// How many blocks run_block interleaves: the filters with a long footprint chain (size,
/// log2, level geometry) before their first texel load plan every block of a group before
/// fetching any, so that the out-of-order core overlaps one block's chain with another's
/// loads.
template <Filter Fl>
constexpr int kGroup = Fl == Filter::Bilinear || Fl == Filter::Trilinear ? 2 : 1;

/// Trilinear's level of detail for a Jacobian in level-0 texels.
BATCHTEX_HOT F trilinear_lod(const KernelArgs& a, const F& ux, const F& vx, const F& uy,
                             const F& vy) {
    return fpm::level_of_detail(fpm::footprint_size(ux, vx, uy, vy, a.norm), a.lod_bias);
}

/// Trilinear in two steps: the levels (plan), then the lookup.
inline TriLevels trilinear_plan(const KernelArgs& a, const Block& b) {
    F level, f;
    split_real_level(
        a, b,
        [&](const F& ux, const F& vx, const F& uy, const F& vy, const F&, const F&) {
            return trilinear_lod(a, ux, vx, uy, vy);
        },
        level, f);
    return tri_levels_at(a, level, f);
}

// ---- prefetch: the rows a block ahead will read ------------------------------------------
// Incoherent requests on a large texture miss the caches at every texel, and one block's
// chain (footprint, level, taps) leaves the out-of-order core only a block's misses in
// flight. Touching the rows of a block kPrefetchAhead blocks ahead puts that many blocks'
// misses in flight. It recomputes the block's level, which costs up to 1.5x on requests
// whose texels are in cache, so a range prefetches only where prefetch_pays.

/// Bytes per texel value in this TU's format.
constexpr size_t kValueBytes = kTexelFormat == TexelFormat::Float   ? 4
                               : kTexelFormat == TexelFormat::UInt8 ? 1
                                                                    : 2;

/// Blocks between the one prefetched and the one run (2 to 16 measured on random requests
/// on a 2048^2 texture: 8 best, 16 within 3%).
constexpr size_t kPrefetchAhead = 8;

/// Textures smaller than this are taken to be in cache.
constexpr size_t kPrefetchMinBytes = size_t(4) << 20;

/// Whether requests [begin, end) prefetch: the texture is large and most of the first 64
/// requests lie farther from their predecessor than 8 footprints (in level-0 texels, a
/// footprint at least one texel). Neighbouring pixels' requests, a footprint apart, reuse
/// each other's cache lines; random ones do not.
inline bool prefetch_pays(const KernelArgs& a, size_t begin, size_t end) {
    if (a.nlevels < 1 ||
        size_t(uint32_t(a.level_offset[a.nlevels - 1])) * kValueBytes < kPrefetchMinBytes)
        return false;
    const size_t m = end - begin < 64 ? end - begin : 64;
    size_t far = 0;
    for (size_t i = begin + 1; i < begin + m; ++i) {
        const float du = (a.s[i] - a.s[i - 1]) * a.width0, dv = (a.t[i] - a.t[i - 1]) * a.height0;
        const float fp = std::fabs(a.dsdx[i]) * a.width0 + std::fabs(a.dtdx[i]) * a.height0 +
                         std::fabs(a.dsdy[i]) * a.width0 + std::fabs(a.dtdy[i]) * a.height0 + 1.0f;
        if (!(du * du + dv * dv <= 64.0f * fp * fp)) ++far;  // NaN counts as far
    }
    return 2 * far > m;
}

/// Prefetches rows first .. first + NR - 1 around (s, t)'s bilinear cell (x0, y0) on each
/// lane's level g, at columns x0 + first and x0 + first + NC - 1: the texels the lookup
/// reads, whose row may span two cache lines (clamped into the level, so a wrapped edge
/// texel may be missed, which costs only its miss). NC 1: one column.
template <int NR, int NC>
BATCHTEX_HOT void prefetch_rows(const KernelArgs& a, const LevelGeo& g, const F& s, const F& t,
                                int first, float shift = -0.5f) {
    const F u = fpm::reduce_coord(s, a.swrap, base::kFarCoord) * g.w + F(shift);
    const F v = fpm::reduce_coord(t, a.twrap, base::kFarCoord) * g.h + F(shift);
    const I x = xsimd::to_int(xsimd::floor(u)) + I(first);
    const I y = xsimd::to_int(xsimd::floor(v)) + I(first);
    constexpr int kCols = NC > 1 ? 2 : 1;
    I xc[kCols];
    xc[0] = xsimd::max(xsimd::min(x, g.wi - I(1)), I(0));
    if constexpr (NC > 1) xc[kCols - 1] = xsimd::max(xsimd::min(x + I(NC - 1), g.wi - I(1)), I(0));
    alignas(64) int32_t off[NR][kCols][W];
    BATCHTEX_UNROLL for (int r = 0; r < NR; ++r) {
        const I yr = xsimd::max(xsimd::min(y + I(r), g.hi - I(1)), I(0));
        BATCHTEX_UNROLL for (int c = 0; c < kCols; ++c) texel_offset(a, g, xc[c], yr)
            .store_aligned(off[r][c]);
    }
    const char* base = static_cast<const char*>(a.data);
    BATCHTEX_UNROLL for (int r = 0; r < NR; ++r) BATCHTEX_UNROLL for (int c = 0; c < kCols; ++c)
        BATCHTEX_UNROLL for (int l = 0; l < W; ++l)
            __builtin_prefetch(base + size_t(uint32_t(off[r][c][l])) * kValueBytes);
}

/// Prefetches what block k (in[j] + k) will read, for the filters whose reads are a small
/// fixed grid: each row's first and last texel, since a row of two or four texels spans two
/// cache lines in most cells (random requests on a 2048^2 RGBA float texture, AVX2 on Zen 3,
/// against no prefetch: point 0.67-0.74x the time; against the first texel's line alone,
/// bicubic 0.75x; against no prefetch, bilinear 0.82-0.87x and trilinear 0.86-0.90x, on
/// 8-bit sRGB codes 0.57x and 0.61-0.67x).
template <Filter Fl>
BATCHTEX_HOT void prefetch_block(const KernelArgs& a, const float* const in[6], size_t k) {
    const Block b = load_block(a, in[0] + k, in[1] + k, in[2] + k, in[3] + k, in[4] + k, in[5] + k);
    if constexpr (Fl == Filter::Point)
        prefetch_rows<1, 1>(a, level_geo(a, nearest_level(a, b)), b.s, b.t, 0, 0.0f);
    else if constexpr (Fl == Filter::Bicubic)
        prefetch_rows<4, 4>(a, level_geo(a, nearest_level(a, b)), b.s, b.t, -1);
    else if constexpr (Fl == Filter::Bilinear)
        prefetch_rows<2, 2>(a, level_geo(a, nearest_level(a, b)), b.s, b.t, 0);
    else if constexpr (Fl == Filter::Trilinear) {
        // The lower nominal level and the next: trilinear_plan's real level sizes would
        // double the prefetch's cost, and a level off by one on a non-power-of-two texture
        // costs only its misses.
        F level, f;
        fpm::split_level(trilinear_lod(a, b.ux, b.vx, b.uy, b.vy), a.nlevels, level, f);
        const LevelGeo lo = level_geo(a, level);
        prefetch_rows<2, 2>(a, lo, b.s, b.t, 0);
        prefetch_rows<2, 2>(a, next_level_geo(a, lo), b.s, b.t, 0);
    }
}

BATCHTEX_HOT void store_block(const KernelArgs& a, const Block& b, const Rgba& r, float* out,
                              size_t stride, const F& fill) {
    for (int c = 0; c < a.nchannels_out; ++c) {
        const F v = c < a.nchannels ? xsimd::select(b.valid, r.c[c], fill) : fill;
        v.store_unaligned(out + c * stride);
    }
}
BATCHTEX_HOT void store_block(const KernelArgs& a, const Block& b, const Rgba& r, float* out,
                              size_t stride) {
    store_block(a, b, r, out, stride, F(a.fill));
}

/// Where a block's results go: result, and with derivatives ds and dt, each at
/// [c * stride + lane].
struct BlockOut {
    float *out, *ds, *dt;
    size_t stride;
    BlockOut at(size_t k) const {
        return {out + k, ds ? ds + k : nullptr, dt ? dt + k : nullptr, stride};
    }
};

/// The result and its derivatives (0 without a position and past the texture's channels).
BATCHTEX_HOT void store_block_derivs(const KernelArgs& a, const Block& b, const Rgba& r,
                                     const Rgba& ds, const Rgba& dt, const BlockOut& o) {
    store_block(a, b, r, o.out, o.stride);
    store_block(a, b, ds, o.ds, o.stride, F(0.0f));
    store_block(a, b, dt, o.dt, o.stride, F(0.0f));
}

/// G blocks through the filter: block g is requests [at[g], at[g] + W) (in[k] + at[g] for
/// the six inputs), its results to whole.out + c * whole.stride + at[g] (with D, the
/// derivatives to whole.ds, whole.dt too). The blocks are independent (anywhere in the arrays): a
/// lane's result does not depend on G or on the other blocks.
// flatten: everything it calls (the footprint math too) is inlined into it, so that no
// batch goes through memory between helpers. Inlining changes no result bits.
/// layer (a layered call, bilinear and trilinear): the requests' layers, layer + at[g] on.
template <Filter Fl, bool D, int G = kGroup<Fl>>
BATCHTEX_FLATTEN inline void run_block(const KernelArgs& a, const float* const in[6],
                                       const size_t (&at)[G], const BlockOut& whole,
                                       const int32_t* layer = nullptr) {
    Block b[G];
    BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
        const size_t k = at[g];
        b[g] = load_block(a, in[0] + k, in[1] + k, in[2] + k, in[3] + k, in[4] + k, in[5] + k);
    }
    // A layer's texels lie a whole number of layers after the first's: one offset per lane,
    // added to every level base of its block.
    [[maybe_unused]] auto layer_base = [&](int g) {
        return I::load_unaligned(layer + at[g]) * I(a.layer_values);
    };
    if constexpr (Fl == Filter::Bilinear) {
        LevelGeo l[G];
        BATCHTEX_UNROLL for (int g = 0; g < G; ++g) l[g] = level_geo(a, nearest_level(a, b[g]));
        if (layer)
            BATCHTEX_UNROLL for (int g = 0; g < G; ++g) l[g].base = l[g].base + layer_base(g);
        BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
            if constexpr (D) {
                Rgba ds = zero4(), dt = zero4();
                const Rgba r = bilinear_slopes_at(a, l[g], b[g].s, b[g].t, ds, dt);
                store_block_derivs(a, b[g], r, ds, dt, whole.at(at[g]));
            } else {
                store_block(a, b[g], bilinear_at(a, l[g], b[g].s, b[g].t), whole.out + at[g],
                            whole.stride);
            }
        }
    } else if constexpr (Fl == Filter::Trilinear) {
        TriLevels l[G];
        BATCHTEX_UNROLL for (int g = 0; g < G; ++g) l[g] = trilinear_plan(a, b[g]);
        if (layer) BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
                const I lb = layer_base(g);
                l[g].lo.base = l[g].lo.base + lb;
                if (l[g].blend) l[g].hi.base = l[g].hi.base + lb;
            }
        BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
            if constexpr (D) {
                Rgba ds = zero4(), dt = zero4();
                const Rgba r = trilinear_slopes_at(a, l[g], b[g].s, b[g].t, ds, dt);
                store_block_derivs(a, b[g], r, ds, dt, whole.at(at[g]));
            } else {
                store_block(a, b[g], trilinear_at(a, l[g], b[g].s, b[g].t), whole.out + at[g],
                            whole.stride);
            }
        }
    } else {
        BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
            if constexpr (D) {
                Rgba ds, dt;
                const Rgba r = filter_block<Fl, D>(a, b[g], &ds, &dt);
                store_block_derivs(a, b[g], r, ds, dt, whole.at(at[g]));
            } else {
                store_block(a, b[g], filter_block<Fl, D>(a, b[g], nullptr, nullptr),
                            whole.out + at[g], whole.stride);
            }
        }
    }
}

/// Up to W requests anywhere in the arrays (a texture set's runs end in a few), run as one
/// block on copies of their inputs (the lanes past `count` padded with s = t = 0.5 and zero
/// derivatives) and scattered back.
struct GatheredLanes {
    size_t index[W];
    int count = 0;
};

template <Filter Fl, bool D>
void run_gathered(const KernelArgs& a, const float* const src[6], const GatheredLanes& lanes) {
    const int r = lanes.count;
    alignas(64) float in[6][W];
    for (int k = 0; k < 6; ++k)
        for (int j = 0; j < W; ++j)
            in[k][j] = j < r ? src[k][lanes.index[j]] : (k < 2 ? 0.5f : 0.0f);
    const float* const tin[6] = {in[0], in[1], in[2], in[3], in[4], in[5]};
    alignas(64) int32_t tlayer[W] = {};
    if (a.layer)
        for (int j = 0; j < r; ++j) tlayer[j] = a.layer[lanes.index[j]];
    // Room for up to 64 output channels; more are written lane by lane.
    constexpr int kTailChannels = 64;
    constexpr int kOutputs = D ? 3 : 1;  // result, and with D ds and dt
    alignas(64) float tail[kOutputs][kTailChannels * W];
    const int nc = a.nchannels_out < kTailChannels ? a.nchannels_out : kTailChannels;
    const KernelArgs* ta = &a;
    KernelArgs narrow;
    if (nc < a.nchannels_out) narrow = a, narrow.nchannels_out = nc, ta = &narrow;
    const size_t at[1] = {0};
    run_block<Fl, D, 1>(
        *ta, tin, at,
        {tail[0], D ? tail[kOutputs > 1 ? 1 : 0] : nullptr, D ? tail[kOutputs - 1] : nullptr, W},
        a.layer ? tlayer : nullptr);
    float* const dst[3] = {a.result, a.dresultds, a.dresultdt};
    const float pad[3] = {a.fill, 0.0f, 0.0f};
    for (int k = 0; k < kOutputs; ++k) {
        for (int c = 0; c < nc; ++c)
            for (int j = 0; j < r; ++j) dst[k][c * a.n + lanes.index[j]] = tail[k][c * W + j];
        for (int c = nc; c < a.nchannels_out; ++c)
            for (int j = 0; j < r; ++j) dst[k][c * a.n + lanes.index[j]] = pad[k];
    }
}

/// Prefetches the inputs and (for writing) the results of requests r.begin on, up to 8
/// cache lines an array.
BATCHTEX_HOT void prefetch_range(const float* const src[6], const BlockOut& whole, int nchannels,
                                 const RequestRange& r) {
    constexpr size_t kLine = 64 / sizeof(float);
    const size_t n = r.end - r.begin < 8 * kLine ? r.end - r.begin : 8 * kLine;
    prefetch_lines(src, 6, r.begin, n);
    for (int c = 0; c < nchannels; ++c)
        for (size_t j = 0; j < n; j += kLine)
            __builtin_prefetch(whole.out + size_t(c) * whole.stride + r.begin + j, 1);
}

/// The table entry: requests in the ranges, in order. Whole blocks run in place in groups
/// of kGroup, a range's last blocks in a group with the next range's first; the fewer than W
/// requests at a range's end join the next ranges' into gathered blocks. So a list of short
/// ranges (a texture set's runs: a screen block's row of 80 requests) runs as one range
/// does, in one call, with neither a lone block nor a padded one per range. A lane's result
/// does not depend on the grouping. D: the run_derivs entry, writing a.dresultds and
/// a.dresultdt too.
template <Filter Fl, bool D>
void run(const KernelArgs& a, const RequestRange* ranges, size_t nranges) noexcept {
    constexpr int G = kGroup<Fl>;
    constexpr size_t L = size_t(G) * W;  // lanes per run_block
    const float* const src[6] = {a.s, a.t, a.dsdx, a.dtdx, a.dsdy, a.dtdy};
    const BlockOut whole{a.result, D ? a.dresultds : nullptr, D ? a.dresultdt : nullptr, a.n};
    constexpr bool kPrefetch = Fl == Filter::Point || Fl == Filter::Bicubic ||
                               Fl == Filter::Bilinear || Fl == Filter::Trilinear;
    constexpr size_t kAhead = kPrefetchAhead * W;
    // Blocks before prefetch_end prefetch the block kAhead lanes on. Only ranges where at
    // least three quarters of the blocks would prefetch ask prefetch_pays: its probe of 64
    // requests cost a texture set's runs of 80 requests (a block's row of the screen) 28
    // instructions a request on AVX2, for a prefetch of one block.
    constexpr size_t kMinRange = 4 * (kAhead + L);
    const int32_t* const layer = a.layer;
    size_t pending[G];  // the group's whole blocks so far
    int npending = 0;
    GatheredLanes lanes;  // requests left over (fewer than W)
    for (size_t k = 0; k < nranges; ++k) {
        const size_t begin = ranges[k].begin, end = ranges[k].end;
        // (A layered call does not prefetch: the prefetch's offsets are the first layer's.)
        const size_t prefetch_end =
            kPrefetch && !layer && end - begin >= kMinRange && prefetch_pays(a, begin, end)
                ? end - kAhead - L + 1
                : begin;
        // The next range's first inputs and results, where it does not follow on (a texture
        // set's runs of one texture lie a screen row apart).
        if (k + 1 < nranges && ranges[k + 1].begin != end)
            prefetch_range(src, whole, a.nchannels_out, ranges[k + 1]);
        // Whole blocks in groups of G, a group's blocks where they lie: the first blocks of
        // a range join the last of the ranges before. (One call site of the group, so that
        // it is inlined: a second one would take it out of line.)
        size_t i = begin;
        for (; i + W <= end; i += W) {
            if (npending == 0) {
                prefetch_inputs(src, 6, i, L, end);
                if (kPrefetch && i < prefetch_end)
                    BATCHTEX_UNROLL for (int g = 0; g < G; ++g)
                        prefetch_block<Fl>(a, src, i + kAhead + size_t(g) * W);
            }
            pending[npending++] = i;
            if (npending == G) run_block<Fl, D>(a, src, pending, whole, layer), npending = 0;
        }
        for (; i < end; ++i) {
            lanes.index[lanes.count++] = i;
            if (lanes.count == W) run_gathered<Fl, D>(a, src, lanes), lanes.count = 0;
        }
    }
    for (int g = 0; g < npending; ++g) {
        const size_t at[1] = {pending[g]};
        run_block<Fl, D, 1>(a, src, at, whole, layer);
    }
    if (lanes.count) run_gathered<Fl, D>(a, src, lanes);
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
