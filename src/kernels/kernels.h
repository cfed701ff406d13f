// Every kernel of one ISA in one table: the texture filters, environment sampling and
// LEAN. Each SIMD ISA of the build's list (batchtex/isa_list.h) defines its table in its
// own namespace (src/kernels/*_isa.cpp, built once per ISA); kernels_for picks one.
#pragma once

#include "batchtex/isa.h"

#include "kernels/env_kernels.h"
#include "kernels/kernel_args.h"
#include "kernels/lean_kernels.h"

namespace batchtex::detail {

struct Kernels {
    const KernelTable* texture;
    const EnvKernels* env;
    const LeanKernelTable* lean;
    /// The texture filters by storage format (index: TexelFormat; [Float] is `texture`).
    const KernelTable* texture_format[kTexelFormats];
    /// The planner's buckets and the whole-batch sort's keys (plan-inl.h).
    ClassifyFn classify;
    BatchKeyFn batch_keys;
};

// The per-ISA tables, constant-initialised: nothing runs at load time.
#define BATCHTEX_DECLARE_ISA_KERNELS(E, ns)          \
    namespace ns {                                   \
    extern const KernelTable texture_kernels;        \
    extern const KernelTable texture_kernels_half;   \
    extern const KernelTable texture_kernels_uint16; \
    extern const KernelTable texture_kernels_uint8;  \
    extern const EnvKernels env_kernels;             \
    extern const LeanKernelTable lean_kernels;       \
    extern const Kernels kernels;                    \
    }
BATCHTEX_FOR_EACH_SIMD_ISA(BATCHTEX_DECLARE_ISA_KERNELS)
#undef BATCHTEX_DECLARE_ISA_KERNELS

/// The kernels of a SIMD ISA; null for Scalar and Auto (the reference runs). The caller
/// checks the CPU first (base::checked_isa).
const Kernels* kernels_for(Isa isa) noexcept;
inline const KernelTable* texture_kernels_for(Isa isa) noexcept {
    const Kernels* k = kernels_for(isa);
    return k ? k->texture : nullptr;
}
/// The texture filters of a SIMD ISA for textures stored in `format`.
inline const KernelTable* texture_kernels_for(Isa isa, TexelFormat format) noexcept {
    const Kernels* k = kernels_for(isa);
    return k ? k->texture_format[int(format)] : nullptr;
}
inline const EnvKernels* env_kernels_for(Isa isa) noexcept {
    const Kernels* k = kernels_for(isa);
    return k ? k->env : nullptr;
}
inline ClassifyFn classify_kernel_for(Isa isa) noexcept {
    const Kernels* k = kernels_for(isa);
    return k ? k->classify : nullptr;
}
inline BatchKeyFn batch_keys_kernel_for(Isa isa) noexcept {
    const Kernels* k = kernels_for(isa);
    return k ? k->batch_keys : nullptr;
}
inline const LeanKernelTable* lean_kernels_for(Isa isa) noexcept {
    const Kernels* k = kernels_for(isa);
    return k ? k->lean : nullptr;
}

}  // namespace batchtex::detail
