// Footprint math: Jacobian in texels, level of detail, ellipse axes.
#include "batchtex/footprint.h"

#include <algorithm>
#include <cmath>

namespace batchtex {

namespace {
float sanitize_derivative(float d) noexcept {
    if (std::isnan(d)) return 0.0f;
    return std::clamp(d, -kMaxDerivative, kMaxDerivative);
}
}  // namespace

Jacobian texel_jacobian(float dsdx, float dtdx, float dsdy, float dtdy, int width,
                        int height) noexcept {
    const float w = float(width), h = float(height);
    return {sanitize_derivative(dsdx) * w, sanitize_derivative(dtdx) * h,
            sanitize_derivative(dsdy) * w, sanitize_derivative(dtdy) * h};
}

float footprint_size(const Jacobian& j, LevelNorm norm) noexcept {
    switch (norm) {
        case LevelNorm::MaxAbs:
            return std::max({std::abs(j.ux), std::abs(j.vx), std::abs(j.uy), std::abs(j.vy)});
        case LevelNorm::Rms: {
            // Squares in double: texel-space entries reach ~1e11 (kMaxDerivative * size).
            double ss = double(j.ux) * j.ux + double(j.vx) * j.vx + double(j.uy) * j.uy +
                        double(j.vy) * j.vy;
            return float(std::sqrt(0.5 * ss));
        }
        case LevelNorm::Det:
            return float(std::sqrt(std::abs(double(j.ux) * j.vy - double(j.uy) * j.vx)));
        case LevelNorm::Svd: return footprint_ellipse(j).major;
    }
    return 0.0f;
}

float level_of_detail(const Jacobian& j, LevelNorm norm, float bias) noexcept {
    return std::log2(std::max(footprint_size(j, norm), kMinFootprint)) + bias;
}

FootprintEllipse footprint_ellipse(const Jacobian& j) noexcept {
    // Eigen-decompose J J^T = [[a, b], [b, d]] (in double: entries can be ~1e22).
    const double ux = j.ux, vx = j.vx, uy = j.uy, vy = j.vy;
    const double a = ux * ux + uy * uy, b = ux * vx + uy * vy, d = vx * vx + vy * vy;
    const double mid = 0.5 * (a + d), half = 0.5 * (a - d);
    const double disc = std::hypot(half, b);
    const double l1 = mid + disc;
    FootprintEllipse e;
    if (!(l1 > 0)) return e;  // zero Jacobian
    const double major = std::sqrt(l1);
    // minor from |det| / major: exact where mid - disc would cancel.
    const double minor = std::abs(ux * vy - uy * vx) / major;
    e.major = float(major);
    e.minor = float(std::min(minor, major));
    // Eigenvector of l1: (b, l1 - a) or (l1 - d, b), whichever is better conditioned.
    double du = l1 - d, dv = b;
    if (a < d) du = b, dv = l1 - a;
    const double len = std::hypot(du, dv);
    if (len > 0 && disc > 1e-12 * l1) {
        e.dir_u = float(du / len);
        e.dir_v = float(dv / len);
    }
    return e;
}

HeckbertEllipse heckbert_ellipse(const Jacobian& j) noexcept {
    const double ux = j.ux, vx = j.vx, uy = j.uy, vy = j.vy;
    const double det = ux * vy - uy * vx;
    return {vx * vx + vy * vy, -2.0 * (ux * vx + uy * vy), ux * ux + uy * uy, det * det};
}

}  // namespace batchtex
