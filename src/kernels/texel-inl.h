// Texel fetch in each storage format (MipPyramid::format()): the values are converted to
// linear float in registers as they are loaded, then transposed like float texels
// (simd-inl.h's fetch4 and fetch_pair4), and the per-channel scale or sRGB decode is applied
// to the channel batches. A TU compiles the filters for one format: BATCHTEX_TEXEL_FORMAT
// (a TexelFormat enumerator, Float by default) before including filters-inl.h; see
// kernels_isa.cpp and kernels_<format>_isa.cpp.
#pragma once

#include "batchtex/image.h"

#include "kernels/kernel_args.h"
#include "kernels/simd-inl.h"

#ifndef BATCHTEX_TEXEL_FORMAT
#define BATCHTEX_TEXEL_FORMAT Float
#endif

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

/// The storage format this TU's filters read.
constexpr TexelFormat kTexelFormat = TexelFormat::BATCHTEX_TEXEL_FORMAT;

/// Whether the ISA converts half with F16C (the AVX2 and AVX-512 CPU checks include it).
constexpr bool kF16c =
    std::is_base_of<xsimd::avx512f, Arch>::value || std::is_base_of<xsimd::avx2, Arch>::value;

BATCHTEX_HOT __m128i load64(const uint8_t* p) {
    return _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
}
BATCHTEX_HOT __m128i load32(const uint8_t* p) {
    int32_t v;
    __builtin_memcpy(&v, p, 4);
    return _mm_cvtsi32_si128(v);
}

/// binary16 bits (one per 32-bit lane, upper half zero) to float with integer operations,
/// exact (for the ISAs without F16C): the magnitude shifted into float position and scaled
/// by 2^112 (subnormals included, exact), infinity and NaN given float's all-ones exponent.
BATCHTEX_HOT __m128 half_bits_to_float(__m128i h) {
    const __m128i em = _mm_and_si128(h, _mm_set1_epi32(0x7FFF));
    const __m128i sign = _mm_slli_epi32(_mm_and_si128(h, _mm_set1_epi32(0x8000)), 16);
    const __m128i shifted = _mm_slli_epi32(em, 13);
    __m128 mag =
        _mm_mul_ps(_mm_castsi128_ps(shifted), _mm_castsi128_ps(_mm_set1_epi32(0x77800000)));
    const __m128i special = _mm_cmpgt_epi32(em, _mm_set1_epi32(0x7BFF));
    const __m128 inf_nan = _mm_castsi128_ps(_mm_or_si128(shifted, _mm_set1_epi32(0x7F800000)));
    mag = _mm_blendv_ps(mag, inf_nan, _mm_castsi128_ps(special));
    return _mm_or_ps(mag, _mm_castsi128_ps(sign));
}

/// Half texels (binary16).
struct HalfTexels {
    const uint8_t* data;
    BATCHTEX_HOT __m128 load4(size_t o) const {
        const __m128i h = load64(data + 2 * o);
        if constexpr (kF16c) {
            return _mm_cvtph_ps(h);
        } else {
            return half_bits_to_float(_mm_cvtepu16_epi32(h));
        }
    }
    template <class V = __m256>
    BATCHTEX_HOT V load8(size_t o) const {
        return _mm256_cvtph_ps(_mm_loadu_si128(reinterpret_cast<const __m128i*>(data + 2 * o)));
    }
    template <class V = __m256>
    BATCHTEX_HOT V load4x2(size_t lo, size_t hi) const {
        return _mm256_cvtph_ps(_mm_unpacklo_epi64(load64(data + 2 * lo), load64(data + 2 * hi)));
    }
    template <class B>
    BATCHTEX_HOT void finish(B (&)[4]) const {}
    static constexpr bool kHwGather = false;
    static constexpr bool kWordTexels = false;
};

/// Normalised 16-bit texels: the codes as floats, scaled by 1/65535 once transposed.
struct UInt16Texels {
    const uint8_t* data;
    BATCHTEX_HOT __m128 load4(size_t o) const {
        return _mm_cvtepi32_ps(_mm_cvtepu16_epi32(load64(data + 2 * o)));
    }
    template <class V = __m256>
    BATCHTEX_HOT V load8(size_t o) const {
        return _mm256_cvtepi32_ps(
            _mm256_cvtepu16_epi32(_mm_loadu_si128(reinterpret_cast<const __m128i*>(data + 2 * o))));
    }
    template <class V = __m256>
    BATCHTEX_HOT V load4x2(size_t lo, size_t hi) const {
        return _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(
            _mm_unpacklo_epi64(load64(data + 2 * lo), load64(data + 2 * hi))));
    }
    template <class B>
    BATCHTEX_HOT void finish(B (&c)[4]) const {
        BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) c[k] = c[k] * B(1.0f / 65535.0f);
    }
    static constexpr bool kHwGather = false;
    static constexpr bool kWordTexels = false;
};

