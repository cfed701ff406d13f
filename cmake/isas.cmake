# The SIMD instruction sets the kernels are built for, worst to best: the one place that
# lists them. Each has its kernels' namespace and name (BATCHTEX_ISAS), its Isa enumerator,
# the compiler flags of its kernel objects, its xsimd arch, and the CPU features
# (__builtin_cpu_supports names, those GCC 12 and clang 14 both know: no lzcnt, which every
# CPU with AVX2 and BMI2 has; f16c, which neither knows, is read from CPUID by the generated
# header, since the half-texel kernels convert with it) that must all be present to run it. C++ gets the list
# from the generated headers batchtex/isa_list.h (public) and base/isa_cpu.h.
set(BATCHTEX_ISAS sse4 avx2 avx512)

set(BATCHTEX_ISA_ENUM_sse4 SSE4)
set(BATCHTEX_ISA_FLAGS_sse4 -msse4.2 -mpopcnt)
set(BATCHTEX_ISA_ARCH_sse4 xsimd::sse4_2)
set(BATCHTEX_ISA_CPU_sse4 sse4.2 popcnt)

set(BATCHTEX_ISA_ENUM_avx2 AVX2)
set(BATCHTEX_ISA_FLAGS_avx2 -mavx2 -mfma -mf16c -mbmi -mbmi2 -mlzcnt)
set(BATCHTEX_ISA_ARCH_avx2 "xsimd::fma3<xsimd::avx2>")
set(BATCHTEX_ISA_CPU_avx2 avx2 fma bmi bmi2 f16c)

set(BATCHTEX_ISA_ENUM_avx512 AVX512)
set(BATCHTEX_ISA_FLAGS_avx512 -mavx512f -mavx512bw -mavx512dq -mavx512vl -mavx512cd -mavx2 -mfma
    -mf16c -mbmi -mbmi2 -mlzcnt)
set(BATCHTEX_ISA_ARCH_avx512 xsimd::avx512bw)
set(BATCHTEX_ISA_CPU_avx512 avx512f avx512bw avx512dq avx512vl avx512cd avx2 fma bmi bmi2 f16c)
# GCC 12's own AVX-512 headers trip -Wuninitialized on _mm512_undefined_ps (GCC PR 105593).
set(BATCHTEX_ISA_WARN_avx512 "$<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized;-Wno-maybe-uninitialized>")

# Which ISAs get kernels (BATCHTEX_BUILT_ISAS): all (the default, and the Release CI build,
# which compiles and tests every one), or, for the sanitizer builds, only those this
# machine runs (host) or only its best (best). The Isa enum always lists all; an ISA
# without kernels counts as one the CPU lacks (detected_isa, supported_isas, checked_isa).
set(BATCHTEX_KERNEL_ISAS all CACHE STRING "ISAs with kernels: all, host or best")
set_property(CACHE BATCHTEX_KERNEL_ISAS PROPERTY STRINGS all host best)
if(BATCHTEX_KERNEL_ISAS STREQUAL "all")
  set(BATCHTEX_BUILT_ISAS ${BATCHTEX_ISAS})
elseif(BATCHTEX_KERNEL_ISAS STREQUAL "host" OR BATCHTEX_KERNEL_ISAS STREQUAL "best")
  file(READ /proc/cpuinfo _cpuinfo LIMIT 65536)
  string(REGEX MATCH "flags[^\n]*" _flags "${_cpuinfo}")
  set(_flags "${_flags} ")
  set(BATCHTEX_BUILT_ISAS "")
  foreach(isa IN LISTS BATCHTEX_ISAS)
    set(_ok TRUE)
    foreach(f IN LISTS BATCHTEX_ISA_CPU_${isa})
      # /proc/cpuinfo's names: sse4_2 for sse4.2, bmi1 for bmi.
      string(REPLACE "." "_" f "${f}")
      if(f STREQUAL "bmi")
        set(f bmi1)
      endif()
      string(FIND "${_flags}" " ${f} " _at)
      if(_at EQUAL -1)
        set(_ok FALSE)
      endif()
    endforeach()
    if(_ok)
      list(APPEND BATCHTEX_BUILT_ISAS ${isa})
    endif()
  endforeach()
  if(BATCHTEX_KERNEL_ISAS STREQUAL "best" AND BATCHTEX_BUILT_ISAS)
    list(GET BATCHTEX_BUILT_ISAS -1 _best)
    set(BATCHTEX_BUILT_ISAS ${_best})
  endif()
else()
  message(FATAL_ERROR "BATCHTEX_KERNEL_ISAS: '${BATCHTEX_KERNEL_ISAS}' is not all, host or best")
endif()
message(STATUS "batchtex: kernels for '${BATCHTEX_BUILT_ISAS}' (BATCHTEX_KERNEL_ISAS=${BATCHTEX_KERNEL_ISAS})")

# The generated headers.
set(_isa_x "")
set(_isa_built "")
set(_isa_cpu "")
foreach(isa IN LISTS BATCHTEX_ISAS)
  string(APPEND _isa_x " X(${BATCHTEX_ISA_ENUM_${isa}}, ${isa})")
  if(NOT isa IN_LIST BATCHTEX_BUILT_ISAS)
    string(APPEND _isa_cpu "#define BATCHTEX_CPU_SUPPORTS_${isa} 0  // no kernels in this build\n")
    continue()
  endif()
  string(APPEND _isa_built " X(${BATCHTEX_ISA_ENUM_${isa}}, ${isa})")
  set(_checks "")
  foreach(f IN LISTS BATCHTEX_ISA_CPU_${isa})
    if(_checks)
      string(APPEND _checks " && ")
    endif()
    if(f STREQUAL "f16c")
      string(APPEND _checks "batchtex_cpuid_f16c()")
    else()
      string(APPEND _checks "__builtin_cpu_supports(\"${f}\")")
    endif()
  endforeach()
  string(APPEND _isa_cpu "#define BATCHTEX_CPU_SUPPORTS_${isa} (${_checks})\n")
endforeach()
set(BATCHTEX_ISA_X_LIST "${_isa_x}")
set(BATCHTEX_ISA_BUILT_LIST "${_isa_built}")
set(BATCHTEX_ISA_CPU_CHECKS "${_isa_cpu}")
configure_file(${CMAKE_CURRENT_LIST_DIR}/isa_list.h.in ${PROJECT_BINARY_DIR}/include/batchtex/isa_list.h @ONLY)
configure_file(${CMAKE_CURRENT_LIST_DIR}/isa_cpu.h.in ${PROJECT_BINARY_DIR}/src/base/isa_cpu.h @ONLY)
