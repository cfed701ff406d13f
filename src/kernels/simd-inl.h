// What xsimd 8.1 lacks, per ISA: texel fetch (loads + transpose, or hardware gather),
// small-table lookup, and the BitOps the shared footprint math needs. Included only by
// the per-ISA TUs, inside their namespace's view of BATCHTEX_ARCH.
#pragma once

#include <cstddef>
#include <cstdint>
#include <immintrin.h>
#include <type_traits>

#include <xsimd/xsimd.hpp>

#include "base/footprint_math.h"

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

// Forced inlining for the hot helpers: at -O2 GCC keeps them out of line and spills the
// batch arrays they pass through memory. (A macro, not a symbol: nothing is shared.)
// Sanitizer builds define BATCHTEX_NO_FORCED_INLINE: instrumented, the flattened and
// unrolled blocks took GCC over ten minutes per kernel object. Inlining and unrolling
// change no result bits (no FP contraction; FMA is explicit), only speed.
#ifdef BATCHTEX_NO_FORCED_INLINE
#define BATCHTEX_HOT inline
#define BATCHTEX_UNROLL
#define BATCHTEX_FLATTEN
#else
#define BATCHTEX_HOT inline __attribute__((always_inline))
#define BATCHTEX_UNROLL _Pragma("GCC unroll 16")
#define BATCHTEX_FLATTEN __attribute__((flatten))
#endif

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

using Arch = BATCHTEX_ARCH;
using F = xsimd::batch<float, Arch>;
using I = xsimd::batch<int32_t, Arch>;
using M = xsimd::batch_bool<float, Arch>;
constexpr int W = int(F::size);

inline F bits_to_float(const I& i) {
    return xsimd::bitwise_cast<F>(i);
}

/// x * y + z, fused where the ISA has FMA (xsimd 8.1 computes it unfused on AVX-512).
template <class A>
BATCHTEX_HOT xsimd::batch<float, A> fmadd(const xsimd::batch<float, A>& x,
                                          const xsimd::batch<float, A>& y,
                                          const xsimd::batch<float, A>& z) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        return _mm512_fmadd_ps(x, y, z);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        return _mm256_fmadd_ps(x, y, z);
    } else {
        return x * y + z;
    }
}

/// -x by flipping the sign bit, as IEEE negation does: xsimd 8.1 computes unary minus as
/// 0 - x on AVX-512, which leaves +0 at +0 (atan2's quadrant, copy_sign and 1/x then differ
/// from the other ISAs and the reference). Use it wherever the sign of a zero is read.
template <class A>
BATCHTEX_HOT xsimd::batch<float, A> negate(const xsimd::batch<float, A>& x) {
    using Int = xsimd::batch<int32_t, A>;
    return xsimd::bitwise_cast<xsimd::batch<float, A>>(xsimd::bitwise_cast<Int>(x) ^
                                                       Int(int32_t(0x80000000u)));
}

/// Prefetches values [at, at + count) of each of the n arrays (null ones skipped), a cache
/// line at a time.
BATCHTEX_HOT void prefetch_lines(const float* const* in, int n, size_t at, size_t count) {
    for (int k = 0; k < n; ++k)
        if (in[k])
            for (size_t j = 0; j < count; j += 64 / sizeof(float))
                __builtin_prefetch(in[k] + at + j);
}

/// Values ahead of a block that prefetch_inputs touches (16 cache lines of floats).
constexpr size_t kInputAhead = 16 * 64 / sizeof(float);

/// Prefetches values [i + kInputAhead, + lanes) of each of the n request arrays (null ones
/// skipped) where they lie before end. The arrays stream in, but one block's chain of
/// footprint, level and taps fills the core's window, so without it each block began with
/// a miss on every input (random requests on 2048^2, AVX-512 on Zen 5: bilinear 0.64x,
/// bicubic 0.74x, trilinear 0.71x the time).
BATCHTEX_HOT void prefetch_inputs(const float* const* in, int n, size_t i, size_t lanes,
                                  size_t end) {
    if (i + kInputAhead + lanes > end) return;
    prefetch_lines(in, n, i + kInputAhead, lanes);
}

