// Environment-map sampling kernels (lat-long, alias method): one template source,
// compiled once per ISA (env_isa.cpp). They follow reference/env_sample.cpp step for step;
// the integer part (pixel pick, coin, row and column) is exact, so the pixel, pdf and
// radiance equal the reference's, and only the vector trigonometry below (stated errors)
// makes the direction differ.
#pragma once

#include <cmath>
#include <cstring>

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
    s_out = xsimd::select(neg_s, -ss, ss);
    c_out = xsimd::select(neg_c, -cc, cc);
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
    F s = atan2_fast(x, -z) * F(float(0.5 / kPi));
    s = xsimd::select(s < F(0.0f), s + F(1.0f), s);
    s = xsimd::select(s >= F(1.0f), F(0.0f), s);
    const I col = xsimd::min(xsimd::to_int(s * F(float(t.width))), I(int32_t(t.width) - 1));
    const I row = xsimd::min(xsimd::to_int(tt * F(float(t.height))), I(int32_t(t.height) - 1));
    return row * I(int32_t(t.width)) + col;
}

BATCHTEX_HOT F word_to_unit(const I& u) {
    return xsimd::to_float((u >> 8) & I(0xFFFFFF)) * F(0x1.0p-24f);
}

/// One block of W samples: inputs u[0..3] and outputs at the same offset (null ones are
/// not written).
BATCHTEX_HOT void sample_block(const EnvTables& t, const uint32_t* const u[4],
                               const EnvSampleOutput& o) {
    const I u0 = I::load_unaligned(reinterpret_cast<const int32_t*>(u[0]));
    const I u1 = I::load_unaligned(reinterpret_cast<const int32_t*>(u[1]));
    // Pick: index and coin from the 64-bit word u0:u1 (alias_split), then the entry's
    // threshold and alias. One 16-byte entry: threshold, alias, and both pdfs
    // (kAliasStride = 4 words), with one 128-bit load per lane and a transpose (faster
    // than four gathers here).
    I idx, coin;
    alias_split_lanes(u0, u1, t.n, idx, coin);
    F e_thr, e_ali, e_pi, e_pa;
    fetch4(reinterpret_cast<const float*>(t.alias), idx << 2, false, e_thr, e_ali, e_pi, e_pa);
    const MI keep = less_u32(coin, xsimd::bitwise_cast<I>(e_thr));
    const I k = xsimd::select(keep, idx, xsimd::bitwise_cast<I>(e_ali));
    const F pdf = xsimd::select(xsimd::bool_cast(keep), e_pi, e_pa);
    // Row and column of k: a float quotient (off by at most one for height < 2^20), fixed up.
    const I wi(int32_t(t.width));
    I row = xsimd::to_int(xsimd::to_float(k) * F(1.0f / float(t.width)));
    I col = k - row * wi;
    const MI under = col < I(0), over = col >= wi;
    row = xsimd::select(under, row - I(1), xsimd::select(over, row + I(1), row));
    col = xsimd::select(under, col + wi, xsimd::select(over, col - wi, col));
    F ea, eb, unused;
    fetch4(t.rows, row << 2, false, ea, eb, unused, unused);
    const M north = xsimd::bool_cast(row + row + I(1) <= I(int32_t(t.height)));
    // The point: azimuth offset from the column's start, e linear in v (uniform solid angle).
    // Clamped into the guard band (env_tables.h) exactly as the reference does, so that no
    // point is within the trig's error of its pixel's edge.
    const F su = xsimd::min(
        xsimd::max(word_to_unit(I::load_unaligned(reinterpret_cast<const int32_t*>(u[2]))),
                   F(t.lo_u)),
        F(t.hi_u));
    const F sv = xsimd::min(
        xsimd::max(word_to_unit(I::load_unaligned(reinterpret_cast<const int32_t*>(u[3]))),
                   F(t.lo_v)),
        F(t.hi_v));
    // The azimuth in float, shifted by pi into sincos_fast's range (sin and cos change sign).
    const F colf = xsimd::to_float(col);
    auto direction = [&](const F& pu, const F& pv, F& x, F& y, F& z) {
        F sin_p, cos_p;
        sincos_fast(fmadd(colf + pu, F(float(t.dphi)), F(-kPiF)), sin_p, cos_p);
        // e from the row's pole-side edge (env_tables.h): a sum of non-negative terms, so
        // it keeps its relative precision next to the south pole too (1 - pv is exact
        // there: pv >= 1/2).
        const F e = fmadd(eb, xsimd::select(north, pv, F(1.0f) - pv), ea);
        const F sin_t = xsimd::sqrt(xsimd::max(e * (F(2.0f) - e), F(0.0f)));
        y = xsimd::select(north, F(1.0f) - e, e - F(1.0f));
        x = -(sin_t * sin_p);
        z = sin_t * cos_p;
    };
    F x, y, z;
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
    x.store_unaligned(o.dx);
    y.store_unaligned(o.dy);
    z.store_unaligned(o.dz);
    pdf.store_unaligned(o.pdf);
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

void sample_range(const EnvTables& t, const EnvSampleInput& in, const EnvSampleOutput& out,
                  size_t begin, size_t end) noexcept {
    size_t i = begin;
    // Large maps are bound by the random table reads: prefetch the entries kAhead samples
    // ahead, from u0 alone: (u0 n) >> 32 is the index or the one before it (the carry of
    // u1 n), an entry 16 bytes earlier, most often in the same cache line.
    constexpr size_t kAhead = 8 * W;
    const bool prefetch = size_t(t.n) * 16 > (size_t(1) << 20);
    for (; i + W <= end; i += W) {
        if (prefetch && i + kAhead + W <= end)
            for (size_t j = i + kAhead; j < i + kAhead + W; ++j)
                __builtin_prefetch(t.alias + size_t((uint64_t(in.u0[j]) * t.n) >> 32) *
                                                 EnvTables::kAliasStride);
        const uint32_t* const u[4] = {in.u0 + i, in.u1 + i, in.u2 + i, in.u3 + i};
        sample_block(t, u,
                     {at(out.dx, i), at(out.dy, i), at(out.dz, i), at(out.pdf, i), at(out.r, i),
                      at(out.g, i), at(out.b, i), at(out.pixel, i)});
    }
    if (i == end) return;
    // The tail through the same block on a padded copy.
    const size_t m = end - i;
    uint32_t lu[4][W] = {}, lp[W];
    float lf[7][W];
    for (size_t j = 0; j < m; ++j)
        lu[0][j] = in.u0[i + j], lu[1][j] = in.u1[i + j], lu[2][j] = in.u2[i + j],
        lu[3][j] = in.u3[i + j];
    const uint32_t* const u[4] = {lu[0], lu[1], lu[2], lu[3]};
    sample_block(t, u, {lf[0], lf[1], lf[2], lf[3], lf[4], lf[5], lf[6], lp});
    float* const dst[7] = {out.dx, out.dy, out.dz, out.pdf, out.r, out.g, out.b};
    for (int c = 0; c < 7; ++c)
        if (dst[c]) std::memcpy(dst[c] + i, lf[c], m * sizeof(float));
    if (out.pixel) std::memcpy(out.pixel + i, lp, m * sizeof(uint32_t));
}

BATCHTEX_HOT void pdf_block(const EnvTables& t, const float* px, const float* py, const float* pz,
                            float* pdf) {
    F x = F::load_unaligned(px), y = F::load_unaligned(py), z = F::load_unaligned(pz);
    const F inf(INFINITY);
    const F ax = xsimd::abs(x), ay = xsimd::abs(y), az = xsimd::abs(z);
    const F mx = xsimd::max(ax, xsimd::max(ay, az));
    const M valid = (ax < inf) & (ay < inf) & (az < inf) & (mx > F(0.0f));
    // Huge or tiny directions scaled to a largest component of 1 (so the squares stay
    // finite and normal); others as they are, so that a direction from sample() takes
    // exactly the lookup sample() checked it with. Invalid ones go to +y.
    const M rescale = (mx > F(0x1.0p60f)) | (mx < F(0x1.0p-60f));
    const F inv = xsimd::select(valid & rescale, F(1.0f) / mx, F(1.0f));
    x = xsimd::select(valid, x * inv, F(0.0f));
    y = xsimd::select(valid, y * inv, F(1.0f));
    z = xsimd::select(valid, z * inv, F(0.0f));
    const F p = gather_f32<4>(t.pdf, pixel_of(t, x, y, z));
    xsimd::select(valid, p, F(0.0f)).store_unaligned(pdf);
}

void pdf_range(const EnvTables& t, const float* dx, const float* dy, const float* dz, float* pdf,
               size_t begin, size_t end) noexcept {
    size_t i = begin;
    for (; i + W <= end; i += W) pdf_block(t, dx + i, dy + i, dz + i, pdf + i);
    if (i == end) return;
    const size_t m = end - i;
    float lx[W] = {}, ly[W] = {}, lz[W] = {}, lp[W];
    std::memcpy(lx, dx + i, m * sizeof(float));
    std::memcpy(ly, dy + i, m * sizeof(float));
    std::memcpy(lz, dz + i, m * sizeof(float));
    pdf_block(t, lx, ly, lz, lp);
    std::memcpy(pdf + i, lp, m * sizeof(float));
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
