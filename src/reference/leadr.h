// Scalar reference of LEADR's masking-shadowing, BRDF and reflected radiance
// (include/batchtex/leadr.h states the equations). The lobe, NDF and projected area are
// LEAN's (reference/lean.h). Plain float code built with -ffp-contract=off; the SIMD
// kernels (src/kernels/leadr-inl.h) do the same operations in the same order.
#pragma once

#include "reference/lean.h"

namespace batchtex::reference {

/// G2(l, v) for unit-or-not l, v: 0 unless both are finite with lz, vz > 0 and above the
/// lobe's mean plane (mu > 0). height_correlated: 1 / (1 + Lambda(l) + Lambda(v)), else
/// G1(l) G1(v).
float leadr_masking(const LeanLobe& lobe, const float l[3], const float v[3],
                    bool height_correlated) noexcept;
/// f(l, v) with respect to the lobe's mean normal; radiance: f (l . n_p) instead.
float leadr_brdf(const LeanLobe& lobe, const float l[3], const float v[3], float f0,
                 bool height_correlated, bool radiance) noexcept;

}  // namespace batchtex::reference
