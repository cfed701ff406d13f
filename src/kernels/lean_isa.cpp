// LEAN's and LEADR's SIMD kernels, built once per ISA like kernels_isa.cpp (CMake defines
// BATCHTEX_ISA_NS and BATCHTEX_ARCH). The table is constant-initialised.
#include "kernels/kernels.h"
#include "kernels/leadr-inl.h"
#include "kernels/lean-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {

constexpr LeanKernelTable lean_kernels{
    &lean_finish_kernel, &lean_from_normals_kernel, &lean_ndf_kernel,  &lean_area_kernel,
    &lean_brdf_kernel,   &leadr_masking_kernel,     &leadr_brdf_kernel};

}  // namespace batchtex::detail::BATCHTEX_ISA_NS
