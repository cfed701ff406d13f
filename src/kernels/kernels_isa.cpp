// The only TU built once per ISA: CMake compiles it with that ISA's flags and defines
// BATCHTEX_ISA_NS (sse4, avx2, avx512) and BATCHTEX_ARCH (the xsimd arch). Nothing here
// runs at load time: the table is constant-initialised.
#include "kernels/filters-inl.h"

namespace batchtex::detail::BATCHTEX_ISA_NS {

const KernelTable& kernel_table() noexcept {
    static constexpr KernelTable kTable{{&run<Filter::Point>, &run<Filter::Bilinear>,
                                         &run<Filter::Bicubic>, &run<Filter::Trilinear>,
                                         &run<Filter::Aniso>, &run<Filter::EWA>},
                                        W};
    return kTable;
}

}  // namespace batchtex::detail::BATCHTEX_ISA_NS