/// The largest lane of v (finite lanes: which NaN lane wins is left to the ISA's max), by
/// halving in registers: a store and a scalar loop cost a kernel's loop bound about 20
/// instructions.
template <class A>
BATCHTEX_HOT float hmax(const xsimd::batch<float, A>& v) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        return _mm512_reduce_max_ps(v);
    } else if constexpr (std::is_base_of<xsimd::avx, A>::value) {
        const __m256 x = v;
        __m128 m = _mm_max_ps(_mm256_castps256_ps128(x), _mm256_extractf128_ps(x, 1));
        m = _mm_max_ps(m, _mm_movehl_ps(m, m));
        return _mm_cvtss_f32(_mm_max_ss(m, _mm_shuffle_ps(m, m, 1)));
    } else if constexpr (std::is_base_of<xsimd::sse2, A>::value) {
        __m128 m = v;
        m = _mm_max_ps(m, _mm_movehl_ps(m, m));
        return _mm_cvtss_f32(_mm_max_ss(m, _mm_shuffle_ps(m, m, 1)));
    } else {
        alignas(64) float x[xsimd::batch<float, A>::size];
        v.store_aligned(x);
        float m = x[0];
        for (size_t k = 1; k < xsimd::batch<float, A>::size; ++k) m = x[k] > m ? x[k] : m;
        return m;
    }
}

/// The lanes of off (non-negative) as scalars, two per 64-bit extract: GCC's own lane by
/// lane extraction takes about twice the vector shuffles, which compete with the
/// arithmetic for the vector ports (the halves split on the scalar ones).
template <class A, size_t N>
BATCHTEX_HOT void lane_offsets(const xsimd::batch<int32_t, A>& off, size_t (&o)[N]) {
    static_assert(N == xsimd::batch<int32_t, A>::size, "one per lane");
    __m128i q[N / 4];
    if constexpr (N == 16) {
        const __m512i v = off;
        q[0] = _mm512_castsi512_si128(v);
        q[1] = _mm512_extracti32x4_epi32(v, 1);
        q[2] = _mm512_extracti32x4_epi32(v, 2);
        q[3] = _mm512_extracti32x4_epi32(v, 3);
    } else if constexpr (N == 8) {
        const __m256i v = off;
        q[0] = _mm256_castsi256_si128(v);
        q[1] = _mm256_extracti128_si256(v, 1);
    } else {
        q[0] = off;
    }
    BATCHTEX_UNROLL for (size_t k = 0; k < N / 4; ++k) {
        const uint64_t lo = uint64_t(_mm_cvtsi128_si64(q[k])),
                       hi = uint64_t(_mm_extract_epi64(q[k], 1));
        o[4 * k] = size_t(uint32_t(lo));
        o[4 * k + 1] = size_t(lo >> 32);
        o[4 * k + 2] = size_t(uint32_t(hi));
        o[4 * k + 3] = size_t(hi >> 32);
    }
}

/// Where fetch4 and fetch_pair4 read a lane's texel: the 4 values at value offset o as
/// floats (load4), the 8 values of two adjacent RGBA texels (load8: AVX2 and AVX-512), two
/// texels at once (load4x2: lo in the low half); and what is still to be done per channel
/// once the values are transposed (finish). Float texels are read as they are;
/// kernels/texel-inl.h has the other formats' sources.
struct FloatTexels {
    const float* data;
    BATCHTEX_HOT __m128 load4(size_t o) const { return _mm_loadu_ps(data + o); }
    template <class V = __m256>
    BATCHTEX_HOT V load8(size_t o) const {
        return _mm256_loadu_ps(data + o);
    }
    template <class V = __m256>
    BATCHTEX_HOT V load4x2(size_t lo, size_t hi) const {
        return _mm256_insertf128_ps(_mm256_castps128_ps256(load4(lo)), load4(hi), 1);
    }
    template <class B>
    BATCHTEX_HOT void finish(B (&)[4]) const {}
    static constexpr bool kHwGather = true;  ///< fetch4 may use hardware gathers
    /// Whether the source reads a lane's texels itself (words4 / words8 below, AVX2 and
    /// SSE4): formats whose channels come out of an integer word by shifts.
    static constexpr bool kWordTexels = false;
};

