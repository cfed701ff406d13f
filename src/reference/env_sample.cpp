// Scalar reference of environment-map sampling (see env_sample.h).
#include "reference/env_sample.h"

#include <algorithm>
#include <cmath>

#include "batchtex/direction.h"
#include "batchtex/env_sampling.h"

namespace batchtex::reference {

using detail::EnvTables;

uint32_t env_pick_alias(const EnvTables& t, uint32_t u0, uint32_t u1) noexcept {
    const AliasSplit a = alias_split(u0, u1, t.n);
    const uint32_t* e = t.alias + size_t(a.index) * EnvTables::kAliasStride;
    return a.coin < e[0] ? a.index : e[1];
}

namespace {
// The first bin b in [0, bins) whose upper edge cdf[b + 1] exceeds u (cdf[bins] == 1 > u).
uint32_t find_bin(const double* cdf, uint32_t bins, double u) noexcept {
    const double* it = std::upper_bound(cdf + 1, cdf + bins + 1, u);
    return uint32_t(std::min<ptrdiff_t>(it - (cdf + 1), bins - 1));
}
}  // namespace

uint32_t env_pick_cdf(const EnvTables& t, uint32_t u0, uint32_t u1) noexcept {
    const uint32_t row = find_bin(t.row_cdf, t.height, u0 * 0x1.0p-32);
    const uint32_t col = find_bin(t.col_cdf + size_t(row) * (t.width + 1), t.width, u1 * 0x1.0p-32);
    return row * t.width + col;
}

namespace {

// Solid angle of the face rectangle [x0, x] x [y0, y1] at distance 1 (signed areas of
// the corners under atan2(x y, sqrt(1 + x^2 + y^2))).
double corner(double x, double y) {
    return std::atan2(x * y, std::sqrt(1 + x * x + y * y));
}

}  // namespace

double cube_marginal_inverse(uint32_t n, int i, int j, double su) noexcept {
    const double a0 = 2.0 * i / n - 1, a1 = 2.0 * (i + 1) / n - 1;
    const double b0 = 2.0 * j / n - 1, b1 = 2.0 * (j + 1) / n - 1;
    // a from the marginal cdf F(a) = solid angle of [a0, a] x [b0, b1], by Newton from
    // the area-uniform guess (the density varies little over a texel). F' is the
    // marginal density m(a) = (h(b1) - h(b0)) / (1 + a^2), h(b) = b / sqrt(1 + a^2 + b^2).
    const double base = corner(a0, b1) - corner(a0, b0);
    const double target = su * (corner(a1, b1) - corner(a1, b0) - base);
    double a = a0 + su * (a1 - a0);
    for (int it = 0; it < 8; ++it) {
        const double c = 1 + a * a;
        const double f = corner(a, b1) - corner(a, b0) - base - target;
        const double m = (b1 / std::sqrt(c + b1 * b1) - b0 / std::sqrt(c + b0 * b0)) / c;
        const double next = std::clamp(a - f / m, a0, a1);
        if (next == a) break;
        a = next;
    }
    return a;
}

double cube_conditional_inverse(uint32_t n, int j, double a, double sv) noexcept {
    const double b0 = 2.0 * j / n - 1, b1 = 2.0 * (j + 1) / n - 1;
    const double c = 1 + a * a;
    const double h0 = b0 / std::sqrt(c + b0 * b0), h1 = b1 / std::sqrt(c + b1 * b1);
    const double h = h0 + sv * (h1 - h0);
    return std::clamp(h * std::sqrt(c) / std::sqrt(1 - h * h), b0, b1);
}

namespace {

void cube_texel_direction(const EnvTables& t, uint32_t k, double su, double sv, double d[3]) {
    const uint32_t n = t.width, row = k / n;
    const int face = int(row / n), j = int(row % n), i = int(k % n);
    const double a = cube_marginal_inverse(n, i, j, su);
    const double b = cube_conditional_inverse(n, j, a, sv);
    cube_to_direction(face, 0.5 * (a + 1), 0.5 * (b + 1), d);
    const double inv = 1 / std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    for (int q = 0; q < 3; ++q) d[q] *= inv;
}

void latlong_pixel_direction(const EnvTables& t, uint32_t k, double su, double sv, double d[3]) {
    const uint32_t row = k / t.width, col = k % t.width;
    const double phi = t.dphi * (col + su);
    const double half0 = 0.5 * kPi * row / t.height, half1 = 0.5 * kPi * (row + 1) / t.height;
    // e = 1 - |cos theta| measured from the nearer pole (1 - cos = 2 sin^2(theta / 2)):
    // linear in sv for uniform solid angle, and exact near the poles.
    const bool north = 2 * row + 1 <= t.height;
    double e0, e1;
    if (north) {
        e0 = 2 * std::sin(half0) * std::sin(half0), e1 = 2 * std::sin(half1) * std::sin(half1);
    } else {
        e0 = 2 * std::cos(half0) * std::cos(half0), e1 = 2 * std::cos(half1) * std::cos(half1);
    }
    // From the row's pole-side edge (a sum of non-negative terms, as the kernels do it).
    const double e = north ? e0 + (e1 - e0) * sv : e1 + (e0 - e1) * (1 - sv);
    const double cos_t = north ? 1 - e : e - 1;
    const double sin_t = std::sqrt(std::max(0.0, e * (2 - e)));
    d[0] = sin_t * std::sin(phi);
    d[1] = cos_t;
    d[2] = -sin_t * std::cos(phi);
}

}  // namespace

void env_pixel_direction(const EnvTables& t, uint32_t k, double su, double sv,
                         double d[3]) noexcept {
    if (t.cube)
        cube_texel_direction(t, k, su, sv, d);
    else
        latlong_pixel_direction(t, k, su, sv, d);
}

uint32_t env_pixel_of(const EnvTables& t, float x, float y, float z) noexcept {
    double s, tt;
    uint32_t row, col;
    if (t.cube) {
        const uint32_t n = t.width;
        const int face = direction_to_cube<double>(x, y, z, s, tt);
        col = uint32_t(std::clamp(int(s * n), 0, int(n) - 1));
        row = uint32_t(face) * n + uint32_t(std::clamp(int(tt * n), 0, int(n) - 1));
    } else {
        direction_to_latlong<double>(x, y, z, s, tt);
        col = std::min(uint32_t(s * t.width), t.width - 1);
        row = std::min(uint32_t(tt * t.height), t.height - 1);
    }
    return row * t.width + col;
}

float env_pdf(const EnvTables& t, float x, float y, float z) noexcept {
    if (!valid_direction(x, y, z)) return 0.0f;
    return t.pdf[env_pixel_of(t, x, y, z)];
}

EnvSampleOne env_sample(const EnvTables& t, bool cdf, uint32_t u0, uint32_t u1, uint32_t u2,
                        uint32_t u3) noexcept {
    EnvSampleOne r;
    const uint32_t k = cdf ? env_pick_cdf(t, u0, u1) : env_pick_alias(t, u0, u1);
    // The point, inside the guard band (env_tables.h; in float, as the kernels do it).
    const float su = std::min(std::max(word_to_unit(u2), t.lo_u), t.hi_u);
    const float sv = std::min(std::max(word_to_unit(u3), t.lo_v), t.hi_v);
    double d[3];
    env_pixel_direction(t, k, su, sv, d);
    for (int q = 0; q < 3; ++q) r.d[q] = float(d[q]);
    if (env_pixel_of(t, r.d[0], r.d[1], r.d[2]) != k) {
        // Rounded across the pixel's edge (only a cube map's point can: lat-long points keep
        // the guard band): the centre. Not a measure-zero change: the points within float
        // rounding of the edges move there (measured with random words: 2 samples in 4e5 at
        // 256 texels a face, 7 at 1024; the band grows with the face), so the pixel, its
        // probability and the pdf are unchanged, but inside the pixel that share of its
        // samples sits at the centre instead of spread along the edges.
        env_pixel_direction(t, k, 0.5, 0.5, d);
        for (int q = 0; q < 3; ++q) r.d[q] = float(d[q]);
    }
    r.pixel = k;
    r.pdf = t.pdf[k];
    const float* rad = t.radiance + size_t(k) * t.rad_channels;
    for (int c = 0; c < 3; ++c) r.rgb[c] = rad[t.rad_channels == 3 ? c : 0];
    return r;
}

}  // namespace batchtex::reference
