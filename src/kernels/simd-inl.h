// What xsimd 8.1 lacks, per ISA: texel fetch (loads + transpose, or hardware gather),
// small-table lookup, and the BitOps the shared footprint math needs. Included only by
// the per-ISA TUs, inside their namespace's view of BATCHTEX_ARCH.
#pragma once

#include <immintrin.h>
#include <xsimd/xsimd.hpp>

#include <cstdint>
#include <type_traits>

#include "plan/footprint_math.h"

namespace batchtex::fpm {
namespace {
template <class A>
struct BitOps<xsimd::batch<float, A>> {
    using Int = xsimd::batch<int32_t, A>;
    static Int as_int(const xsimd::batch<float, A>& x) { return xsimd::bitwise_cast<Int>(x); }
    static xsimd::batch<float, A> as_float(const Int& i) {
        return xsimd::bitwise_cast<xsimd::batch<float, A>>(i);
    }
    static xsimd::batch<float, A> to_float(const Int& i) { return xsimd::to_float(i); }
};
}  // namespace
}  // namespace batchtex::fpm

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

using Arch = BATCHTEX_ARCH;
using F = xsimd::batch<float, Arch>;
using I = xsimd::batch<int32_t, Arch>;
using M = xsimd::batch_bool<float, Arch>;
constexpr int W = int(F::size);

inline F bits_to_float(const I& i) { return xsimd::bitwise_cast<F>(i); }

/// Texels of 4 floats at data + off[lane] for every lane, transposed to channel batches
/// (c0 .. c3). Loads + transpose, or 4 hardware gathers (AVX2, AVX-512) when asked.
// (Templates on the arch so that if constexpr discards the other ISAs' intrinsics.)
template <class A>
inline void fetch4(const float* data, const xsimd::batch<int32_t, A>& off, bool hw_gather,
                   xsimd::batch<float, A>& c0, xsimd::batch<float, A>& c1,
                   xsimd::batch<float, A>& c2, xsimd::batch<float, A>& c3) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        if (hw_gather) {
            const __m512i o = off;
            c0 = _mm512_i32gather_ps(o, data, 4);
            c1 = _mm512_i32gather_ps(_mm512_add_epi32(o, _mm512_set1_epi32(1)), data, 4);
            c2 = _mm512_i32gather_ps(_mm512_add_epi32(o, _mm512_set1_epi32(2)), data, 4);
            c3 = _mm512_i32gather_ps(_mm512_add_epi32(o, _mm512_set1_epi32(3)), data, 4);
            return;
        }
        alignas(64) int32_t o[16];
        off.store_aligned(o);
        // z_j holds the texels of lanes j, j+4, j+8, j+12 in its four 128-bit blocks.
        __m512 z[4];
        for (int j = 0; j < 4; ++j) {
            __m512 v = _mm512_castps128_ps512(_mm_loadu_ps(data + o[j]));
            v = _mm512_insertf32x4(v, _mm_loadu_ps(data + o[j + 4]), 1);
            v = _mm512_insertf32x4(v, _mm_loadu_ps(data + o[j + 8]), 2);
            z[j] = _mm512_insertf32x4(v, _mm_loadu_ps(data + o[j + 12]), 3);
        }
        // 4x4 transpose inside each block gives channels in lane order.
        const __m512 t0 = _mm512_unpacklo_ps(z[0], z[1]), t1 = _mm512_unpacklo_ps(z[2], z[3]);
        const __m512 t2 = _mm512_unpackhi_ps(z[0], z[1]), t3 = _mm512_unpackhi_ps(z[2], z[3]);
        c0 = _mm512_shuffle_ps(t0, t1, 0x44);
        c1 = _mm512_shuffle_ps(t0, t1, 0xEE);
        c2 = _mm512_shuffle_ps(t2, t3, 0x44);
        c3 = _mm512_shuffle_ps(t2, t3, 0xEE);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        if (hw_gather) {
            const __m256i o = off;
            c0 = _mm256_i32gather_ps(data, o, 4);
            c1 = _mm256_i32gather_ps(data, _mm256_add_epi32(o, _mm256_set1_epi32(1)), 4);
            c2 = _mm256_i32gather_ps(data, _mm256_add_epi32(o, _mm256_set1_epi32(2)), 4);
            c3 = _mm256_i32gather_ps(data, _mm256_add_epi32(o, _mm256_set1_epi32(3)), 4);
            return;
        }
        alignas(32) int32_t o[8];
        off.store_aligned(o);
        __m256 y[4];
        for (int j = 0; j < 4; ++j)
            y[j] = _mm256_insertf128_ps(_mm256_castps128_ps256(_mm_loadu_ps(data + o[j])),
                                        _mm_loadu_ps(data + o[j + 4]), 1);
        const __m256 t0 = _mm256_unpacklo_ps(y[0], y[1]), t1 = _mm256_unpacklo_ps(y[2], y[3]);
        const __m256 t2 = _mm256_unpackhi_ps(y[0], y[1]), t3 = _mm256_unpackhi_ps(y[2], y[3]);
        c0 = _mm256_shuffle_ps(t0, t1, 0x44);
        c1 = _mm256_shuffle_ps(t0, t1, 0xEE);
        c2 = _mm256_shuffle_ps(t2, t3, 0x44);
        c3 = _mm256_shuffle_ps(t2, t3, 0xEE);
    } else {
        (void)hw_gather;  // no hardware gather before AVX2
        alignas(16) int32_t o[4];
        off.store_aligned(o);
        __m128 r0 = _mm_loadu_ps(data + o[0]), r1 = _mm_loadu_ps(data + o[1]);
        __m128 r2 = _mm_loadu_ps(data + o[2]), r3 = _mm_loadu_ps(data + o[3]);
        _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
        c0 = r0, c1 = r1, c2 = r2, c3 = r3;
    }
}

