// Environment-map sampling kernels (lat-long and cube, alias and cdf method): one template
// source, compiled once per ISA (env_isa.cpp). They follow reference/env_sample.cpp step for
// step; the integer part (pixel pick, coin, cdf search, row and column) is exact, so the
// pixel, pdf and radiance equal the reference's, and only the float warp (vector trig,
// the cube's Newton in float; stated errors) makes the direction differ.
#pragma once

#include <cmath>
#include <cstring>

#include "base/cube_series.h"
#include "base/env_lookup_limits.h"
#include "base/env_tables.h"
#include "kernels/env_kernels.h"
#include "kernels/simd-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

constexpr float kPiF = 3.14159265358979f;

/// base[idx * Scale / 4] as int32 lanes (hardware gather on AVX2 and AVX-512).
template <int Scale, class A>
BATCHTEX_HOT xsimd::batch<int32_t, A> gather_i32(const void* base,
                                                 const xsimd::batch<int32_t, A>& idx) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        return _mm512_i32gather_epi32(idx, base, Scale);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        return _mm256_i32gather_epi32(static_cast<const int*>(base), idx, Scale);
    } else {
        alignas(16) int32_t i[4], r[4];
        idx.store_aligned(i);
        for (int k = 0; k < 4; ++k)
            std::memcpy(&r[k], static_cast<const char*>(base) + size_t(uint32_t(i[k])) * Scale, 4);
        return xsimd::batch<int32_t, A>::load_aligned(r);
    }
}
template <int Scale>
BATCHTEX_HOT F gather_f32(const float* base, const I& idx) {
    return xsimd::bitwise_cast<F>(gather_i32<Scale>(base, idx));
}

/// The unsigned 64-bit products a * n per lane: high and low 32 bits.
template <class A>
BATCHTEX_HOT void mul_u32_wide(const xsimd::batch<int32_t, A>& a, uint32_t n,
                               xsimd::batch<int32_t, A>& hi, xsimd::batch<int32_t, A>& lo) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        const __m512i nv = _mm512_set1_epi32(int(n));
        const __m512i even = _mm512_mul_epu32(a, nv);
        const __m512i odd = _mm512_mul_epu32(_mm512_srli_epi64(a, 32), nv);
        hi = _mm512_mask_blend_epi32(__mmask16(0xAAAA), _mm512_srli_epi64(even, 32), odd);
        lo = _mm512_mask_blend_epi32(__mmask16(0xAAAA), even, _mm512_slli_epi64(odd, 32));
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        const __m256i nv = _mm256_set1_epi32(int(n));
        const __m256i even = _mm256_mul_epu32(a, nv);
        const __m256i odd = _mm256_mul_epu32(_mm256_srli_epi64(a, 32), nv);
        hi = _mm256_blend_epi32(_mm256_srli_epi64(even, 32), odd, 0xAA);
        lo = _mm256_blend_epi32(even, _mm256_slli_epi64(odd, 32), 0xAA);
    } else {
        const __m128i nv = _mm_set1_epi32(int(n));
        const __m128i even = _mm_mul_epu32(a, nv);
        const __m128i odd = _mm_mul_epu32(_mm_srli_epi64(a, 32), nv);
        hi = _mm_blend_epi16(_mm_srli_epi64(even, 32), odd, 0xCC);
        lo = _mm_blend_epi16(even, _mm_slli_epi64(odd, 32), 0xCC);
    }
}

/// Unsigned a < b on int32 lanes.
BATCHTEX_HOT MI less_u32(const I& a, const I& b) {
    const I flip(int32_t(0x80000000u));
    return (a ^ flip) < (b ^ flip);
}

/// alias_split (env_sampling.h) per lane: X n >> 32 = u0 n + (u1 n >> 32) as a 64-bit
/// sum of 32-bit halves; index = its high word, coin = its low word.
BATCHTEX_HOT void alias_split_lanes(const I& u0, const I& u1, uint32_t n, I& index, I& coin) {
    I hi0, lo0, hi1, lo1;
    mul_u32_wide(u0, n, hi0, lo0);
    mul_u32_wide(u1, n, hi1, lo1);
    coin = lo0 + hi1;  // wraps: the carry is coin < hi1
    index = xsimd::select(less_u32(coin, hi1), hi0 + I(1), hi0);
}

/// |mag| with the sign of sgn (xsimd 8.1's bitwise_andnot swaps its operands between
/// ISAs, so it is not used).
BATCHTEX_HOT F copy_sign(const F& mag, const F& sgn) {
    const F sign_bit = bits_to_float(I(int32_t(0x80000000u)));
    return xsimd::bitwise_or(xsimd::abs(mag), xsimd::bitwise_and(sgn, sign_bit));
}

/// sin and cos of x for |x| <= pi + 0.1: quadrant reduction (two-part pi/2) and the
/// Cephes minimax polynomials on |r| <= pi/4. Max error vs std::sin / std::cos on
/// [-pi, pi]: 1.2e-7 absolute (tests/env_sample_test.cpp).
BATCHTEX_HOT void sincos_fast(const F& x, F& s_out, F& c_out) {
    const F j = xsimd::nearbyint(x * F(0.636619772f));
    F r = fmadd(j, F(-1.57079637050628662109375f), x);
    r = fmadd(j, F(4.37113900018624283e-8f), r);
    const F z = r * r;
    F ps = fmadd(F(-1.9515295891e-4f), z, F(8.3321608736e-3f));
    ps = fmadd(ps, z, F(-1.6666654611e-1f));
    const F s = fmadd(r * z, ps, r);
    F pc = fmadd(F(2.443315711809948e-5f), z, F(-1.388731625493765e-3f));
    pc = fmadd(pc, z, F(4.166664568298827e-2f));
    const F c = fmadd(z * z, pc, fmadd(z, F(-0.5f), F(1.0f)));
    const I q = xsimd::to_int(j) & I(3);
    const M swap = xsimd::bool_cast((q & I(1)) == I(1));
    const M neg_s = xsimd::bool_cast((q == I(2)) | (q == I(3)));
    const M neg_c = xsimd::bool_cast((q == I(1)) | (q == I(2)));
    const F ss = xsimd::select(swap, c, s), cc = xsimd::select(swap, s, c);
    s_out = xsimd::select(neg_s, negate(ss), ss);
    c_out = xsimd::select(neg_c, negate(cc), cc);
}

/// atan2(y, x) with std's signs and quadrants (zeros included): the ratio of the smaller
/// to the larger magnitude, reduced by pi/4 above tan(pi/8) (with one division either way:
/// (mn - mx) / (mn + mx) is the reduced ratio), and the Cephes atanf polynomial. Max error
/// vs std::atan2: 2.5e-7 absolute (tests/env_sample_test.cpp).
BATCHTEX_HOT F atan2_fast(const F& y, const F& x) {
    const F ax = xsimd::abs(x), ay = xsimd::abs(y);
    const F mx = xsimd::max(ax, ay), mn = xsimd::min(ax, ay);
    const M big = mn > F(0.414213562f) * mx;
    const F num = xsimd::select(big, mn - mx, mn), den = xsimd::select(big, mn + mx, mx);
    const F z = xsimd::select(den > F(0.0f), num / den, F(0.0f));
    const F z2 = z * z;
    F p = fmadd(F(8.05374449538e-2f), z2, F(-1.38776856032e-1f));
    p = fmadd(p, z2, F(1.99777106478e-1f));
    p = fmadd(p, z2, F(-3.33329491539e-1f));
    F r = fmadd(p * z2, z, z) + xsimd::select(big, F(0.785398163f), F(0.0f));
    r = xsimd::select(ay > ax, F(1.57079633f) - r, r);
    const M x_neg = xsimd::bool_cast((xsimd::bitwise_cast<I>(x) >> 31) != I(0));
    r = xsimd::select(x_neg, F(kPiF) - r, r);
    return copy_sign(r, y);
}

/// The pixel of unit-scale directions (components at most ~1 in magnitude), as
/// reference::env_pixel_of does it.
BATCHTEX_HOT I pixel_of(const EnvTables& t, const F& x, const F& y, const F& z) {
    const F h = xsimd::sqrt(x * x + z * z);
    const F tt = xsimd::max(atan2_fast(h, y) * F(float(1 / kPi)), F(0.0f));
    F s = atan2_fast(x, negate(z)) * F(float(0.5 / kPi));
    s = xsimd::select(s < F(0.0f), s + F(1.0f), s);
    s = xsimd::select(s >= F(1.0f), F(0.0f), s);
    const I col = xsimd::min(xsimd::to_int(s * F(float(t.width))), I(int32_t(t.width) - 1));
    const I row = xsimd::min(xsimd::to_int(tt * F(float(t.height))), I(int32_t(t.height) - 1));
    return row * I(int32_t(t.width)) + col;
}

