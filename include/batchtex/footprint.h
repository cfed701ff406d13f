// batchtex: footprint math. From the derivatives of (s, t) per pixel step to a Jacobian
// in texels, its level of detail under the four norms, and its ellipse.
#pragma once

#include "batchtex/export.h"
#include "batchtex/types.h"

namespace batchtex {

/// Largest |derivative| in s, t units (texture repeats per pixel step) that is used as it
/// is; larger ones, and +-Inf, are clamped to it. A NaN derivative is taken as 0.
/// 1e4 repeats per pixel is far past the point where every filter returns the mean.
constexpr float kMaxDerivative = 1.0e4f;

/// The Jacobian of texel coordinates (u = s*width, v = t*height of level 0) with respect
/// to screen (x, y), after sanitising: columns Jx = (ux, vx) and Jy = (uy, vy).
struct BATCHTEX_API Jacobian {
    float ux = 0, vx = 0;  ///< d(u, v)/dx
    float uy = 0, vy = 0;  ///< d(u, v)/dy
};

/// Sanitises the derivatives (see kMaxDerivative) and scales them to texels of a
/// width x height level.
BATCHTEX_API Jacobian texel_jacobian(float dsdx, float dtdx, float dsdy, float dtdy, int width,
                                     int height) noexcept;

/// Footprint size under a norm (see LevelNorm), in texels. Auto, with no filter to resolve
/// it for, is rms.
BATCHTEX_API float footprint_size(const Jacobian& j, LevelNorm norm) noexcept;

/// Smallest footprint size the level of detail distinguishes; below it (a zero Jacobian)
/// the request is a pure magnification at level 0.
constexpr float kMinFootprint = 1.0e-20f;

/// log2(max(size, kMinFootprint)) + bias. Not clamped to the pyramid.
BATCHTEX_API float level_of_detail(const Jacobian& j, LevelNorm norm, float bias) noexcept;

/// The image of the unit pixel disc: an ellipse with semi-axes major >= minor >= 0 (the
/// singular values of J, computed in float on J divided by its largest entry, so that no
/// square overflows; the same code as every filter's) and the unit direction (dir_u, dir_v) of the
/// major axis in texel space. A zero or isotropic Jacobian gives direction (1, 0).
struct BATCHTEX_API FootprintEllipse {
    float major = 0, minor = 0;
    float dir_u = 1, dir_v = 0;
};
BATCHTEX_API FootprintEllipse footprint_ellipse(const Jacobian& j) noexcept;

/// Heckbert's implicit ellipse A u^2 + B u v + C v^2 = F of the same footprint:
/// A = vx^2 + vy^2, B = -2 (ux vx + uy vy), C = ux^2 + uy^2, F = (ux vy - uy vx)^2.
struct BATCHTEX_API HeckbertEllipse {
    double A = 0, B = 0, C = 0, F = 0;
};
BATCHTEX_API HeckbertEllipse heckbert_ellipse(const Jacobian& j) noexcept;

}  // namespace batchtex
