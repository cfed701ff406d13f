// CPU detection and the choice of kernel table. Compiled at the x86-64 baseline.
#include <cstdlib>
#include <string>

#include "batchtex/isa.h"

#include "kernels/kernel_table.h"

namespace batchtex {

const char* isa_name(Isa isa) noexcept {
    switch (isa) {
        case Isa::Auto:
            return "auto";
        case Isa::Scalar:
            return "scalar";
        case Isa::SSE4:
            return "sse4";
        case Isa::AVX2:
            return "avx2";
        case Isa::AVX512:
            return "avx512";
    }
    return "?";
}

Isa parse_isa(std::string_view name) {
    for (Isa i : {Isa::Auto, Isa::Scalar, Isa::SSE4, Isa::AVX2, Isa::AVX512})
        if (name == isa_name(i)) return i;
    throw Error("unknown ISA '" + std::string(name) +
                "' (expected auto, scalar, sse4, avx2 or avx512)");
}

Isa detected_isa() noexcept {
    // libgcc's checks include the OS's XSAVE state for AVX and AVX-512.
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
        __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx2") &&
        __builtin_cpu_supports("fma"))
        return Isa::AVX512;
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma")) return Isa::AVX2;
    if (__builtin_cpu_supports("sse4.2")) return Isa::SSE4;
    return Isa::Scalar;
}

Isa active_isa() noexcept {
    static const Isa active = [] {
        const Isa best = detected_isa();
        const char* env = std::getenv("BATCHTEX_ISA");
        if (!env) return best;
        try {
            const Isa forced = parse_isa(env);
            return forced != Isa::Auto && int(forced) < int(best) ? forced : best;
        } catch (const Error&) {
            return best;
        }
    }();
    return active;
}

std::vector<Isa> supported_isas() {
    std::vector<Isa> v;
    for (Isa i : {Isa::Scalar, Isa::SSE4, Isa::AVX2, Isa::AVX512})
        if (int(i) <= int(detected_isa())) v.push_back(i);
    return v;
}

namespace detail {

const KernelTable* kernel_table_for(Isa isa) noexcept {
    switch (isa) {
        case Isa::SSE4:
            return &sse4::kernel_table();
        case Isa::AVX2:
            return &avx2::kernel_table();
        case Isa::AVX512:
            return &avx512::kernel_table();
        default:
            return nullptr;
    }
}

}  // namespace detail
}  // namespace batchtex
