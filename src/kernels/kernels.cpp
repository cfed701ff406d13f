// The choice of kernel table, at the x86-64 baseline (no ISA flags): among the ISAs this
// build has kernels for (BATCHTEX_KERNEL_ISAS).
#include "kernels/kernels.h"

#include "base/isa_cpu.h"

namespace batchtex::detail {

const Kernels* kernels_for(Isa isa) noexcept {
    switch (isa) {
#define BATCHTEX_ISA_KERNELS(E, ns) \
    case Isa::E:                    \
        return &ns::kernels;
        BATCHTEX_FOR_EACH_BUILT_ISA(BATCHTEX_ISA_KERNELS)
#undef BATCHTEX_ISA_KERNELS
        default:
            return nullptr;
    }
}

}  // namespace batchtex::detail
