// batchtex: instruction sets the kernels are built for, and which one runs.
#pragma once

#include <string_view>
#include <vector>

#include "batchtex/export.h"
#include "batchtex/isa_list.h"

namespace batchtex {

/// Code paths, worst to best. Scalar is the plain reference (src/reference); the others
/// are the SIMD kernels built for that instruction set (SSE4 = SSE4.2; AVX2 with FMA;
/// AVX512 = F, BW, DQ, VL, CD). Auto picks active_isa(). The SIMD ones come from the build's
/// ISA list (batchtex/isa_list.h): SSE4, AVX2, AVX512.
#define BATCHTEX_ISA_ENUMERATOR(E, ns) E,
enum class Isa { Auto, Scalar, BATCHTEX_FOR_EACH_SIMD_ISA(BATCHTEX_ISA_ENUMERATOR) };
#undef BATCHTEX_ISA_ENUMERATOR

BATCHTEX_API const char* isa_name(Isa isa) noexcept;
/// "auto", "scalar", "sse4", "avx2", "avx512"; throws Error naming an unknown one.
BATCHTEX_API Isa parse_isa(std::string_view name);

/// The best ISA this CPU (and OS) supports, from our own CPUID checks
/// (__builtin_cpu_supports), never xsimd's detection (wrong on AMD in xsimd 8.1).
BATCHTEX_API Isa detected_isa() noexcept;
/// detected_isa(), lowered by the environment variable BATCHTEX_ISA if it names a lower
/// one (a higher one, or an unknown name, is ignored). Read once.
BATCHTEX_API Isa active_isa() noexcept;
/// Every ISA this CPU can run, Scalar first.
BATCHTEX_API std::vector<Isa> supported_isas();

}  // namespace batchtex
