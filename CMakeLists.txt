cmake_minimum_required(VERSION 3.25)
project(batchtex VERSION 0.1.0 DESCRIPTION "SIMD batch texture sampler" LANGUAGES CXX)

option(BATCHTEX_BUILD_TESTS "Build the tests" ${PROJECT_IS_TOP_LEVEL})
option(BATCHTEX_BUILD_BENCH "Build the benchmarks" ${PROJECT_IS_TOP_LEVEL})
option(BATCHTEX_BUILD_TOOLS "Build the batchtex command" ${PROJECT_IS_TOP_LEVEL})
option(BATCHTEX_WERROR "Treat warnings as errors" OFF)
set(BATCHTEX_SANITIZE "" CACHE STRING "Build everything with these sanitizers, e.g. address,undefined or thread")
option(BATCHTEX_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only; preset fuzz)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

set(_batchtex_sanitized OFF)
if(BATCHTEX_SANITIZE)
  set(_batchtex_sanitized ON)
  # A whole-build choice for our own test runs (never set for a library consumer). -O1 and
  # line tables only (-g1): a report needs function, file and line, not variables, and
  # full debug info on the flattened kernels cost minutes per object (GCC's variable
  # tracking gives up and retries). The kernels keep their own -O2.
  add_compile_options(-fsanitize=${BATCHTEX_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=all
                      -O1 -g1)
  add_link_options(-fsanitize=${BATCHTEX_SANITIZE})
endif()
if(BATCHTEX_FUZZ)
  # Coverage feedback for everything; only the fuzz executables link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

find_package(OpenImageIO CONFIG REQUIRED)
include(cmake/batchtexOIIOFix.cmake)
find_package(TBB CONFIG REQUIRED)
if(BATCHTEX_BUILD_TOOLS OR BATCHTEX_BUILD_BENCH OR BATCHTEX_BUILD_TESTS)
  find_package(nlohmann_json 3 CONFIG REQUIRED)  # scene files (the report harness only)
endif()

# Warnings for our own targets only; never -march=native, never -ffast-math.
add_library(batchtex_warnings INTERFACE)
target_compile_options(batchtex_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${BATCHTEX_WERROR}>:-Werror>)

# Baseline code (no ISA flags) as an object library, so its objects can be checked
# against the per-ISA ones (tests/CMakeLists.txt, check_isa_objects).
add_library(batchtex_core OBJECT
  src/base/isa_check.cpp
  src/types.cpp
  src/dispatch.cpp
  src/sampler.cpp
  src/image/color.cpp
  src/image/io.cpp
  src/image/file_check.cpp
  src/image/request_file.cpp
  src/image/hdr_merge.cpp
  src/image/response_curve.cpp
  src/image/hdr_synthetic.cpp
  src/image/pyramid.cpp
  src/env/envmap.cpp
  src/lean/lean_map.cpp
  src/env/env_io.cpp
  src/env/env_convert.cpp
  src/env/env_distribution.cpp
  src/env/builtin_sky.cpp
  src/env/channel_file.cpp
)
target_compile_features(batchtex_core PUBLIC cxx_std_17)
target_include_directories(batchtex_core
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(batchtex_core PRIVATE OpenImageIO::OpenImageIO TBB::tbb batchtex_warnings)
set_target_properties(batchtex_core PROPERTIES POSITION_INDEPENDENT_CODE ON)

# The scalar reference is the oracle: no FP contraction, so it gives the same bits
# everywhere; with it the planner and the public footprint functions, whose decisions must
# match the reference's. Every src/reference/*.cpp belongs here (checked below).
set(BATCHTEX_REFERENCE_SOURCES
  src/reference/texel.cpp
  src/reference/point.cpp
  src/reference/bilinear.cpp
  src/reference/bicubic.cpp
  src/reference/trilinear.cpp
  src/reference/aniso.cpp
  src/reference/ewa.cpp
  src/reference/lean.cpp
  src/reference/env_sample.cpp
  src/reference/stochastic.cpp
  src/plan/footprint.cpp
  src/plan/planner.cpp
)
file(GLOB _reference_files RELATIVE ${PROJECT_SOURCE_DIR} CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/reference/*.cpp)
foreach(f IN LISTS _reference_files)
  if(NOT f IN_LIST BATCHTEX_REFERENCE_SOURCES)
    message(FATAL_ERROR "${f}: add it to BATCHTEX_REFERENCE_SOURCES (the reference is built with -ffp-contract=off)")
  endif()
endforeach()
add_library(batchtex_reference OBJECT ${BATCHTEX_REFERENCE_SOURCES})
target_compile_features(batchtex_reference PUBLIC cxx_std_17)
target_include_directories(batchtex_reference
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(batchtex_reference PRIVATE TBB::tbb batchtex_warnings)
target_compile_options(batchtex_reference PRIVATE -ffp-contract=off)
set_target_properties(batchtex_reference PROPERTIES POSITION_INDEPENDENT_CODE ON)

add_library(batchtex $<TARGET_OBJECTS:batchtex_core> $<TARGET_OBJECTS:batchtex_reference>)
add_library(batchtex::batchtex ALIAS batchtex)

# The kernels: one source, one object library per ISA, each with its own flags and
# namespace (embree style; xsimd 8.1 needs the flags for the whole TU).
find_package(xsimd CONFIG REQUIRED)
set(BATCHTEX_ISA_FLAGS_sse4 -msse4.2 -mpopcnt)
set(BATCHTEX_ISA_ARCH_sse4 xsimd::sse4_2)
set(BATCHTEX_ISA_FLAGS_avx2 -mavx2 -mfma -mf16c -mbmi -mbmi2 -mlzcnt)
set(BATCHTEX_ISA_ARCH_avx2 "xsimd::fma3<xsimd::avx2>")
set(BATCHTEX_ISA_FLAGS_avx512 -mavx512f -mavx512bw -mavx512dq -mavx512vl -mavx512cd -mavx2 -mfma
    -mf16c -mbmi -mbmi2 -mlzcnt)
set(BATCHTEX_ISA_ARCH_avx512 xsimd::avx512bw)
# GCC 12's own AVX-512 headers trip -Wuninitialized on _mm512_undefined_ps (GCC PR 105593).
set(BATCHTEX_ISA_WARN_avx512 "$<$<CXX_COMPILER_ID:GNU>:-Wno-uninitialized;-Wno-maybe-uninitialized>")
set(BATCHTEX_ISAS sse4 avx2 avx512)
# Every source compiled once per ISA (each includes its *-inl.h templates).
set(BATCHTEX_KERNEL_SOURCES
  src/kernels/kernels_isa.cpp
  src/kernels/lean_isa.cpp
  src/kernels/env_isa.cpp
)
foreach(isa IN LISTS BATCHTEX_ISAS)
  add_library(batchtex_kernels_${isa} OBJECT ${BATCHTEX_KERNEL_SOURCES})
  target_include_directories(batchtex_kernels_${isa} PRIVATE ${PROJECT_SOURCE_DIR}/include
                             ${PROJECT_BINARY_DIR}/include ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(batchtex_kernels_${isa} PRIVATE xsimd batchtex_warnings)
  target_compile_features(batchtex_kernels_${isa} PRIVATE cxx_std_17)
  target_compile_definitions(batchtex_kernels_${isa} PRIVATE BATCHTEX_ISA_NS=${isa}
                             "BATCHTEX_ARCH=${BATCHTEX_ISA_ARCH_${isa}}"
                             $<$<BOOL:${_batchtex_sanitized}>:BATCHTEX_NO_FORCED_INLINE>)
  # -O2 even in Debug: xsimd is plain inline and crawls out of line. No FP contraction:
  # the footprint decisions must give the reference's bits (FMA is explicit).
  target_compile_options(batchtex_kernels_${isa} PRIVATE ${BATCHTEX_ISA_FLAGS_${isa}} -O2
                         -ffp-contract=off ${BATCHTEX_ISA_WARN_${isa}})
  set_target_properties(batchtex_kernels_${isa} PROPERTIES POSITION_INDEPENDENT_CODE ON)
  target_sources(batchtex PRIVATE $<TARGET_OBJECTS:batchtex_kernels_${isa}>)
endforeach()
configure_file(cmake/version.h.in ${PROJECT_BINARY_DIR}/include/batchtex/version.h @ONLY)
target_compile_features(batchtex PUBLIC cxx_std_17)
target_include_directories(batchtex
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(batchtex PRIVATE OpenImageIO::OpenImageIO TBB::tbb)
set_target_properties(batchtex PROPERTIES POSITION_INDEPENDENT_CODE ON
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})

# Install and package config: find_package(batchtex) then batchtex::batchtex.
install(TARGETS batchtex EXPORT batchtexTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/batchtex DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/include/batchtex/version.h
  DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/batchtex)
install(EXPORT batchtexTargets NAMESPACE batchtex::
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/batchtex)
configure_package_config_file(cmake/batchtexConfig.cmake.in
  ${PROJECT_BINARY_DIR}/batchtexConfig.cmake INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/batchtex)
include(cmake/batchtexPkgConfig.cmake)
write_basic_package_version_file(${PROJECT_BINARY_DIR}/batchtexConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/batchtexConfig.cmake ${PROJECT_BINARY_DIR}/batchtexConfigVersion.cmake
  cmake/batchtexOIIOFix.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/batchtex)

if(BATCHTEX_BUILD_TOOLS OR BATCHTEX_BUILD_BENCH OR BATCHTEX_BUILD_TESTS)
  # The report harness: scenes, scene files, the scene runner, the truth, metrics, the LEAN
  # scene. Not installed; the command, the benchmarks and the tests link it.
  add_library(batchtex_report STATIC
    tools/report/ground_plane.cpp
    tools/report/geometry.cpp
    tools/report/plane.cpp
    tools/report/sphere.cpp
    tools/report/screen_quad.cpp
    tools/report/procedural.cpp
    tools/report/scene_file.cpp
    tools/report/scene_run.cpp
    tools/report/scene_lean.cpp
    tools/report/scene_ibl.cpp
    tools/report/lean_scene.cpp
    tools/report/metrics.cpp
    tools/report/truth.cpp
    tools/report/pixel_filter.cpp
  )
  target_include_directories(batchtex_report PUBLIC ${PROJECT_SOURCE_DIR}/tools
    PRIVATE ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(batchtex_report PUBLIC batchtex::batchtex
    PRIVATE TBB::tbb nlohmann_json::nlohmann_json batchtex_warnings)
  set_target_properties(batchtex_report PROPERTIES POSITION_INDEPENDENT_CODE ON)
  # The truth is an oracle like the reference: no FP contraction.
  set_source_files_properties(tools/report/truth.cpp tools/report/pixel_filter.cpp
    PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")
endif()
if(BATCHTEX_BUILD_TOOLS OR BATCHTEX_BUILD_BENCH)
  # The OIIO TextureSystem adapter, one copy for the benchmark and `batchtex report --compare oiio`.
  add_library(batchtex_oiio_texture STATIC bench/oiio_texture.cpp)
  target_include_directories(batchtex_oiio_texture PUBLIC ${PROJECT_SOURCE_DIR}/bench)
  target_link_libraries(batchtex_oiio_texture PUBLIC batchtex::batchtex
    PRIVATE OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
endif()
if(BATCHTEX_BUILD_TOOLS)
  add_subdirectory(tools)
endif()
if(BATCHTEX_BUILD_TESTS)
  include(CTest)
  add_subdirectory(tests)
endif()
if(BATCHTEX_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(BATCHTEX_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
