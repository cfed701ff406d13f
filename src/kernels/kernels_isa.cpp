// The texture filters of one ISA, and that ISA's table of every kernel. Built once per ISA
// like env_isa.cpp and lean_isa.cpp: CMake compiles it with that ISA's flags and defines
// BATCHTEX_ISA_NS (the kernel namespace) and BATCHTEX_ARCH (the xsimd arch). Nothing here
// runs at load time: the tables are constant-initialised.
#include "kernels/filters-inl.h"
#include "kernels/kernels.h"
#include "kernels/stochastic-inl.h"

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

constexpr KernelTable texture_kernels{
    {&run<Filter::Point, false>, &run<Filter::Bilinear, false>, &run<Filter::Bicubic, false>,
     &run<Filter::Trilinear, false>, &run<Filter::Aniso, false>, &run<Filter::EWA, false>},
    {&run<Filter::Point, true>, &run<Filter::Bilinear, true>, &run<Filter::Bicubic, true>,
     &run<Filter::Trilinear, true>, &run<Filter::Aniso, true>, &run<Filter::EWA, true>},
    {&run_stochastic<Filter::Point>, &run_stochastic<Filter::Bilinear>, nullptr,
     &run_stochastic<Filter::Trilinear>, &run_stochastic<Filter::Aniso>,
     &run_stochastic<Filter::EWA>},
    &fetch_sum,
    W};

constexpr Kernels kernels{&texture_kernels, &env_kernels, &lean_kernels};

}  // namespace batchtex::detail::BATCHTEX_ISA_NS