BATCHTEX_HOT F word_to_unit(const I& u) {
    return xsimd::to_float((u >> 8) & I(0xFFFFFF)) * F(0x1.0p-24f);
}

using D = xsimd::batch<double, Arch>;

/// The float lanes as two double batches (lanes 0 .. W/2 - 1, then the rest), exactly.
template <class A>
BATCHTEX_HOT void to_double_halves(const xsimd::batch<float, A>& v, xsimd::batch<double, A>& lo,
                                   xsimd::batch<double, A>& hi) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        lo = _mm512_cvtps_pd(_mm512_castps512_ps256(v));
        hi = _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd(_mm512_castps_pd(v), 1)));
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        lo = _mm256_cvtps_pd(_mm256_castps256_ps128(v));
        hi = _mm256_cvtps_pd(_mm256_extractf128_ps(v, 1));
    } else {
        lo = _mm_cvtps_pd(v);
        hi = _mm_cvtps_pd(_mm_movehl_ps(v, v));
    }
}

/// int(x) (truncation, as C++ converts) of two double halves, back in lane order; the
/// values must fit in int32.
template <class A>
BATCHTEX_HOT xsimd::batch<int32_t, A> trunc_halves(const xsimd::batch<double, A>& lo,
                                                   const xsimd::batch<double, A>& hi) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        return _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvttpd_epi32(lo)),
                                  _mm512_cvttpd_epi32(hi), 1);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        return _mm256_set_m128i(_mm256_cvttpd_epi32(hi), _mm256_cvttpd_epi32(lo));
    } else {
        return _mm_unpacklo_epi64(_mm_cvttpd_epi32(lo), _mm_cvttpd_epi32(hi));
    }
}

/// q = k / w and r = k % w for 0 <= k < 2^22: (k + 1/2) / w in float (k + 1/2 and
/// float(w) exact, two roundings) is within (k + 1/2) 2^-23 / w of its value, less than its
/// distance 1 / (2 w) to the nearest integer, so it truncates to the quotient.
BATCHTEX_HOT void div_mod_small(const I& k, uint32_t w, I& q, I& r) {
    q = xsimd::to_int((xsimd::to_float(k) + F(0.5f)) * F(1.0f / float(w)));
    r = k - q * I(int32_t(w));
}

/// The int32 lanes as two double batches (lanes 0 .. W/2 - 1, then the rest), exactly.
template <class A>
BATCHTEX_HOT void int_to_double_halves(const xsimd::batch<int32_t, A>& v,
                                       xsimd::batch<double, A>& lo, xsimd::batch<double, A>& hi) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        lo = _mm512_cvtepi32_pd(_mm512_castsi512_si256(v));
        hi = _mm512_cvtepi32_pd(_mm512_extracti64x4_epi64(v, 1));
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        lo = _mm256_cvtepi32_pd(_mm256_castsi256_si128(v));
        hi = _mm256_cvtepi32_pd(_mm256_extracti128_si256(v, 1));
    } else {
        lo = _mm_cvtepi32_pd(v);
        hi = _mm_cvtepi32_pd(_mm_unpackhi_epi64(v, v));
    }
}

/// q = k / w and r = k % w for 0 <= k < 2^31: k / w in double (k and w exact) is within
/// 2^-53 k / w of its value, less than its distance 1 / w to the next integer, so it
/// truncates to the quotient. (A float quotient is not exact once k passes 2^24: for a
/// map a few texels wide it was off by more than one.)
BATCHTEX_HOT void div_mod_wide(const I& k, uint32_t w, I& q, I& r) {
    D lo, hi;
    int_to_double_halves(k, lo, hi);
    const D wd = D(double(w));
    q = trunc_halves(lo / wd, hi / wd);
    r = k - q * I(int32_t(w));
}

/// The pixel index k < n of a map w wide as row and column: div_mod_small below 2^22
/// pixels (a branch on the map's size, the same for every block of a call).
BATCHTEX_HOT void row_col(const I& k, uint32_t n, uint32_t w, I& row, I& col) {
    if (n <= (1u << 22))
        div_mod_small(k, w, row, col);
    else
        div_mod_wide(k, w, row, col);
}

// ---- the pick: pixel k and its pdf from u0, u1 --------------------------------------------

/// Alias method: index and coin from the 64-bit word u0:u1 (alias_split), then the entry's
/// threshold and alias. One 16-byte entry: threshold, alias, and both pdfs
/// (kAliasStride = 4 words), with one 128-bit load per lane and a transpose (faster than
/// four gathers here).
BATCHTEX_HOT void pick_alias(const EnvTables& t, const I& u0, const I& u1, I& k, F& pdf) {
    I idx, coin;
    alias_split_lanes(u0, u1, t.n, idx, coin);
    F e_thr, e_ali, e_pi, e_pa;
    fetch4(reinterpret_cast<const float*>(t.alias), idx << 2, false, e_thr, e_ali, e_pi, e_pa);
    const MI keep = less_u32(coin, xsimd::bitwise_cast<I>(e_thr));
    k = xsimd::select(keep, idx, xsimd::bitwise_cast<I>(e_ali));
    pdf = xsimd::select(xsimd::bool_cast(keep), e_pi, e_pa);
}

/// The bin of word u in one cdf's thresholds (env_tables.h) at thr + base: the count of
/// thresholds <= u, by a branchless binary search of log2 p gathers.
BATCHTEX_HOT I cdf_search(const uint32_t* thr, const I& base, uint32_t p, const I& u) {
    I pos(0);
    for (uint32_t step = p / 2; step >= 1; step /= 2) {
        const I v = gather_i32<4>(thr, base + pos + I(int32_t(step - 1)));
        pos = xsimd::select(less_u32(u, v), pos, pos + I(int32_t(step)));
    }
    return pos;
}

/// CDF method: the row from u0 on the marginal, the column from u1 on the row's
/// conditional; the word 2^32 - 1 takes the cdf's last bin (env_tables.h).
BATCHTEX_HOT void pick_cdf(const EnvTables& t, const I& u0, const I& u1, I& k, F& pdf) {
    const I ones(-1);
    I row = cdf_search(t.row_thr, I(0), t.row_p, u0);
    row = xsimd::select(u0 == ones, I(int32_t(t.row_last)), row);
    I col = cdf_search(t.col_thr, row * I(int32_t(t.col_p)), t.col_p, u1);
    col = xsimd::select(u1 == ones, gather_i32<4>(t.col_last, row), col);
    k = row * I(int32_t(t.width)) + col;
    pdf = gather_f32<4>(t.pdf, k);
}

/// The cdf pick of G blocks at once (u0, u1 at block offsets g W), their searches level by
/// level so that G chains of dependent gathers are in flight (one block's chain of log2 of
/// the map's size gathers is latency-bound).
template <int G>
BATCHTEX_HOT void pick_cdf_group(const EnvTables& t, const uint32_t* u0, const uint32_t* u1, I k[G],
                                 F pdf[G]) {
    const I ones(-1);
    I w0[G], w1[G], row[G], col[G], base[G];
    BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
        w0[g] = I::load_unaligned(reinterpret_cast<const int32_t*>(u0 + g * W));
        w1[g] = I::load_unaligned(reinterpret_cast<const int32_t*>(u1 + g * W));
        row[g] = I(0);
        col[g] = I(0);
    }
    for (uint32_t step = t.row_p / 2; step >= 1; step /= 2)
        BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
            const I v = gather_i32<4>(t.row_thr, row[g] + I(int32_t(step - 1)));
            row[g] = xsimd::select(less_u32(w0[g], v), row[g], row[g] + I(int32_t(step)));
        }
    BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
        row[g] = xsimd::select(w0[g] == ones, I(int32_t(t.row_last)), row[g]);
        base[g] = row[g] * I(int32_t(t.col_p));
    }
    for (uint32_t step = t.col_p / 2; step >= 1; step /= 2)
        BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
            const I v = gather_i32<4>(t.col_thr, base[g] + col[g] + I(int32_t(step - 1)));
            col[g] = xsimd::select(less_u32(w1[g], v), col[g], col[g] + I(int32_t(step)));
        }
    BATCHTEX_UNROLL for (int g = 0; g < G; ++g) {
        col[g] = xsimd::select(w1[g] == ones, gather_i32<4>(t.col_last, row[g]), col[g]);
        k[g] = row[g] * I(int32_t(t.width)) + col[g];
        pdf[g] = gather_f32<4>(t.pdf, k[g]);
    }
}

