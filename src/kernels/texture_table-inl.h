// One ISA's texture filter table for the format the TU compiles (kernels/texel-inl.h):
// included last by kernels_isa.cpp and kernels_<format>_isa.cpp.
#pragma once

#include "kernels/filters-inl.h"
#include "kernels/kernel_args.h"
#include "kernels/stochastic-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {
namespace {

/// The exact filters (without and with the result's derivatives) and the stochastic ones of
/// this TU's format (fetch_sum: the float roofline probe, null in the other formats' tables).
constexpr KernelTable texture_table(FetchSumFn fetch_sum) {
    return {
        {&run<Filter::Point, false>, &run<Filter::Bilinear, false>, &run<Filter::Bicubic, false>,
         &run<Filter::Trilinear, false>, &run<Filter::Aniso, false>, &run<Filter::EWA, false>},
        {&run<Filter::Point, true>, &run<Filter::Bilinear, true>, &run<Filter::Bicubic, true>,
         &run<Filter::Trilinear, true>, &run<Filter::Aniso, true>, &run<Filter::EWA, true>},
        {&run_stochastic<Filter::Point>, &run_stochastic<Filter::Bilinear>, nullptr,
         &run_stochastic<Filter::Trilinear>, &run_stochastic<Filter::Aniso>,
         &run_stochastic<Filter::EWA>},
        fetch_sum,
        W};
}

}  // namespace
}  // namespace batchtex::detail::BATCHTEX_ISA_NS
