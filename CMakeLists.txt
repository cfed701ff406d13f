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
find_package(ZLIB REQUIRED)  # the tile cache checks TIFF tiles' deflate streams to their end
if(BATCHTEX_BUILD_TOOLS OR BATCHTEX_BUILD_BENCH OR BATCHTEX_BUILD_TESTS)
  find_package(nlohmann_json 3 CONFIG REQUIRED)  # scene files (the report harness only)
endif()

# Warnings for our own targets only; never -march=native, never -ffast-math.
add_library(batchtex_warnings INTERFACE)
target_compile_options(batchtex_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow
                       $<$<BOOL:${BATCHTEX_WERROR}>:-Werror>)

configure_file(cmake/version.h.in ${PROJECT_BINARY_DIR}/include/batchtex/version.h @ONLY)
include(cmake/isas.cmake)
find_package(xsimd CONFIG REQUIRED)
add_subdirectory(src)

# Install and package config: find_package(batchtex) then batchtex::batchtex.
install(TARGETS batchtex EXPORT batchtexTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/batchtex DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(FILES ${PROJECT_BINARY_DIR}/include/batchtex/version.h
  ${PROJECT_BINARY_DIR}/include/batchtex/isa_list.h ${PROJECT_BINARY_DIR}/include/batchtex/export.h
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
  add_subdirectory(tools/report)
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