// ---- the point in the pixel: lat-long ------------------------------------------------------

/// Lat-long: the direction of the point (su, sv) of pixel k (azimuth offset from the
/// column's start, e linear in v: uniform solid angle), as the reference does it.
BATCHTEX_HOT void latlong_point(const EnvTables& t, const I& k, const F& su, const F& sv, F& x,
                                F& y, F& z) {
    I row, col;
    row_col(k, t.n, t.width, row, col);
    F ea, eb, unused;
    fetch4(t.rows, row << 2, false, ea, eb, unused, unused);
    const M north = xsimd::bool_cast(row + row + I(1) <= I(int32_t(t.height)));
    // The azimuth in float, shifted by pi into sincos_fast's range (sin and cos change sign).
    const F colf = xsimd::to_float(col);
    auto direction = [&](const F& pu, const F& pv, F& dx, F& dy, F& dz) {
        F sin_p, cos_p;
        sincos_fast(fmadd(colf + pu, F(float(t.dphi)), F(-kPiF)), sin_p, cos_p);
        // e from the row's pole-side edge (env_tables.h): a sum of non-negative terms, so
        // it keeps its relative precision next to the south pole too (1 - pv is exact
        // there: pv >= 1/2).
        const F e = fmadd(eb, xsimd::select(north, pv, F(1.0f) - pv), ea);
        const F sin_t = xsimd::sqrt(xsimd::max(e * (F(2.0f) - e), F(0.0f)));
        dy = xsimd::select(north, F(1.0f) - e, e - F(1.0f));
        dx = negate(sin_t * sin_p);
        dz = sin_t * cos_p;
    };
    direction(su, sv, x, y, z);
    // A point rounded into the neighbour pixel goes to the centre (as the reference does):
    // a safety net the guard band keeps from firing. Blocks whose points are all farther
    // from the edges than edge_u, edge_v skip the lookup.
    const F lo_u(t.edge_u), hi_u(1.0f - t.edge_u), lo_v(t.edge_v), hi_v(1.0f - t.edge_v);
    const M interior = (su >= lo_u) & (su <= hi_u) & (sv >= lo_v) & (sv <= hi_v);
    if (xsimd::all(interior)) {
        // (nothing to check)
    } else if (const MI moved = pixel_of(t, x, y, z) != k; xsimd::any(moved)) {
        F cx, cy, cz;
        direction(F(0.5f), F(0.5f), cx, cy, cz);
        const M m = xsimd::bool_cast(moved);
        x = xsimd::select(m, cx, x), y = xsimd::select(m, cy, y), z = xsimd::select(m, cz, z);
    }
}

// ---- cube maps -------------------------------------------------------------------------

/// The pixel of valid directions on a cube map, bit for bit as reference::env_pixel_of
/// (direction_to_cube in double): the face and its (sc, tc, ma) are exact in float, the
/// division and the scaling run in double lanes.
BATCHTEX_HOT I cube_pixel_of(const EnvTables& t, const F& x, const F& y, const F& z) {
    const F ax = xsimd::abs(x), ay = xsimd::abs(y), az = xsimd::abs(z);
    const M on_z = (az >= ax) & (az >= ay), on_y = (!on_z) & (ay >= ax), on_x = (!on_z) & (!on_y);
    const M pos_x = x >= F(0.0f), pos_y = y >= F(0.0f), pos_z = z >= F(0.0f);
    // Face table (direction.h): +x (-z, -y, x), -x (z, -y, -x), +y (x, z, y), -y (x, -z, -y),
    // +z (x, -y, z), -z (-x, -y, -z).
    const I face = xsimd::select(
        xsimd::bool_cast(on_z), xsimd::select(xsimd::bool_cast(pos_z), I(4), I(5)),
        xsimd::select(xsimd::bool_cast(on_y), xsimd::select(xsimd::bool_cast(pos_y), I(2), I(3)),
                      xsimd::select(xsimd::bool_cast(pos_x), I(0), I(1))));
    const F sc = xsimd::select(on_x, xsimd::select(pos_x, negate(z), z),
                               xsimd::select(on_y | pos_z, x, negate(x)));
    const F tc = xsimd::select(on_y, xsimd::select(pos_y, z, negate(z)), negate(y));
    const F ma = xsimd::select(on_x, ax, xsimd::select(on_y, ay, az));
    D sc0, sc1, tc0, tc1, ma0, ma1;
    to_double_halves(sc, sc0, sc1);
    to_double_halves(tc, tc0, tc1);
    to_double_halves(ma, ma0, ma1);
    const D half(0.5), nd(double(t.width));
    const D inv0 = half / ma0, inv1 = half / ma1;
    const I col = trunc_halves((sc0 * inv0 + half) * nd, (sc1 * inv1 + half) * nd);
    const I row = trunc_halves((tc0 * inv0 + half) * nd, (tc1 * inv1 + half) * nd);
    const I top(int32_t(t.width) - 1), zero(0);
    const I ci = xsimd::min(xsimd::max(col, zero), top),
            ri = xsimd::min(xsimd::max(row, zero), top);
    return (face * I(int32_t(t.width)) + ri) * I(int32_t(t.width)) + ci;
}

/// 1 / sqrt(y) for y >= 1e-30: the ISA's estimate (12 bits; 14 on AVX-512, where
/// xsimd 8.1's rsqrt does not compile) and one Newton step (about 23 bits).
template <class A>
BATCHTEX_HOT xsimd::batch<float, A> rsqrt_refined(const xsimd::batch<float, A>& y) {
    xsimd::batch<float, A> r;
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value)
        r = _mm512_rsqrt14_ps(y);
    else if constexpr (std::is_base_of<xsimd::avx2, A>::value)
        r = _mm256_rsqrt_ps(y);
    else
        r = _mm_rsqrt_ps(y);
    return r * fmadd(xsimd::batch<float, A>(-0.5f) * y, r * r, xsimd::batch<float, A>(1.5f));
}

/// The face-plane point (a, b) of face f as a direction of cube_to_direction (direction.h),
/// not normalised: +x (1, -b, -a), -x (-1, -b, a), +y (a, 1, b), -y (a, -1, -b),
/// +z (a, -b, 1), -z (-a, -b, -1). Each component is c1 + ca a + cb b with per-face
/// coefficients in {-1, 0, 1} (one lane permute each on AVX2 and AVX-512; a chain of
/// selects on SSE4, which has no float permute by lane).
template <class A>
BATCHTEX_HOT void face_direction(const xsimd::batch<int32_t, A>& f, const F& a, const F& b, F& dx,
                                 F& dy, F& dz) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value ||
                  std::is_base_of<xsimd::avx2, A>::value) {
        auto coeff = [&](float c0, float c1, float c2, float c3, float c4, float c5) {
            if constexpr (std::is_base_of<xsimd::avx512f, A>::value)
                return F(_mm512_permutexvar_ps(
                    f, _mm512_setr_ps(c0, c1, c2, c3, c4, c5, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)));
            else
                return F(_mm256_permutevar8x32_ps(_mm256_setr_ps(c0, c1, c2, c3, c4, c5, 0, 0), f));
        };
        dx = fmadd(coeff(0, 0, 1, 1, 1, -1), a, coeff(1, -1, 0, 0, 0, 0));
        dy = fmadd(coeff(-1, -1, 0, 0, -1, -1), b, coeff(0, 0, 1, -1, 0, 0));
        dz = fmadd(coeff(-1, 1, 0, 0, 0, 0), a,
                   fmadd(coeff(0, 0, 1, -1, 0, 0), b, coeff(0, 0, 0, 0, 1, -1)));
    } else {
        const F one(1.0f);
        const M f0 = xsimd::bool_cast(f == I(0)), f1 = xsimd::bool_cast(f == I(1)),
                f2 = xsimd::bool_cast(f == I(2)), f3 = xsimd::bool_cast(f == I(3)),
                f4 = xsimd::bool_cast(f == I(4));
        auto pick6 = [&](const F& v0, const F& v1, const F& v2, const F& v3, const F& v4,
                         const F& v5) {
            return xsimd::select(
                f0, v0,
                xsimd::select(
                    f1, v1,
                    xsimd::select(f2, v2, xsimd::select(f3, v3, xsimd::select(f4, v4, v5)))));
        };
        dx = pick6(one, negate(one), a, a, a, negate(a));
        dy = pick6(negate(b), negate(b), one, negate(one), negate(b), negate(b));
        dz = pick6(negate(a), a, b, negate(b), one, negate(one));
    }
}