/// table[idx[lane]] for a table of kMaxLevels int32 (idx in range).
template <class A>
inline xsimd::batch<int32_t, A> lookup(const int32_t* table, const xsimd::batch<int32_t, A>& idx) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        const __m512i lo = _mm512_loadu_si512(table), hi = _mm512_loadu_si512(table + 16);
        return _mm512_permutex2var_epi32(lo, idx, hi);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        const __m256i ix = idx;
        __m256i r = _mm256_permutevar8x32_epi32(_mm256_loadu_si256((const __m256i*)table), ix);
        for (int k = 1; k < 4; ++k) {
            const __m256i part =
                _mm256_permutevar8x32_epi32(_mm256_loadu_si256((const __m256i*)(table + 8 * k)), ix);
            const __m256i in_part = _mm256_cmpeq_epi32(_mm256_srli_epi32(ix, 3), _mm256_set1_epi32(k));
            r = _mm256_blendv_epi8(r, part, in_part);
        }
        return r;
    } else {
        alignas(16) int32_t i[4], r[4];
        idx.store_aligned(i);
        for (int k = 0; k < 4; ++k) r[k] = table[i[k]];
        return xsimd::batch<int32_t, A>::load_aligned(r);
    }
}

/// 2^-level for integer-valued levels 0..126 (exact).
inline F exp2_neg(const I& level) { return bits_to_float((I(127) - level) << 23); }

/// A level's real size along one axis: max(1, floor(size0 / 2^level)), exact.
inline F level_size(float size0, const I& level) {
    return xsimd::max(xsimd::floor(F(size0) * exp2_neg(level)), F(1.0f));
}

/// Integer-valued texel index i wrapped into [0, n) (n per lane), as float; `inside` is
/// cleared where black wrap puts it outside (the index is then clamped, so a load stays
/// in bounds). Exact for |i| < 2^22 (reduced coordinates keep them far below).
inline F wrap_index(const F& i, const F& n, Wrap w, M& inside) {
    switch (w) {
        case Wrap::Periodic: return i - n * xsimd::floor(i / n);
        case Wrap::Mirror: {
            const F n2 = n + n;
            const F m = i - n2 * xsimd::floor(i / n2);
            return xsimd::select(m < n, m, n2 - F(1.0f) - m);
        }
        case Wrap::Black: inside = inside & (i >= F(0.0f)) & (i < n); [[fallthrough]];
        case Wrap::Clamp: return xsimd::min(xsimd::max(i, F(0.0f)), n - F(1.0f));
    }
    return i;
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
