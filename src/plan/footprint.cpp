// The public footprint functions: the float instantiation of footprint_math.h, so what a
// caller computes here is exactly what every filter path decides.
#include "batchtex/footprint.h"

#include "base/footprint_math.h"

namespace batchtex {

Jacobian texel_jacobian(float dsdx, float dtdx, float dsdy, float dtdy, int width,
                        int height) noexcept {
    const float w = float(width), h = float(height);
    return {fpm::sanitize_derivative(dsdx) * w, fpm::sanitize_derivative(dtdx) * h,
            fpm::sanitize_derivative(dsdy) * w, fpm::sanitize_derivative(dtdy) * h};
}

float footprint_size(const Jacobian& j, LevelNorm norm) noexcept {
    return fpm::footprint_size(j.ux, j.vx, j.uy, j.vy, norm);
}

float level_of_detail(const Jacobian& j, LevelNorm norm, float bias) noexcept {
    return fpm::level_of_detail(footprint_size(j, norm), bias);
}

FootprintEllipse footprint_ellipse(const Jacobian& j) noexcept {
    const fpm::Ellipse<float> e = fpm::ellipse(j.ux, j.vx, j.uy, j.vy);
    return {e.major, e.minor, e.du, e.dv};
}

HeckbertEllipse heckbert_ellipse(const Jacobian& j) noexcept {
    const double ux = j.ux, vx = j.vx, uy = j.uy, vy = j.vy;
    const double det = ux * vy - uy * vx;
    return {vx * vx + vy * vy, -2.0 * (ux * vx + uy * vy), ux * ux + uy * uy, det * det};
}

}  // namespace batchtex
