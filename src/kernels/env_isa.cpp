// Environment sampling kernels, built once per ISA like kernels_isa.cpp (BATCHTEX_ISA_NS,
// BATCHTEX_ARCH). The table is constant-initialised: nothing runs at load time.
#include <cstring>

#include "kernels/env-inl.h"
#include "kernels/kernels.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {

constexpr EnvKernels env_kernels{
    &sample_range,         &pdf_range,       &sincos_range, &atan2_range, W, &sample_cdf_range,
    &latlong_coords_range, &cube_slots_range};

}  // namespace batchtex::detail::BATCHTEX_ISA_NS