/// 1 / y for y in [1, 3] (a cube's 1 + a^2 + b^2): the ISA's estimate (12 bits; 14 on
/// AVX-512) and one Newton step (about 22 bits; the series terms need 17).
template <class A>
BATCHTEX_HOT xsimd::batch<float, A> rcp_refined(const xsimd::batch<float, A>& y) {
    xsimd::batch<float, A> r;
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value)
        r = _mm512_rcp14_ps(y);
    else if constexpr (std::is_base_of<xsimd::avx2, A>::value)
        r = _mm256_rcp_ps(y);
    else
        r = _mm_rcp_ps(y);
    return r * fmadd(negate(y), r, xsimd::batch<float, A>(2.0f));
}

/// Cube: the direction of the point (su, sv) of texel k, uniform in solid angle over the
/// texel as reference::env_pixel_direction places it, in float. In face-plane coordinates
/// a in [a0, a1] (across) and b in [b0, b1] (down), a follows the texel's marginal
/// density m(a) = integral over [b0, b1] of (1 + a^2 + b^2)^-3/2 db, and b given a the
/// conditional, proportional to (1 + a^2 + b^2)^-3/2.
/// From kCubeSeriesMin texels a face on, both inverse cdfs are cube_series::warp's
/// third-order series in the texel (base/cube_series.h; no table, no iteration): the
/// conditional's log-derivatives are exact at the texel's centre line, the marginal's are
/// the integrand's at the texel's centre plus the first term of the integral over b.
/// Smaller faces, where the series is not accurate enough, run Newton on the marginal cdf
/// g(a) - g(a0) with g(a) = atan(a h(b1)) - atan(a h(b0)), h(b) = b / sqrt(1 + a^2 + b^2)
/// (g' = (h(b1) - h(b0)) / (1 + a^2)), and the conditional is linear in h(b) (closed form).
/// g is one atan2 that keeps its relative precision for small texels:
/// g(a) = atan2(a N, r0 r1 + a^2 b0 b1) with r = sqrt(1 + a^2 + b^2) and
/// N = b1 r0 - b0 r1 = (1 + a^2)(b1 - b0)(b1 + b0) / (b1 r0 + b0 r1) (the quotient where
/// b0, b1 have one sign, so neither form cancels), and h(b1) - h(b0) = N / (r0 r1).
template <bool kSeries>
BATCHTEX_HOT void cube_point(const EnvTables& t, const I& k, const F& su, const F& sv, F& x, F& y,
                             F& z) {
    const uint32_t n = t.width;
    I row, i, face, j;
    row_col(k, t.n, n, row, i);
    div_mod_small(row, n, face, j);  // row < 6 n
    const F inv_n = F(1.0f / float(n)), da = F(2.0f / float(n));
    const I ni = I(int32_t(n));
    const F a0 = xsimd::to_float(i + i - ni) * inv_n, a1 = a0 + da;
    const F b0 = xsimd::to_float(j + j - ni) * inv_n, b1 = b0 + da;
    const F one(1.0f);
    // The series' marginal terms (independent of the point).
    F ka1, ka2, ka3;
    const F bm = b0 + inv_n;
    if constexpr (kSeries) {
        const F am = a0 + inv_n;
        const F rho = rcp_refined(fmadd(am, am, one) + bm * bm);
        cube_series::terms(am, da, rho, cube_series::marginal_extra(am, bm, da, rho), ka1, ka2,
                           ka3);
    }
    const F b0b1 = b0 * b1, bsum = b0 + b1;
    const M straddle = (b0 < F(0.0f)) & (b1 > F(0.0f));
    const F b00 = b0 * b0, b11 = b1 * b1;
    struct At {
        F c, r0, r1, n;
    };
    auto at = [&](const F& a) {
        At v;
        v.c = fmadd(a, a, one);
        const F y0 = v.c + b00, y1 = v.c + b11;
        v.r0 = y0 * rsqrt_refined(y0);
        v.r1 = y1 * rsqrt_refined(y1);
        const F same = v.c * da * bsum / fmadd(b1, v.r0, b0 * v.r1);
        v.n = xsimd::select(straddle, fmadd(b1, v.r0, negate(b0 * v.r1)), same);
        return v;
    };
    auto g_of = [&](const F& a, const At& v) {
        return atan2_fast(a * v.n, fmadd(a * a, b0b1, v.r0 * v.r1));
    };
    auto newton_marginal = [&](const F& pu) {
        const F g0 = g_of(a0, at(a0)), g1 = g_of(a1, at(a1));
        const F target = fmadd(pu, g1 - g0, g0);
        F a = fmadd(pu, a1 - a0, a0);
        const F tol = da * F(0x1.0p-13f);
        for (int it = 0; it < 8; ++it) {
            const At v = at(a);
            // a - (g(a) - target) / g'(a), g' = N / (r0 r1 c); kept in the texel.
            const F step = (g_of(a, v) - target) * (v.r0 * v.r1 * v.c) / v.n;
            a = xsimd::min(xsimd::max(a - step, a0), a1);
            if (xsimd::all(xsimd::abs(step) <= tol)) break;
        }
        return a;
    };
    auto point = [&](const F& pu, const F& pv, F& dx, F& dy, F& dz) {
        F a, b, c;
        if constexpr (kSeries) {
            a = xsimd::min(xsimd::max(fmadd(cube_series::warp(pu, ka1, ka2, ka3), da, a0), a0), a1);
            c = fmadd(a, a, one);
            F kb1, kb2, kb3;
            cube_series::terms(bm, da, rcp_refined(fmadd(bm, bm, c)), F(0.0f), kb1, kb2, kb3);
            b = xsimd::min(xsimd::max(fmadd(cube_series::warp(pv, kb1, kb2, kb3), da, b0), b0), b1);
        } else {
            a = newton_marginal(pu);
            // h = h(b0) + pv (h(b1) - h(b0)) = p / q with p = b0 r1 + pv N, q = r0 r1, and
            // b = h sqrt(c / (1 - h^2)) = p sqrt(c / ((q - p)(q + p))) (p < q: no
            // cancellation).
            const At v = at(a);
            const F p = fmadd(pv, v.n, b0 * v.r1), q = v.r0 * v.r1;
            c = v.c;
            b = xsimd::min(xsimd::max(p * c * rsqrt_refined(c * ((q - p) * (q + p))), b0), b1);
        }
        // cube_to_direction (direction.h), normalised.
        face_direction(face, a, b, dx, dy, dz);
        const F inv = rsqrt_refined(fmadd(b, b, c));
        dx *= inv, dy *= inv, dz *= inv;
    };
    point(su, sv, x, y, z);
    // The safety net of lat-long (the guard band keeps it from firing), with the exact
    // lookup of the reference.
    const F lo_u(t.edge_u), hi_u(1.0f - t.edge_u), lo_v(t.edge_v), hi_v(1.0f - t.edge_v);
    const M interior = (su >= lo_u) & (su <= hi_u) & (sv >= lo_v) & (sv <= hi_v);
    if (xsimd::all(interior)) {
        // (nothing to check)
    } else if (const MI moved = cube_pixel_of(t, x, y, z) != k; xsimd::any(moved)) {
        F cx, cy, cz;
        point(F(0.5f), F(0.5f), cx, cy, cz);
        const M m = xsimd::bool_cast(moved);
        x = xsimd::select(m, cx, x), y = xsimd::select(m, cy, y), z = xsimd::select(m, cz, z);
    }
}

/// The pick of one block of W samples from the words at u0, u1.
template <bool kCdf>
BATCHTEX_HOT void pick_block(const EnvTables& t, const uint32_t* u0, const uint32_t* u1, I& k,
                             F& pdf) {
    const I w0 = I::load_unaligned(reinterpret_cast<const int32_t*>(u0));
    const I w1 = I::load_unaligned(reinterpret_cast<const int32_t*>(u1));
    if constexpr (kCdf)
        pick_cdf(t, w0, w1, k, pdf);
    else
        pick_alias(t, w0, w1, k, pdf);
}

/// The point-in-pixel warp of a call (one branch per call, so that each loop inlines one).
enum class Warp { LatLong, CubeNewton, CubeSeries };