/// Texels of 4 values at src + off[lane] for every lane, transposed to channel batches
/// (c0 .. c3). Loads + transpose, or 4 hardware gathers (AVX2, AVX-512, float texels) when
/// asked.
// (Templates on the arch so that if constexpr discards the other ISAs' intrinsics.)
template <class A, class Src = FloatTexels>
BATCHTEX_HOT void fetch4(const Src& src, const xsimd::batch<int32_t, A>& off, bool hw_gather,
                         xsimd::batch<float, A>& c0, xsimd::batch<float, A>& c1,
                         xsimd::batch<float, A>& c2, xsimd::batch<float, A>& c3) {
    xsimd::batch<float, A> c[4];
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        if constexpr (Src::kHwGather) {
            if (hw_gather) {
                const float* data = src.data;
                const __m512i o = off;
                c0 = _mm512_i32gather_ps(o, data, 4);
                c1 = _mm512_i32gather_ps(_mm512_add_epi32(o, _mm512_set1_epi32(1)), data, 4);
                c2 = _mm512_i32gather_ps(_mm512_add_epi32(o, _mm512_set1_epi32(2)), data, 4);
                c3 = _mm512_i32gather_ps(_mm512_add_epi32(o, _mm512_set1_epi32(3)), data, 4);
                return;
            }
        }
        size_t o[16];
        lane_offsets(off, o);
        // z_j holds the texels of lanes j, j+4, j+8, j+12 in its four 128-bit blocks.
        __m512 z[4];
        BATCHTEX_UNROLL for (int j = 0; j < 4; ++j) {
            __m512 v = _mm512_castps128_ps512(src.load4(o[j]));
            v = _mm512_insertf32x4(v, src.load4(o[j + 4]), 1);
            v = _mm512_insertf32x4(v, src.load4(o[j + 8]), 2);
            z[j] = _mm512_insertf32x4(v, src.load4(o[j + 12]), 3);
        }
        // 4x4 transpose inside each block gives channels in lane order.
        const __m512 t0 = _mm512_unpacklo_ps(z[0], z[1]), t1 = _mm512_unpacklo_ps(z[2], z[3]);
        const __m512 t2 = _mm512_unpackhi_ps(z[0], z[1]), t3 = _mm512_unpackhi_ps(z[2], z[3]);
        c[0] = _mm512_shuffle_ps(t0, t1, 0x44);
        c[1] = _mm512_shuffle_ps(t0, t1, 0xEE);
        c[2] = _mm512_shuffle_ps(t2, t3, 0x44);
        c[3] = _mm512_shuffle_ps(t2, t3, 0xEE);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        if constexpr (Src::kHwGather) {
            if (hw_gather) {
                const float* data = src.data;
                const __m256i o = off;
                c0 = _mm256_i32gather_ps(data, o, 4);
                c1 = _mm256_i32gather_ps(data, _mm256_add_epi32(o, _mm256_set1_epi32(1)), 4);
                c2 = _mm256_i32gather_ps(data, _mm256_add_epi32(o, _mm256_set1_epi32(2)), 4);
                c3 = _mm256_i32gather_ps(data, _mm256_add_epi32(o, _mm256_set1_epi32(3)), 4);
                return;
            }
        }
        size_t o[8];
        lane_offsets(off, o);
        if constexpr (Src::kWordTexels) {
            src.words4(o, c);
            src.finish(c);
            c0 = c[0], c1 = c[1], c2 = c[2], c3 = c[3];
            return;
        }
        __m256 y[4];
        BATCHTEX_UNROLL for (int j = 0; j < 4; ++j) y[j] = src.load4x2(o[j], o[j + 4]);
        const __m256 t0 = _mm256_unpacklo_ps(y[0], y[1]), t1 = _mm256_unpacklo_ps(y[2], y[3]);
        const __m256 t2 = _mm256_unpackhi_ps(y[0], y[1]), t3 = _mm256_unpackhi_ps(y[2], y[3]);
        c[0] = _mm256_shuffle_ps(t0, t1, 0x44);
        c[1] = _mm256_shuffle_ps(t0, t1, 0xEE);
        c[2] = _mm256_shuffle_ps(t2, t3, 0x44);
        c[3] = _mm256_shuffle_ps(t2, t3, 0xEE);
    } else {
        (void)hw_gather;  // no hardware gather before AVX2
        alignas(16) int32_t o[4];
        off.store_aligned(o);
        if constexpr (Src::kWordTexels) {
            const size_t so[4] = {size_t(o[0]), size_t(o[1]), size_t(o[2]), size_t(o[3])};
            src.words4(so, c);
            src.finish(c);
            c0 = c[0], c1 = c[1], c2 = c[2], c3 = c[3];
            return;
        }
        __m128 r0 = src.load4(size_t(o[0])), r1 = src.load4(size_t(o[1]));
        __m128 r2 = src.load4(size_t(o[2])), r3 = src.load4(size_t(o[3]));
        _MM_TRANSPOSE4_PS(r0, r1, r2, r3);
        c[0] = r0, c[1] = r1, c[2] = r2, c[3] = r3;
    }
    src.finish(c);
    c0 = c[0], c1 = c[1], c2 = c[2], c3 = c[3];
}

