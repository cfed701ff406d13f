// Scalar reference of LEAN's lobe, NDF, projected area and BRDF (include/batchtex/lean.h
// states the equations). Plain float code built with -ffp-contract=off; the SIMD kernels
// (src/kernels/lean-inl.h) do the same operations in the same order, so only exp and erfc
// differ between them.
#pragma once

#include "base/filter_limits.h"

namespace batchtex::reference {

struct LeanLobe {
    float bx, by, sxx, syy, sxy;
};

/// The lobe from filtered moments (the clamps of lean.h).
LeanLobe lean_finish(float bx, float by, float mxx, float myy, float mxy, float s0) noexcept;
/// D(h); 0 for hz <= 0 or a non-finite h.
float lean_ndf(const LeanLobe& lobe, float hx, float hy, float hz) noexcept;
/// A(w) for a unit w with wz > 0.
float lean_projected_area(const LeanLobe& lobe, float wx, float wy, float wz) noexcept;
/// f(l, v); 0 unless lz, vz > 0 and both finite. vcavity: Cook-Torrance's G, else Smith.
float lean_brdf(const LeanLobe& lobe, const float l[3], const float v[3], float f0,
                bool vcavity) noexcept;

/// The lobe of one normal in float (normalised; nz clamped to min_nz keeping the azimuth;
/// non-finite or zero -> flat): (Bx, By, s0, s0, 0).
LeanLobe lean_lobe_from_normal(float x, float y, float z, float s0, float min_nz) noexcept;

using base::kLeanMinExponent;  // the NDF's exponent floor (base/filter_limits.h)

}  // namespace batchtex::reference