/// The rest of one block of W samples, the pixels k picked: the point from the words at u2,
/// u3 and the outputs at the same offset (null ones are not written; without kExtra only
/// the direction and pdf, which are never null). The integer part (pick, row and column) is
/// exact, so the pixel, pdf and radiance equal the reference's.
template <Warp kWarp, bool kExtra = true>
BATCHTEX_HOT void finish_block(const EnvTables& t, const I& k, const F& pdf, const uint32_t* u2,
                               const uint32_t* u3, const EnvSampleOutput& o) {
    // The point, clamped into the guard band (env_tables.h) exactly as the reference does,
    // so that no point is within the float warp's error of its pixel's edge.
    const F su =
        xsimd::min(xsimd::max(word_to_unit(I::load_unaligned(reinterpret_cast<const int32_t*>(u2))),
                              F(t.lo_u)),
                   F(t.hi_u));
    const F sv =
        xsimd::min(xsimd::max(word_to_unit(I::load_unaligned(reinterpret_cast<const int32_t*>(u3))),
                              F(t.lo_v)),
                   F(t.hi_v));
    F x, y, z;
    if constexpr (kWarp != Warp::LatLong)
        cube_point<kWarp == Warp::CubeSeries>(t, k, su, sv, x, y, z);
    else
        latlong_point(t, k, su, sv, x, y, z);
    x.store_unaligned(o.dx);
    y.store_unaligned(o.dy);
    z.store_unaligned(o.dz);
    pdf.store_unaligned(o.pdf);
    if constexpr (!kExtra) return;
    if (o.pixel) k.store_unaligned(reinterpret_cast<int32_t*>(o.pixel));
    if (o.r || o.g || o.b) {
        const bool rgb = t.rad_channels == 3;
        F r, g, b, pad;
        fetch4(t.radiance, rgb ? k * I(3) : k, false, r, g, b, pad);
        if (!rgb) g = r, b = r;
        if (o.r) r.store_unaligned(o.r);
        if (o.g) g.store_unaligned(o.g);
        if (o.b) b.store_unaligned(o.b);
    }
}

template <class P>
P* at(P* p, size_t i) {
    return p ? p + i : nullptr;
}

template <bool kCdf, Warp kWarp>
BATCHTEX_FLATTEN void sample_range_of(const EnvTables& tables, const EnvSampleInput& in,
                                      const EnvSampleOutput& out, size_t begin,
                                      size_t end) noexcept {
    // A local copy: the outputs' stores cannot alias it, so the compiler keeps its fields
    // (and what the blocks derive from them, such as 1 / width) out of the loop.
    const EnvTables t = tables;
    size_t i = begin;
    // Large maps are bound by the random table reads: prefetch the alias entries kAhead
    // samples ahead, from u0 alone: (u0 n) >> 32 is the index or the one before it (the
    // carry of u1 n), an entry 16 bytes earlier, most often in the same cache line.
    constexpr size_t kAhead = 8 * W;
    const bool prefetch = !kCdf && size_t(t.n) * 16 > (size_t(1) << 20);
    // (The block's entries in SIMD, then one prefetch a lane: each lane's entry computed in
    // scalar costs a quarter of a lat-long sample's instructions.)
    auto prefetch_alias = [&](size_t b) {
        if (!prefetch || b + kAhead + W > end) return;
        I idx, unused;
        mul_u32_wide(I::load_unaligned(reinterpret_cast<const int32_t*>(in.u0 + b + kAhead)), t.n,
                     idx, unused);
        size_t o[W];
        lane_offsets(idx, o);
        BATCHTEX_UNROLL for (int l = 0; l < W; ++l)
            __builtin_prefetch(t.alias + o[l] * EnvTables::kAliasStride);
    };
    auto outputs = [&](size_t b) {
        return EnvSampleOutput{at(out.dx, b), at(out.dy, b), at(out.dz, b), at(out.pdf, b),
                               at(out.r, b),  at(out.g, b),  at(out.b, b),  at(out.pixel, b)};
    };
    // What the rest of a sample reads at its pixel (the radiance) is a second random read
    // after the pick's: a group of blocks is picked first, with those reads prefetched,
    // then finished.
    // The cdf method's searches run kGroup blocks at a time as well.
    constexpr int kGroup = 8;
    const bool rad = out.r || out.g || out.b;
    if (rad || kCdf) {
        for (; i + kGroup * W <= end; i += kGroup * W) {
            alignas(64) int32_t ks[kGroup][W];
            alignas(64) float ps[kGroup][W];
            if constexpr (kCdf) {
                I kk[kGroup];
                F pp[kGroup];
                pick_cdf_group<kGroup>(t, in.u0 + i, in.u1 + i, kk, pp);
                for (int g = 0; g < kGroup; ++g) {
                    kk[g].store_aligned(ks[g]);
                    pp[g].store_aligned(ps[g]);
                }
            }
            for (int g = 0; g < kGroup; ++g) {
                const size_t b = i + size_t(g) * W;
                if constexpr (!kCdf) {
                    prefetch_alias(b);
                    I k;
                    F pdf;
                    pick_block<kCdf>(t, in.u0 + b, in.u1 + b, k, pdf);
                    k.store_aligned(ks[g]);
                    pdf.store_aligned(ps[g]);
                }
                if (rad)
                    for (int l = 0; l < W; ++l)
                        __builtin_prefetch(t.radiance + size_t(ks[g][l]) * t.rad_channels);
            }
            // Direction and pdf only (the cdf method's): no tests of the optional outputs.
            const bool plain = !rad && !out.pixel;
            for (int g = 0; g < kGroup; ++g) {
                const size_t b = i + size_t(g) * W;
                const I k = I::load_aligned(ks[g]);
                const F pdf = F::load_aligned(ps[g]);
                if (plain)
                    finish_block<kWarp, false>(t, k, pdf, in.u2 + b, in.u3 + b,
                                               {out.dx + b, out.dy + b, out.dz + b, out.pdf + b});
                else
                    finish_block<kWarp>(t, k, pdf, in.u2 + b, in.u3 + b, outputs(b));
            }
        }
    }
    // Direction and pdf only (the common call): no per-block tests of the optional outputs.
    if (!rad && !out.pixel)
        for (; i + W <= end; i += W) {
            prefetch_alias(i);
            I k;
            F pdf;
            pick_block<kCdf>(t, in.u0 + i, in.u1 + i, k, pdf);
            finish_block<kWarp, false>(t, k, pdf, in.u2 + i, in.u3 + i,
                                       {out.dx + i, out.dy + i, out.dz + i, out.pdf + i});
        }
    for (; i + W <= end; i += W) {
        prefetch_alias(i);
        I k;
        F pdf;
        pick_block<kCdf>(t, in.u0 + i, in.u1 + i, k, pdf);
        finish_block<kWarp>(t, k, pdf, in.u2 + i, in.u3 + i, outputs(i));
    }
    if (i == end) return;
    // The tail through the same blocks on a padded copy.
    const size_t m = end - i;
    uint32_t lu[4][W] = {}, lp[W];
    float lf[7][W];
    for (size_t j = 0; j < m; ++j)
        lu[0][j] = in.u0[i + j], lu[1][j] = in.u1[i + j], lu[2][j] = in.u2[i + j],
        lu[3][j] = in.u3[i + j];
    I k;
    F pdf;
    pick_block<kCdf>(t, lu[0], lu[1], k, pdf);
    finish_block<kWarp>(t, k, pdf, lu[2], lu[3],
                        {lf[0], lf[1], lf[2], lf[3], lf[4], lf[5], lf[6], lp});
    float* const dst[7] = {out.dx, out.dy, out.dz, out.pdf, out.r, out.g, out.b};
    for (int c = 0; c < 7; ++c)
        if (dst[c]) std::memcpy(dst[c] + i, lf[c], m * sizeof(float));
    if (out.pixel) std::memcpy(out.pixel + i, lp, m * sizeof(uint32_t));
}

/// The method's loop with the call's warp: lat-long, or the cube's series or Newton.
template <bool kCdf>
void sample_range_by_warp(const EnvTables& t, const EnvSampleInput& in, const EnvSampleOutput& out,
                          size_t begin, size_t end) noexcept {
    if (!t.cube)
        sample_range_of<kCdf, Warp::LatLong>(t, in, out, begin, end);
    else if (t.width >= EnvTables::kCubeSeriesMin)
        sample_range_of<kCdf, Warp::CubeSeries>(t, in, out, begin, end);
    else
        sample_range_of<kCdf, Warp::CubeNewton>(t, in, out, begin, end);
}

/// Alias method, either layout.
void sample_range(const EnvTables& t, const EnvSampleInput& in, const EnvSampleOutput& out,
                  size_t begin, size_t end) noexcept {
    sample_range_by_warp<false>(t, in, out, begin, end);
}