/// fetch4 of float texels at data + off[lane].
template <class A>
BATCHTEX_HOT void fetch4(const float* data, const xsimd::batch<int32_t, A>& off, bool hw_gather,
                         xsimd::batch<float, A>& c0, xsimd::batch<float, A>& c1,
                         xsimd::batch<float, A>& c2, xsimd::batch<float, A>& c3) {
    fetch4(FloatTexels{data}, off, hw_gather, c0, c1, c2, c3);
}

/// Whether this ISA has the paired fetch below (two adjacent RGBA texels per lane with one
/// 256-bit load each).
constexpr bool kPairFetch =
    std::is_base_of<xsimd::avx512f, Arch>::value || std::is_base_of<xsimd::avx2, Arch>::value;

/// The "pair layout" of two lane batches a, b (the layout fetch_pair4 produces):
///   AVX-512: lc = [a0-3, b0-3, a8-11, b8-11], ld = [a4-7, b4-7, a12-15, b12-15]
///   AVX2:    lc = [a0-3, b0-3],               ld = [a4-7, b4-7]
/// Applied to two pair-layout accumulators (lc, ld) it gives back lane order: lc holds the
/// first texels' part and ld the second texels' part of every lane.
template <class A>
BATCHTEX_HOT void pair_layout(const xsimd::batch<float, A>& a, const xsimd::batch<float, A>& b,
                              xsimd::batch<float, A>& lc, xsimd::batch<float, A>& ld) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        const __m512i ic =
            _mm512_setr_epi32(0, 1, 2, 3, 16, 17, 18, 19, 8, 9, 10, 11, 24, 25, 26, 27);
        const __m512i id =
            _mm512_setr_epi32(4, 5, 6, 7, 20, 21, 22, 23, 12, 13, 14, 15, 28, 29, 30, 31);
        lc = _mm512_permutex2var_ps(a, ic, b);
        ld = _mm512_permutex2var_ps(a, id, b);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        lc = _mm256_permute2f128_ps(a, b, 0x20);
        ld = _mm256_permute2f128_ps(a, b, 0x31);
    } else {
        lc = a, ld = b;
    }
}

