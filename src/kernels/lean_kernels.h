// The LEAN kernels' interface, as plain data (shared by the baseline dispatch in
// src/lean/ and the per-ISA TUs src/kernels/lean_isa.cpp).
#pragma once

#include <cstddef>

namespace batchtex::detail {

/// Lobe channels (float[n] each) and the directions the evaluators read.
struct LeanKernelArgs {
    const float *bx = nullptr, *by = nullptr, *sxx = nullptr, *syy = nullptr, *sxy = nullptr;
    const float *ax = nullptr, *ay = nullptr, *az = nullptr;  ///< h (ndf), w (area) or l (brdf)
    const float *vx = nullptr, *vy = nullptr, *vz = nullptr;  ///< v (brdf)
    float f0 = 0;
    bool vcavity = false;
    bool height_correlated = false;  ///< leadr_*: G2 = 1 / (1 + Lambda(l) + Lambda(v))
    bool radiance = false;           ///< leadr_brdf: f (l . n_p) instead of f
    float min_nz = 0;  ///< from_normals  ///< brdf: Cook-Torrance's G instead of Smith's
    float* out = nullptr;
    size_t n = 0;
};

struct LeanKernelTable {
    /// In place over float[5][n]: (Bx, By, Mxx, Myy, Mxy) -> (Bx, By, vxx, vyy, cxy).
    void (*finish)(float* lobes, size_t n, float s0) noexcept;
    /// float[5][n] lobes from normals (ax, ay, az of a), base variance a.f0, nz >= a.min_nz.
    void (*from_normals)(const LeanKernelArgs& a) noexcept;
    void (*ndf)(const LeanKernelArgs& a) noexcept;
    void (*area)(const LeanKernelArgs& a) noexcept;
    void (*brdf)(const LeanKernelArgs& a) noexcept;
    /// LEADR (leadr-inl.h): G2 of the lobes for l = a and v, and the BRDF or radiance.
    void (*leadr_masking)(const LeanKernelArgs& a) noexcept;
    void (*leadr_brdf)(const LeanKernelArgs& a) noexcept;
};

}  // namespace batchtex::detail