/// CDF method, either layout.
void sample_cdf_range(const EnvTables& t, const EnvSampleInput& in, const EnvSampleOutput& out,
                      size_t begin, size_t end) noexcept {
    sample_range_by_warp<true>(t, in, out, begin, end);
}

template <bool kCube>
BATCHTEX_HOT void pdf_block(const EnvTables& t, const float* px, const float* py, const float* pz,
                            float* pdf) {
    F x = F::load_unaligned(px), y = F::load_unaligned(py), z = F::load_unaligned(pz);
    const F inf(INFINITY);
    const F ax = xsimd::abs(x), ay = xsimd::abs(y), az = xsimd::abs(z);
    const F mx = xsimd::max(ax, xsimd::max(ay, az));
    const M valid = (ax < inf) & (ay < inf) & (az < inf) & (mx > F(0.0f));
    I k;
    if constexpr (kCube) {
        // The double lookup takes any finite float direction as it is (as the reference).
        k = cube_pixel_of(t, xsimd::select(valid, x, F(0.0f)), xsimd::select(valid, y, F(1.0f)),
                          xsimd::select(valid, z, F(0.0f)));
    } else {
        // Huge or tiny directions scaled to a largest component of 1 (so the squares stay
        // finite and normal); others as they are, so that a direction from sample() takes
        // exactly the lookup sample() checked it with. Invalid ones go to +y.
        const M rescale = (mx > F(0x1.0p60f)) | (mx < F(0x1.0p-60f));
        const F inv = xsimd::select(valid & rescale, F(1.0f) / mx, F(1.0f));
        x = xsimd::select(valid, x * inv, F(0.0f));
        y = xsimd::select(valid, y * inv, F(1.0f));
        z = xsimd::select(valid, z * inv, F(0.0f));
        k = pixel_of(t, x, y, z);
    }
    const F p = gather_f32<4>(t.pdf, k);
    xsimd::select(valid, p, F(0.0f)).store_unaligned(pdf);
}

template <bool kCube>
void pdf_range_of(const EnvTables& t, const float* dx, const float* dy, const float* dz, float* pdf,
                  size_t begin, size_t end) noexcept {
    size_t i = begin;
    for (; i + W <= end; i += W) pdf_block<kCube>(t, dx + i, dy + i, dz + i, pdf + i);
    if (i == end) return;
    const size_t m = end - i;
    float lx[W] = {}, ly[W] = {}, lz[W] = {}, lp[W];
    std::memcpy(lx, dx + i, m * sizeof(float));
    std::memcpy(ly, dy + i, m * sizeof(float));
    std::memcpy(lz, dz + i, m * sizeof(float));
    pdf_block<kCube>(t, lx, ly, lz, lp);
    std::memcpy(pdf + i, lp, m * sizeof(float));
}

void pdf_range(const EnvTables& t, const float* dx, const float* dy, const float* dz, float* pdf,
               size_t begin, size_t end) noexcept {
    if (t.cube)
        pdf_range_of<true>(t, dx, dy, dz, pdf, begin, end);
    else
        pdf_range_of<false>(t, dx, dy, dz, pdf, begin, end);
}

// ---- direction lookups: directions and differentials to map coordinates -----------------

/// The directions and differentials of requests [i, i + W) (null differentials count as 0).
struct DirBlock {
    F d[3], dx[3], dy[3];
};

BATCHTEX_HOT void load_dirs(const EnvRequests& r, size_t i, DirBlock& b) {
    for (int k = 0; k < 3; ++k) {
        b.d[k] = F::load_unaligned(r.dir[k] + i);
        b.dx[k] = r.ddx[k] ? F::load_unaligned(r.ddx[k] + i) : F(0.0f);
        b.dy[k] = r.ddy[k] ? F::load_unaligned(r.ddy[k] + i) : F(0.0f);
    }
}

/// floor(log2 m) for finite m > 0 (denormals included).
BATCHTEX_HOT I exponent_of(const F& m) {
    const M small = m < F(0x1.0p-100f);
    const F mm = xsimd::select(small, m * F(0x1.0p100f), m);
    const I e = ((xsimd::bitwise_cast<I>(mm) >> 23) & I(0xFF)) - I(127);
    return xsimd::select(xsimd::bool_cast(small), e - I(100), e);
}

/// 2^k for |k| <= 300 as three factors of at most 2^100 that move one way (applied in
/// turn, no step underflows unless the result does).
struct Pow2 {
    F f[3];
};
BATCHTEX_HOT Pow2 pow2_of(const I& k) {
    Pow2 p;
    I r = k;
    BATCHTEX_UNROLL for (int step = 0; step < 3; ++step) {
        const I j = xsimd::min(xsimd::max(r, I(-100)), I(100));
        p.f[step] = bits_to_float((j + I(127)) << 23);
        r = r - j;
    }
    return p;
}
BATCHTEX_HOT F mul_pow2(const F& v, const Pow2& p) {
    return v * p.f[0] * p.f[1] * p.f[2];
}
BATCHTEX_HOT F mul_pow2(const F& v, const I& k) {
    return mul_pow2(v, pow2_of(k));
}

/// The power-of-two scales of a block: the direction times 2^ed (largest component in
/// [1, 2)), each differential times its own 2^ex, 2^ey (by its largest finite component;
/// 1 when none is above 0), all exact. The coordinates are of degree 0 in the direction, their
/// derivatives of degree -1 in it and 1 in the differential: a derivative of the scaled vectors
/// times 2^(ed - ex) is the derivative of the given ones, and no square overflows or underflows on
/// the way. (The scaled direction's components round as floats do, denormals included: a component
/// about 2^149 below the largest becomes the smallest denormal of its sign.) Invalid directions
/// become +y. Returns the valid lanes.
/// plain: every lane's direction is within 2^+-20 and its differentials within 2^+-40 (or
/// 0, Inf or NaN): no scaling is needed, and none is done (the scales are then 0; the
/// caller may skip them).
BATCHTEX_HOT M normalise_dirs(DirBlock& b, I& ed, I& ex, I& ey, bool& plain) {
    const F inf(INFINITY);
    const F ax = xsimd::abs(b.d[0]), ay = xsimd::abs(b.d[1]), az = xsimd::abs(b.d[2]);
    const F mx = xsimd::max(ax, xsimd::max(ay, az));
    const M valid = (ax < inf) & (ay < inf) & (az < inf) & (mx > F(0.0f));
    auto finite_max = [&](const F* v) {
        F m(0.0f);
        for (int k = 0; k < 3; ++k) {
            const F a = xsimd::abs(v[k]);
            m = xsimd::max(m, xsimd::select(a < inf, a, F(0.0f)));
        }
        return m;
    };
    const F mdx = finite_max(b.dx), mdy = finite_max(b.dy);
    // (Directions within 2^+-20: the lat-long rho^2 >= 1e-18 |d|^2 off the pole axis stays
    // normal; differentials within 2^+-40: their squares do.)
    auto in_range = [&](const F& m, float e) { return (m >= F(1.0f / e)) & (m <= F(e)); };
    const float rd = 0x1.0p20f, rv = 0x1.0p40f;
    plain = xsimd::all((!valid) | (in_range(mx, rd) & (in_range(mdx, rv) | (mdx == F(0.0f))) &
                                   (in_range(mdy, rv) | (mdy == F(0.0f)))));
    if (plain) {
        ed = ex = ey = I(0);
        for (int k = 0; k < 3; ++k) b.d[k] = xsimd::select(valid, b.d[k], F(k == 1 ? 1.0f : 0.0f));
        return valid;
    }
    ed = xsimd::select(xsimd::bool_cast(valid),
                       I(0) - exponent_of(xsimd::select(valid, mx, F(1.0f))), I(0));
    // A component that the scaling flushes to 0 keeps the smallest denormal of its sign: it
    // is negligible, but times an infinite differential it still gives Inf, not NaN, as in
    // the double reference.
    const F tiny = bits_to_float(I(1));
    for (int k = 0; k < 3; ++k) {
        F v = mul_pow2(b.d[k], ed);
        v = xsimd::select((v == F(0.0f)) & (b.d[k] != F(0.0f)), copy_sign(tiny, b.d[k]), v);
        b.d[k] = xsimd::select(valid, v, F(k == 1 ? 1.0f : 0.0f));
    }
    auto scale_diff = [&](F* v, const F& m, I& ev) {
        // By the largest finite component (Inf and NaN stay as they are).
        const M fin = m > F(0.0f);
        ev = xsimd::select(xsimd::bool_cast(fin),
                           I(0) - exponent_of(xsimd::select(fin, m, F(1.0f))), I(0));
        for (int k = 0; k < 3; ++k) v[k] = mul_pow2(v[k], ev);
    };
    scale_diff(b.dx, mdx, ex);
    scale_diff(b.dy, mdy, ey);
    return valid;
}