/// Normalised 8-bit texels: the codes as floats, then per channel either scaled by 1/255 or
/// (a channel in srgb_channels) looked up in the 256-entry sRGB decode table.
struct UInt8Texels {
    const uint8_t* data;
    const float* srgb_table;
    unsigned srgb_channels;
    BATCHTEX_HOT __m128 load4(size_t o) const {
        return _mm_cvtepi32_ps(_mm_cvtepu8_epi32(load32(data + o)));
    }
    template <class V = __m256>
    BATCHTEX_HOT V load8(size_t o) const {
        return _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(load64(data + o)));
    }
    template <class V = __m256>
    BATCHTEX_HOT V load4x2(size_t lo, size_t hi) const {
        return _mm256_cvtepi32_ps(
            _mm256_cvtepu8_epi32(_mm_unpacklo_epi32(load32(data + lo), load32(data + hi))));
    }
    template <class B>
    BATCHTEX_HOT B srgb_decode(const B& code) const {
        using IB = xsimd::batch<int32_t, typename B::arch_type>;
        const IB idx = xsimd::to_int(code);
        if constexpr (std::is_base_of<xsimd::avx512f, typename B::arch_type>::value) {
            return _mm512_i32gather_ps(idx, srgb_table, 4);
        } else if constexpr (std::is_base_of<xsimd::avx2, typename B::arch_type>::value) {
            return _mm256_i32gather_ps(srgb_table, idx, 4);
        } else {
            alignas(16) int32_t i[4];
            idx.store_aligned(i);
            return _mm_setr_ps(srgb_table[i[0]], srgb_table[i[1]], srgb_table[i[2]],
                               srgb_table[i[3]]);
        }
    }
    template <class B>
    BATCHTEX_HOT void finish(B (&c)[4]) const {
        BATCHTEX_UNROLL for (int k = 0; k < 4; ++k) c[k] =
            (srgb_channels >> k & 1u) ? srgb_decode(c[k]) : c[k] * B(1.0f / 255.0f);
    }
    static constexpr bool kHwGather = false;
    // An RGBA texel is one 32-bit word: the lanes' words in one register, each channel its
    // byte by a shift and a mask, converted once (the generic fetch converts per lane and
    // then transposes: about a third more vector operations).
    static constexpr bool kWordTexels = true;
    template <class B>
    BATCHTEX_HOT static void split_bytes(const xsimd::batch<int32_t, typename B::arch_type>& w,
                                         B (&c)[4]) {
        using IB = xsimd::batch<int32_t, typename B::arch_type>;
        const IB m(0xff);
        c[0] = xsimd::to_float(w & m);
        c[1] = xsimd::to_float((w >> 8) & m);
        c[2] = xsimd::to_float((w >> 16) & m);
        c[3] = xsimd::to_float((w >> 24) & m);
    }
    /// fetch4's texels of lanes at offsets o (AVX2: 8 lanes, SSE4: 4), channel batches.
    template <class B>
    BATCHTEX_HOT void words4(const size_t* o, B (&c)[4]) const {
        auto four = [&](const size_t* p) {
            return _mm_setr_epi32(int32_t(word32(p[0])), int32_t(word32(p[1])),
                                  int32_t(word32(p[2])), int32_t(word32(p[3])));
        };
        if constexpr (B::size == 8)
            split_bytes(_mm256_inserti128_si256(_mm256_castsi128_si256(four(o)), four(o + 4), 1),
                        c);
        else
            split_bytes(four(o), c);
    }
    /// fetch_pair4's texel pairs (texels x and x + 1: one 64-bit word) of 8 lanes (AVX2), in
    /// pair layout: c holds the first and second texels of lanes 0-3, d those of lanes 4-7.
    template <class B>
    BATCHTEX_HOT void words8(const size_t* o, B (&c)[4], B (&d)[4]) const {
        // Each 64-bit lane of q[h] is (first, second) of lane 4h + j; a permute makes it
        // [first of lanes 4h .. 4h+3 | second of those].
        const __m256i firsts_seconds = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
        BATCHTEX_UNROLL for (int h = 0; h < 2; ++h) {
            const size_t* p = o + 4 * h;
            const __m128i a = _mm_insert_epi64(load64(data + p[0]), int64_t(word64(p[1])), 1);
            const __m128i b = _mm_insert_epi64(load64(data + p[2]), int64_t(word64(p[3])), 1);
            const __m256i q = _mm256_inserti128_si256(_mm256_castsi128_si256(a), b, 1);
            split_bytes(_mm256_permutevar8x32_epi32(q, firsts_seconds), h == 0 ? c : d);
        }
    }
    BATCHTEX_HOT uint32_t word32(size_t o) const {
        uint32_t v;
        __builtin_memcpy(&v, data + o, 4);
        return v;
    }
    BATCHTEX_HOT uint64_t word64(size_t o) const {
        uint64_t v;
        __builtin_memcpy(&v, data + o, 8);
        return v;
    }
};

/// The source of this TU's format over a kernel's texture.
BATCHTEX_HOT auto texel_source(const KernelArgs& a) {
    const auto* bytes = static_cast<const uint8_t*>(a.data);
    if constexpr (kTexelFormat == TexelFormat::Float) {
        return FloatTexels{static_cast<const float*>(a.data)};
    } else if constexpr (kTexelFormat == TexelFormat::Half) {
        return HalfTexels{bytes};
    } else if constexpr (kTexelFormat == TexelFormat::UInt16) {
        return UInt16Texels{bytes};
    } else {
        return UInt8Texels{bytes, a.srgb_table, a.srgb_channels};
    }
}

/// fetch4 of the texture's texels at value offsets off (hardware gathers: float only).
BATCHTEX_HOT void fetch_texel4(const KernelArgs& a, const I& off, F t[4]) {
    fetch4(texel_source(a), off, a.hw_gather, t[0], t[1], t[2], t[3]);
}

/// fetch_pair4 of the texture's texels.
BATCHTEX_HOT void fetch_texel_pair4(const KernelArgs& a, const I& off, F c[4], F d[4]) {
    fetch_pair4(texel_source(a), off, c, d);
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
