// Morton order on a 64 x 64 grid of a texture: the position keys of the planner's locality
// sort and of the whole-batch order.
#pragma once

#include <cmath>
#include <cstdint>

namespace batchtex::plan {

/// The low 6 bits of x spread to the even bits.
inline uint32_t spread6(uint32_t x) {
    x &= 0x3f;
    x = (x | (x << 4)) & 0x30f;
    x = (x | (x << 2)) & 0x1333;
    return (x | (x << 1)) & 0x1555;
}

/// The cell 0..63 of coordinate v within its repeat; NaN and +-Inf give 0. Branch-free:
/// random batches, the ones sorted, make every branch here a coin flip.
inline uint32_t cell64(float v) {
    const float x = (v - std::floor(v)) * 64.0f;  // x is NaN for NaN and +-Inf
    return x >= 0.0f && x < 64.0f ? uint32_t(int32_t(x)) : 0u;
}

/// The Morton index of (s, t)'s cell: 12 bits.
inline uint32_t morton_cell(float s, float t) {
    return spread6(cell64(s)) | spread6(cell64(t)) << 1;
}

}  // namespace batchtex::plan
