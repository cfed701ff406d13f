// Colour and texel-format conversions: the sRGB curve, binary16, normalised integers.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <string>

#include "batchtex/image.h"

namespace batchtex {

float srgb_to_linear(float v) noexcept {
    return v <= 0.04045f ? v / 12.92f : std::pow((v + 0.055f) / 1.055f, 2.4f);
}

float linear_to_srgb(float v) noexcept {
    return v <= 0.0031308f ? v * 12.92f : 1.055f * std::pow(v, 1.0f / 2.4f) - 0.055f;
}

const char* texel_format_name(TexelFormat f) noexcept {
    switch (f) {
        case TexelFormat::Float:
            return "float";
        case TexelFormat::Half:
            return "half";
        case TexelFormat::UInt16:
            return "uint16";
        case TexelFormat::UInt8:
            return "uint8";
    }
    return "?";
}

TexelFormat parse_texel_format(std::string_view name) {
    for (TexelFormat f : kAllTexelFormats)
        if (name == texel_format_name(f)) return f;
    throw Error("unknown texel format '" + std::string(name) +
                "' (expected float, half, uint16 or uint8)");
}

float half_to_float(uint16_t h) noexcept {
    const uint32_t sign = uint32_t(h & 0x8000u) << 16;
    const uint32_t exp = (h >> 10) & 0x1Fu, mant = h & 0x3FFu;
    float mag;
    if (exp == 0) {
        mag = std::ldexp(float(mant), -24);  // zero and subnormals, exact
    } else if (exp == 31) {
        const uint32_t bits = 0x7F800000u | (mant << 13);  // infinity, NaN with its payload
        std::memcpy(&mag, &bits, 4);
    } else {
        const uint32_t bits = ((exp + 112) << 23) | (mant << 13);
        std::memcpy(&mag, &bits, 4);
    }
    uint32_t bits;
    std::memcpy(&bits, &mag, 4);
    bits |= sign;
    float r;
    std::memcpy(&r, &bits, 4);
    return r;
}

uint16_t float_to_half(float f) noexcept {
    uint32_t x;
    std::memcpy(&x, &f, 4);
    const uint16_t sign = uint16_t((x >> 16) & 0x8000u);
    x &= 0x7FFFFFFFu;
    if (x > 0x7F800000u) return uint16_t(sign | 0x7E00u | ((x >> 13) & 0x3FFu));  // NaN
    if (x >= 0x477FF000u) return uint16_t(sign | 0x7C00u);  // rounds past 65504: infinity
    if (x < 0x38800000u) {
        // Below the smallest normal half (2^-14): a multiple of 2^-24, rounded to nearest
        // even by the float addition of 0.5 (exact arithmetic otherwise).
        float a;
        std::memcpy(&a, &x, 4);
        const float q = std::nearbyint(a * 16777216.0f);  // 2^24, exact scaling
        return uint16_t(sign | uint16_t(q));
    }
    // Normal: drop 13 mantissa bits, round to nearest even (a carry into the exponent is
    // the right result).
    const uint32_t rounded = x + 0xFFFu + ((x >> 13) & 1u);
    return uint16_t(sign | uint16_t((rounded - 0x38000000u) >> 13));
}

const float* srgb8_to_linear_table() noexcept {
    static const std::array<float, 256> table = [] {
        std::array<float, 256> t{};
        for (int v = 0; v < 256; ++v) t[v] = srgb_to_linear(float(v) * (1.0f / 255.0f));
        return t;
    }();
    return table.data();
}

uint8_t float_to_unorm8(float v) noexcept {
    if (!(v > 0.0f)) return 0;
    if (v >= 1.0f) return 255;
    return uint8_t(std::lround(v * 255.0f));
}

uint16_t float_to_unorm16(float v) noexcept {
    if (!(v > 0.0f)) return 0;
    if (v >= 1.0f) return 65535;
    return uint16_t(std::lround(v * 65535.0f));
}

uint8_t linear_to_srgb8(float v) noexcept {
    return float_to_unorm8(linear_to_srgb(std::max(v, 0.0f)));
}

}  // namespace batchtex