/// The texel pairs at src + off[lane] (texel x and x + 1 of one row: 8 values), in pair
/// layout: channel c of the first texels with the second texels' in c[] and d[] as
/// pair_layout(first_c, second_c) would place them. One 256-bit load per lane (of float
/// texels; one load of the 8 values, converted, of the other formats).
template <class A, class Src = FloatTexels>
BATCHTEX_HOT void fetch_pair4(const Src& src, const xsimd::batch<int32_t, A>& off,
                              xsimd::batch<float, A> c[4], xsimd::batch<float, A> d[4]) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        size_t o[16];
        lane_offsets(off, o);
        // z[j] = [pair of lane j | pair of lane j + 8], z[j + 4] likewise for lanes j + 4, j + 12.
        __m512 z[8];
        BATCHTEX_UNROLL for (int j = 0; j < 4; ++j) {
            z[j] =
                _mm512_insertf32x8(_mm512_castps256_ps512(src.load8(o[j])), src.load8(o[j + 8]), 1);
            z[j + 4] = _mm512_insertf32x8(_mm512_castps256_ps512(src.load8(o[j + 4])),
                                          src.load8(o[j + 12]), 1);
        }
        BATCHTEX_UNROLL for (int h = 0; h < 2; ++h) {
            const __m512* y = z + 4 * h;
            const __m512 t0 = _mm512_unpacklo_ps(y[0], y[1]), t1 = _mm512_unpacklo_ps(y[2], y[3]);
            const __m512 t2 = _mm512_unpackhi_ps(y[0], y[1]), t3 = _mm512_unpackhi_ps(y[2], y[3]);
            xsimd::batch<float, A>* r = h == 0 ? c : d;
            r[0] = _mm512_shuffle_ps(t0, t1, 0x44);
            r[1] = _mm512_shuffle_ps(t0, t1, 0xEE);
            r[2] = _mm512_shuffle_ps(t2, t3, 0x44);
            r[3] = _mm512_shuffle_ps(t2, t3, 0xEE);
        }
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        size_t o[8];
        lane_offsets(off, o);
        if constexpr (Src::kWordTexels) {
            xsimd::batch<float, A> cc[4], dd[4];
            src.words8(o, cc, dd);
            src.finish(cc);
            src.finish(dd);
            BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) c[k] = cc[k], d[k] = dd[k];
            return;
        }
        __m256 y[8];
        BATCHTEX_UNROLL for (int j = 0; j < 8; ++j) y[j] = src.load8(o[j]);
        BATCHTEX_UNROLL for (int h = 0; h < 2; ++h) {
            const __m256* q = y + 4 * h;
            const __m256 t0 = _mm256_unpacklo_ps(q[0], q[1]), t1 = _mm256_unpacklo_ps(q[2], q[3]);
            const __m256 t2 = _mm256_unpackhi_ps(q[0], q[1]), t3 = _mm256_unpackhi_ps(q[2], q[3]);
            xsimd::batch<float, A>* r = h == 0 ? c : d;
            r[0] = _mm256_shuffle_ps(t0, t1, 0x44);
            r[1] = _mm256_shuffle_ps(t0, t1, 0xEE);
            r[2] = _mm256_shuffle_ps(t2, t3, 0x44);
            r[3] = _mm256_shuffle_ps(t2, t3, 0xEE);
        }
    } else {
        fetch4(src, off, false, c[0], c[1], c[2], c[3]);
        fetch4(src, off + 4, false, d[0], d[1], d[2], d[3]);
        return;
    }
    xsimd::batch<float, A> cc[4] = {c[0], c[1], c[2], c[3]}, dd[4] = {d[0], d[1], d[2], d[3]};
    src.finish(cc);
    src.finish(dd);
    BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) c[k] = cc[k], d[k] = dd[k];
}

/// fetch_pair4 of float texels at data + off[lane].
template <class A>
BATCHTEX_HOT void fetch_pair4(const float* data, const xsimd::batch<int32_t, A>& off,
                              xsimd::batch<float, A> c[4], xsimd::batch<float, A> d[4]) {
    fetch_pair4(FloatTexels{data}, off, c, d);
}

/// e^x for x <= ~1 (EWA's weights): Cody-Waite reduction by ln 2 and a degree-6 Taylor
/// polynomial on |r| <= ln2 / 2, relative error < 2e-7 (xsimd::exp is exact to an ulp but
/// several times slower). x is raised to -87 so 2^n stays normal; e^-87 is far below the
/// weights' cut.
BATCHTEX_HOT F exp_fast(const F& x0) {
    const F x = xsimd::max(x0, F(-87.0f));
    const F n = xsimd::nearbyint(x * F(1.44269504f));
    F r = fmadd(n, F(-0.693359375f), x);
    r = fmadd(n, F(2.12194440e-4f), r);
    F p(1.0f / 720.0f);
    p = fmadd(p, r, F(1.0f / 120.0f));
    p = fmadd(p, r, F(1.0f / 24.0f));
    p = fmadd(p, r, F(1.0f / 6.0f));
    p = fmadd(p, r, F(0.5f));
    p = fmadd(p, r, F(1.0f));
    p = fmadd(p, r, F(1.0f));
    return p * bits_to_float((xsimd::to_int(n) + I(127)) << 23);
}