/// |v| of a 2- or 3-vector of scaled components; like_hypot: Inf wherever a component is
/// Inf, NaN or not (std::hypot's rule; otherwise NaN propagates as in sqrt of the sum).
template <int N>
BATCHTEX_HOT F norm_of(const F* v, bool like_hypot) {
    F sum(0.0f);
    M any_inf(false);
    for (int k = 0; k < N; ++k) {
        sum = fmadd(v[k], v[k], sum);
        any_inf = any_inf | (xsimd::abs(v[k]) == F(INFINITY));
    }
    const F r = xsimd::sqrt(sum);
    return like_hypot ? xsimd::select(any_inf, F(INFINITY), r) : r;
}

/// Lat-long: env::latlong_footprint in float (s, t, dsdx, dtdx, dsdy, dtdy); invalid
/// directions get s = t = NaN (sample() gives the fill) and zero derivatives.
BATCHTEX_HOT void latlong_coords_block(DirBlock& b, bool iso, F c[6]) {
    // The azimuth from the direction as given (atan2 takes any scale, and the scaling could
    // flush a component 2^-149 below the largest).
    F s = atan2_fast(b.d[0], negate(b.d[2])) * F(float(0.5 / kPi));
    I ed, ex, ey;
    bool plain;
    const M valid = normalise_dirs(b, ed, ex, ey, plain);
    const Pow2 one{{F(1.0f), F(1.0f), F(1.0f)}};
    const Pow2 kx = plain ? one : pow2_of(ed - ex), ky = plain ? one : pow2_of(ed - ey);
    const F x = b.d[0], y = b.d[1], z = b.d[2];
    const F rho2 = fmadd(x, x, z * z), rho = xsimd::sqrt(rho2);
    const F len2 = fmadd(y, y, rho2), len = xsimd::sqrt(len2);
    const F t = atan2_fast(rho, y) * F(float(1 / kPi));
    s = xsimd::select(s < F(0.0f), s + F(1.0f), s);
    s = xsimd::select(s >= F(1.0f), F(0.0f), s);
    const M pole = rho <= F(float(env::kPoleAxis)) * len;
    const F lim = F(float(env::kMaxLatlongDs));
    auto clamp_ds = [&](const F& v) {
        return xsimd::select(v < -lim, -lim, xsimd::select(v > lim, lim, v));
    };
    // Off the axis: ds = metric (x dz - z dx) / (2 pi rho^2), metric = sin(theta) for the
    // isotropic filters; dt = (y (x dx + z dz) / rho - rho dy) / (pi |d|^2).
    const F inv_rho = F(1.0f) / rho, inv_len = F(1.0f) / len;
    const F ks = (iso ? rho * inv_len : F(1.0f)) * (inv_rho * inv_rho) * F(float(0.5 / kPi));
    const F kt = inv_len * inv_len * F(float(1 / kPi));
    // (A plain block has nothing to rescale.)
    auto rescale = [&](const F& v, const Pow2& kv) { return plain ? v : mul_pow2(v, kv); };
    auto ds = [&](const F* v, const Pow2& kv) {
        return clamp_ds(rescale(fmadd(x, v[2], negate(z * v[0])) * ks, kv));
    };
    auto dt = [&](const F* v, const Pow2& kv) {
        return rescale(fmadd(y * fmadd(x, v[0], z * v[2]), inv_rho, negate(rho * v[1])) * kt, kv);
    };
    const F zero(0.0f), nan(NAN);
    c[0] = xsimd::select(valid, s, nan);
    c[1] = xsimd::select(valid, t, nan);
    c[2] = xsimd::select(valid, ds(b.dx, kx), zero);
    c[3] = xsimd::select(valid, dt(b.dx, kx), zero);
    c[4] = xsimd::select(valid, ds(b.dy, ky), zero);
    c[5] = xsimd::select(valid, dt(b.dy, ky), zero);
    // On the axis (rare: only blocks with such a lane): every azimuth; the polar extent is
    // the differential's length off it.
    const M on_axis = pole & valid;
    if (!xsimd::any(on_axis)) return;
    const F kp = inv_len * F(float(1 / kPi));
    auto polar = [&](const F* v, const Pow2& kv) {
        const F xz[2] = {v[0], v[2]};
        return rescale(norm_of<2>(xz, true) * kp, kv);
    };
    const F px = polar(b.dx, kx), py = polar(b.dy, ky);
    const F pole_dsdx = iso ? F(0.0f) : xsimd::select(px > F(0.0f), lim, F(0.0f));
    c[2] = xsimd::select(on_axis, pole_dsdx, c[2]);
    c[3] = xsimd::select(on_axis, px, c[3]);
    c[4] = xsimd::select(on_axis, zero, c[4]);
    c[5] = xsimd::select(on_axis, py, c[5]);
}

/// Face coordinates (sc, tc, ma) of a vector on per-lane faces (direction.h's table; linear,
/// so the same for the differentials).
BATCHTEX_HOT void cube_axes(const I& face, const F* v, F& sc, F& tc, F& ma) {
    const M f0 = xsimd::bool_cast(face == I(0)), f1 = xsimd::bool_cast(face == I(1)),
            f2 = xsimd::bool_cast(face == I(2)), f3 = xsimd::bool_cast(face == I(3)),
            f4 = xsimd::bool_cast(face == I(4)), f5 = xsimd::bool_cast(face == I(5));
    // +x (-z, -y, x), -x (z, -y, -x), +y (x, z, y), -y (x, -z, -y), +z (x, -y, z),
    // -z (-x, -y, -z).
    sc = xsimd::select(f0, negate(v[2]),
                       xsimd::select(f1, v[2], xsimd::select(f5, negate(v[0]), v[0])));
    tc = xsimd::select(f2, v[2], xsimd::select(f3, negate(v[2]), negate(v[1])));
    ma = xsimd::select(
        f0, v[0],
        xsimd::select(
            f1, negate(v[0]),
            xsimd::select(f2, v[1],
                          xsimd::select(f3, negate(v[1]), xsimd::select(f4, v[2], negate(v[2]))))));
}

