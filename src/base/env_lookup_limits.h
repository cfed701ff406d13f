// The limits of environment lookups' footprints, shared by the scalar mapping
// (src/env/env_footprint.h) and the kernels' (src/kernels/env-inl.h).
#pragma once

namespace batchtex::env {

/// |ds| beyond half the lat-long map covers every azimuth: clamp there (see EnvMap::lookup).
constexpr double kMaxLatlongDs = 0.5;
/// A lat-long direction this close to the pole axis (rho <= kPoleAxis |d|) is on it.
constexpr double kPoleAxis = 1e-9;
/// Largest blend margin of cube lookups (in |d_axis| / |d| units): with it every blended
/// face keeps m >= 1/sqrt(3) - 0.25 > 0.3, so its plane coordinates stay in [-1.2, 2.2].
constexpr double kMaxCubeBlend = 0.25;
/// Blend margin per unit footprint radius (radians per pixel step).
constexpr double kCubeBlendReach = 2.0;

}  // namespace batchtex::env
