// Scalar reference of environment-map sampling and pdf (plain, in double where it
// matters): the oracle the kernels are tested against, and the Scalar code path.
#pragma once

#include <cstdint>

#include "base/env_tables.h"

namespace batchtex::reference {

/// Alias method pick: index and coin from alias_split (env_sampling.h), the index kept
/// when coin < threshold, else its alias.
uint32_t env_pick_alias(const detail::EnvTables& t, uint32_t u0, uint32_t u1) noexcept;
/// CDF method pick: the row from u0 on the marginal, the column from u1 on that row's
/// conditional (binary search for the first bin whose upper cdf exceeds u).
uint32_t env_pick_cdf(const detail::EnvTables& t, uint32_t u0, uint32_t u1) noexcept;
/// The point (su, sv) in [0, 1]^2 of pixel k, uniform in solid angle over the pixel.
void env_pixel_direction(const detail::EnvTables& t, uint32_t k, double su, double sv,
                         double d[3]) noexcept;
/// Cube texel (i, j) of an n x n face: the face-plane coordinate a in [2i/n - 1,
/// 2(i+1)/n - 1] where the texel's marginal solid-angle cdf across it reaches su (the first
/// half of the texel warp env_pixel_direction uses; Newton in double).
double cube_marginal_inverse(uint32_t n, int i, int j, double su) noexcept;
/// The second half: the coordinate b in row j's [2j/n - 1, 2(j+1)/n - 1] where the
/// conditional solid-angle cdf down the texel at a reaches sv (closed form: the cdf is
/// linear in h(b) = b / sqrt(1 + a^2 + b^2)).
double cube_conditional_inverse(uint32_t n, int j, double a, double sv) noexcept;
/// The pixel of a valid direction (direction.h, in double).
uint32_t env_pixel_of(const detail::EnvTables& t, float x, float y, float z) noexcept;
/// pdf at a direction: 0 for an invalid one.
float env_pdf(const detail::EnvTables& t, float x, float y, float z) noexcept;

struct EnvSampleOne {
    float d[3];
    float pdf;
    float rgb[3];
    uint32_t pixel;
};
/// One whole sample: pick, point in the pixel, and the lookup check: a point whose
/// float direction rounds into another pixel is replaced by the pixel's centre, so the
/// returned pixel is always the one picked and pdf(d) == the returned pdf.
EnvSampleOne env_sample(const detail::EnvTables& t, bool cdf, uint32_t u0, uint32_t u1, uint32_t u2,
                        uint32_t u3) noexcept;

/// A 32-bit word as a uniform float in [0, 1): its top 24 bits (exact).
inline float word_to_unit(uint32_t u) noexcept {
    return float(u >> 8) * 0x1.0p-24f;
}

}  // namespace batchtex::reference