/// Cube: env::cube_blend_faces in float: three slots per request (the primary face, then
/// the faces of the other two axes in increasing order), each with its face (kNoFace where
/// not blended) and normalised weight; returns 1 when no lane blends (slots 1 and 2 unused),
/// else 3. kv: the differentials' derivative scales (normalise_dirs).
BATCHTEX_HOT int cube_slots_block(DirBlock& b, I face[3], F w[3], Pow2 kv[2]) {
    I ed, ex, ey;
    bool plain;
    const M valid = normalise_dirs(b, ed, ex, ey, plain);
    const Pow2 one{{F(1.0f), F(1.0f), F(1.0f)}};
    kv[0] = plain ? one : pow2_of(ed - ex);
    kv[1] = plain ? one : pow2_of(ed - ey);
    const F* d = b.d;
    const F ax = xsimd::abs(d[0]), ay = xsimd::abs(d[1]), az = xsimd::abs(d[2]);
    const M on_z = (az >= ax) & (az >= ay), on_y = (!on_z) & (ay >= ax);
    const M pos_x = d[0] >= F(0.0f), pos_y = d[1] >= F(0.0f), pos_z = d[2] >= F(0.0f);
    const I axis = xsimd::select(xsimd::bool_cast(on_z), I(2),
                                 xsimd::select(xsimd::bool_cast(on_y), I(1), I(0)));
    const M pos = (on_z & pos_z) | (on_y & pos_y) | ((!on_z) & (!on_y) & pos_x);
    const I none(EnvKernels::kNoFace);
    face[0] = xsimd::select(xsimd::bool_cast(valid),
                            axis + axis + xsimd::select(xsimd::bool_cast(pos), I(0), I(1)), none);
    const F len = norm_of<3>(d, false);
    const F rx = mul_pow2(norm_of<3>(b.dx, false), kv[0]),
            ry = mul_pow2(norm_of<3>(b.dy, false), kv[1]);
    // std::max(rx, ry) and |d| std::min(kMaxCubeBlend, kCubeBlendReach radius) with
    // radius = max(rx, ry) / |d|, NaN and all (no division: the margin compares as
    // |d| delta).
    const F rmax = xsimd::select(rx < ry, ry, rx);
    const M blend = valid & (rmax > F(0.0f));
    // m_max - m_a = (|d_p| - |d_a|) / |d|: the difference is exact where it matters (within a
    // factor 2, Sterbenz), so u keeps its precision for footprints of any size.
    const F amax = xsimd::max(ax, xsimd::max(ay, az));
    w[0] = F(1.0f);
    w[1] = w[2] = F(0.0f);
    face[1] = face[2] = none;
    const F reach = F(float(env::kCubeBlendReach)) * rmax, cap = F(float(env::kMaxCubeBlend)) * len;
    const F margin = xsimd::select(reach < cap, reach, cap);  // (denormal for tiny footprints)
    // Candidates: lanes whose second largest |d_a| is within the margin (u > 0 below).
    const F amid = xsimd::max(xsimd::min(ax, ay), xsimd::min(xsimd::max(ax, ay), az));
    if (!xsimd::any(blend & (amax - amid < margin))) return 1;
    F sum(1.0f);
    for (int k = 1; k < 3; ++k) {
        // Slot 1: the lowest axis that is not the primary's; slot 2: the highest.
        const I a = k == 1 ? xsimd::select(axis == I(0), I(1), I(0))
                           : xsimd::select(axis == I(2), I(1), I(2));
        const F da = xsimd::select(xsimd::bool_cast(a == I(0)), d[0],
                                   xsimd::select(xsimd::bool_cast(a == I(1)), d[1], d[2]));
        const F u = F(1.0f) - (amax - xsimd::abs(da)) / margin;
        const M in = blend & (u > F(0.0f)) & (da != F(0.0f));
        const F tt = xsimd::min(F(1.0f), u);
        w[k] = xsimd::select(in, tt * tt * (F(3.0f) - F(2.0f) * tt), F(0.0f));
        sum += w[k];
        face[k] =
            xsimd::select(xsimd::bool_cast(in),
                          a + a + xsimd::select(xsimd::bool_cast(da < F(0.0f)), I(1), I(0)), none);
    }
    // Most blocks blend no face: the secondary slots' footprints only where one does.
    const int slots = xsimd::any(w[1] > F(0.0f)) || xsimd::any(w[2] > F(0.0f)) ? 3 : 1;
    const F inv_sum = F(1.0f) / sum;
    for (int k = 0; k < 3; ++k) w[k] = w[k] * inv_sum;
    return slots;
}

/// The footprint of the cube slot on per-lane faces f (cube_footprint_on): s, t times scale
/// plus off, the derivatives times scale.
BATCHTEX_HOT void cube_slot_footprint(const DirBlock& b, const Pow2 kv[2], const I& f, float scale,
                                      float off, F c[6]) {
    const F fs(scale), fo(off);
    // (s, t) = (sc, tc) / (2 m) + 1/2, ds = (dsc m - sc dm) / (2 m^2).
    F sc, tc, m, dsc, dtc, dm;
    cube_axes(f, b.d, sc, tc, m);
    const F inv = F(0.5f) / m, inv2 = inv / m;
    c[0] = fmadd(fmadd(sc, inv, F(0.5f)), fs, fo);
    c[1] = fmadd(fmadd(tc, inv, F(0.5f)), fs, fo);
    const F* v[2] = {b.dx, b.dy};
    for (int q = 0; q < 2; ++q) {
        cube_axes(f, v[q], dsc, dtc, dm);
        c[2 + 2 * q] = mul_pow2(fmadd(dsc, m, negate(sc * dm)) * inv2 * fs, kv[q]);
        c[3 + 2 * q] = mul_pow2(fmadd(dtc, m, negate(tc * dm)) * inv2 * fs, kv[q]);
    }
}

/// Runs block(requests, i) over [begin, end), the tail on a padded copy (zero directions:
/// invalid) through the same block; store(i, m) writes the first m lanes of a block.
template <class Block>
BATCHTEX_HOT void dir_blocks(const EnvRequests& req, size_t begin, size_t end, Block&& block) {
    size_t i = begin;
    for (; i + W <= end; i += W) block(req, i, size_t(W));
    if (i == end) return;
    const size_t m = end - i;
    float pad[9][W] = {};
    EnvRequests r;
    for (int k = 0; k < 3; ++k) {
        std::memcpy(pad[k], req.dir[k] + i, m * sizeof(float));
        if (req.ddx[k]) std::memcpy(pad[3 + k], req.ddx[k] + i, m * sizeof(float));
        if (req.ddy[k]) std::memcpy(pad[6 + k], req.ddy[k] + i, m * sizeof(float));
        r.dir[k] = pad[k], r.ddx[k] = pad[3 + k], r.ddy[k] = pad[6 + k];
    }
    // The padded block reads lanes [0, W) of the copy; the caller's offset i still places
    // the output.
    block(r, i, m);
}

BATCHTEX_FLATTEN void latlong_coords_range(const EnvRequests& req, bool isotropic,
                                           float* const out[6], size_t begin, size_t end) noexcept {
    dir_blocks(req, begin, end, [&](const EnvRequests& r, size_t i, size_t m) {
        F c[6];
        DirBlock b;
        load_dirs(r, m == size_t(W) ? i : 0, b);
        latlong_coords_block(b, isotropic, c);
        for (int q = 0; q < 6; ++q) {
            if (m == size_t(W)) {
                c[q].store_unaligned(out[q] + i);
            } else {
                float l[W];
                c[q].store_unaligned(l);
                std::memcpy(out[q] + i, l, m * sizeof(float));
            }
        }
    });
}

BATCHTEX_FLATTEN void cube_slots_range(const EnvRequests& req, float scale, float off,
                                       const CubeSlots& out, size_t begin, size_t end) noexcept {
    dir_blocks(req, begin, end, [&](const EnvRequests& r, size_t i, size_t m) {
        I face[3];
        F w[3], c[3][6];
        DirBlock b;
        load_dirs(r, m == size_t(W) ? i : 0, b);
        Pow2 kv[2];
        const int slots = cube_slots_block(b, face, w, kv);
        for (int k = 0; k < slots; ++k)
            cube_slot_footprint(b, kv, xsimd::min(face[k], I(5)), scale, off, c[k]);
        // An unused slot's face is kNoFace and nothing else of it is written.
        for (int k = 0; k < 3; ++k) {
            const size_t o = size_t(k) * out.stride + i;
            if (m == size_t(W)) {
                face[k].store_unaligned(out.face + o);
                if (k >= slots) continue;
                w[k].store_unaligned(out.w + o);
                for (int q = 0; q < 6; ++q) c[k][q].store_unaligned(out.c[q] + o);
                continue;
            }
            alignas(64) int32_t lf[W];
            alignas(64) float lw[W], lc[6][W];
            face[k].store_aligned(lf);
            std::memcpy(out.face + o, lf, m * sizeof(int32_t));
            if (k >= slots) continue;
            w[k].store_aligned(lw);
            for (int q = 0; q < 6; ++q) c[k][q].store_aligned(lc[q]);
            std::memcpy(out.w + o, lw, m * sizeof(float));
            for (int q = 0; q < 6; ++q) std::memcpy(out.c[q] + o, lc[q], m * sizeof(float));
        }
    });
}

// The trig on its own, for the accuracy tests (tails padded likewise).
void sincos_range(const float* x, float* s, float* c, size_t n) noexcept {
    for (size_t i = 0; i < n; i += W) {
        float lx[W] = {}, ls[W], lc[W];
        const size_t m = n - i < size_t(W) ? n - i : size_t(W);
        std::memcpy(lx, x + i, m * sizeof(float));
        F fs, fc;
        sincos_fast(F::load_unaligned(lx), fs, fc);
        fs.store_unaligned(ls);
        fc.store_unaligned(lc);
        std::memcpy(s + i, ls, m * sizeof(float));
        std::memcpy(c + i, lc, m * sizeof(float));
    }
}

void atan2_range(const float* y, const float* x, float* r, size_t n) noexcept {
    for (size_t i = 0; i < n; i += W) {
        float ly[W] = {}, lx[W] = {}, lr[W];
        const size_t m = n - i < size_t(W) ? n - i : size_t(W);
        std::memcpy(ly, y + i, m * sizeof(float));
        std::memcpy(lx, x + i, m * sizeof(float));
        atan2_fast(F::load_unaligned(ly), F::load_unaligned(lx)).store_unaligned(lr);
        std::memcpy(r + i, lr, m * sizeof(float));
    }
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
