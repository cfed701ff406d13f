// Internal access to the per-ISA kernel tables (for the benchmark's roofline probe).
#pragma once

#include "batchtex/isa.h"

#include "kernels/kernel_args.h"

namespace batchtex::detail {

/// The kernel table of a SIMD ISA (null for Scalar or Auto). The caller checks the CPU.
const KernelTable* kernel_table_for(Isa isa) noexcept;

}  // namespace batchtex::detail
