// The texture filters of one ISA for float texels, the planner's buckets and sort keys
// (plan-inl.h), and that ISA's table of every kernel (the other formats' filters:
// kernels_<format>_isa.cpp). Built once per ISA like env_isa.cpp and lean_isa.cpp: CMake compiles
// it with that ISA's flags and defines BATCHTEX_ISA_NS (the kernel namespace) and BATCHTEX_ARCH
// (the xsimd arch). Nothing here runs at load time: the tables are constant-initialised.
#include "kernels/filters-inl.h"
#include "kernels/kernels.h"
#include "kernels/plan-inl.h"
#include "kernels/stochastic-inl.h"
#include "kernels/texture_table-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {

namespace {
void fetch_sum(const float* data, const int32_t* offsets, size_t count, bool hw_gather,
               float* out) noexcept {
    F acc[4] = {F(0.0f), F(0.0f), F(0.0f), F(0.0f)};
    for (size_t i = 0; i + W <= count; i += W) {
        F t[4];
        fetch4(data, I::load_unaligned(offsets + i), hw_gather, t[0], t[1], t[2], t[3]);
        for (int c = 0; c < 4; ++c) acc[c] = acc[c] + t[c];
    }
    for (int c = 0; c < 4; ++c) out[c] = xsimd::hadd(acc[c]);
}
}  // namespace

constexpr KernelTable texture_kernels = texture_table(&fetch_sum);

constexpr Kernels kernels{
    &texture_kernels,
    &env_kernels,
    &lean_kernels,
    {&texture_kernels, &texture_kernels_half, &texture_kernels_uint16, &texture_kernels_uint8},
    &classify_range,
    &batch_keys_range};

}  // namespace batchtex::detail::BATCHTEX_ISA_NS
