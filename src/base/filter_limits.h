// The constants at which the scalar reference and the kernels take the same decisions:
// coordinate clamps, EWA's cut-off and caps, the anisotropy cap, LEAN's exponent floor.
// One copy, so a change reaches both sides.
#pragma once

namespace batchtex::base {

/// Coordinates of clamp and black axes are clamped to [-kFarCoord, 1 + kFarCoord]: past
/// it every small footprint sees the edge (clamp) or nothing (black) anyway.
constexpr float kFarCoord = 2.0f;

/// EWA's Gaussian is cut where its exponent reaches kEwaCutoff (e^-4: 1.8% of the mass).
constexpr double kEwaCutoff = 4.0;

/// Caps on EWA's semi-axes in texels of the level (bounds the texel loop for any input
/// and option): at any level, and at the coarsest (1x1) level.
constexpr double kEwaMaxAxis = 128.0;
constexpr double kEwaMaxAxisTop = 4.0;

/// Largest max anisotropy an option may ask for.
constexpr float kMaxAnisotropy = 64.0f;

/// The exponent floor of LEAN's NDF Gaussian: exp(-q/2) >= e^kLeanMinExponent.
constexpr float kLeanMinExponent = -87.0f;

}  // namespace batchtex::base