/// table[idx[lane]] for a table of kMaxLevels int32 (idx in range).
template <class A>
BATCHTEX_HOT xsimd::batch<int32_t, A> lookup(const int32_t* table,
                                             const xsimd::batch<int32_t, A>& idx) {
    if constexpr (std::is_base_of<xsimd::avx512f, A>::value) {
        const __m512i lo = _mm512_loadu_si512(table), hi = _mm512_loadu_si512(table + 16);
        return _mm512_permutex2var_epi32(lo, idx, hi);
    } else if constexpr (std::is_base_of<xsimd::avx2, A>::value) {
        const __m256i ix = idx;
        __m256i r = _mm256_permutevar8x32_epi32(_mm256_loadu_si256((const __m256i*)table), ix);
        BATCHTEX_UNROLL for (int k = 1; k < 4; ++k) {
            const __m256i part = _mm256_permutevar8x32_epi32(
                _mm256_loadu_si256((const __m256i*)(table + 8 * k)), ix);
            const __m256i in_part =
                _mm256_cmpeq_epi32(_mm256_srli_epi32(ix, 3), _mm256_set1_epi32(k));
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
BATCHTEX_HOT F exp2_neg(const I& level) {
    return bits_to_float((I(127) - level) << 23);
}

/// A level's real size along one axis: max(1, floor(size0 / 2^level)), exact.
BATCHTEX_HOT F level_size(float size0, const I& level) {
    return xsimd::max(xsimd::floor(F(size0) * exp2_neg(level)), F(1.0f));
}

using MI = xsimd::batch_bool<int32_t, Arch>;

/// Integer texel index i wrapped into [0, n) (n per lane) for the near range that
/// point, bilinear and bicubic indices have after coordinate reduction: exactly
/// reference::wrap_index for periodic and mirror i in [-2n, 3n) (two conditional
/// add/sub steps of the period), and for any i under clamp and black. `inside` as in
/// wrap_index.
BATCHTEX_HOT I wrap_near(const I& i, const I& n, Wrap w, MI& inside) {
    const I zero(0);
    auto periodic = [&](const I& p) {
        I r = i;
        BATCHTEX_UNROLL for (int k = 0; k < 2; ++k) {
            r = xsimd::select(r >= p, r - p, r);
            r = xsimd::select(r < zero, r + p, r);
        }
        return r;
    };
    switch (w) {
        case Wrap::Periodic:
            return periodic(n);
        case Wrap::Mirror: {
            const I n2 = n + n;
            const I m = periodic(n2);
            return xsimd::select(m < n, m, n2 - I(1) - m);
        }
        case Wrap::Black:
            inside = inside & (i >= zero) & (i < n);
            [[fallthrough]];
        case Wrap::Clamp:
            return xsimd::min(xsimd::max(i, zero), n - I(1));
    }
    return i;
}

/// Integer-valued texel index i wrapped into [0, n) (n per lane), as float; `inside` is
/// cleared where black wrap puts it outside (the index is then clamped, so a load stays
/// in bounds). Exact for |i| < 2^22 (reduced coordinates keep them far below).
BATCHTEX_HOT F wrap_index(const F& i, const F& n, Wrap w, M& inside) {
    switch (w) {
        case Wrap::Periodic:
            return i - n * xsimd::floor(i / n);
        case Wrap::Mirror: {
            const F n2 = n + n;
            const F m = i - n2 * xsimd::floor(i / n2);
            return xsimd::select(m < n, m, n2 - F(1.0f) - m);
        }
        case Wrap::Black:
            inside = inside & (i >= F(0.0f)) & (i < n);
            [[fallthrough]];
        case Wrap::Clamp:
            return xsimd::min(xsimd::max(i, F(0.0f)), n - F(1.0f));
    }
    return i;
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
