# The library: the baseline code, the scalar reference and one kernel object library per
# SIMD ISA, combined into `batchtex`. Each folder lists its own sources (its CMakeLists.txt).
include(GenerateExportHeader)

# Baseline code (no ISA flags) as an object library, so its objects can be checked
# against the per-ISA ones (tests/CMakeLists.txt, check_isa_objects).
add_library(batchtex_core OBJECT)
target_link_libraries(batchtex_core PRIVATE OpenImageIO::OpenImageIO TBB::tbb ZLIB::ZLIB)

# The scalar reference is the oracle: no FP contraction, so it gives the same bits
# everywhere; with it the planner and the public footprint functions, whose decisions must
# match the reference's.
add_library(batchtex_reference OBJECT)
target_link_libraries(batchtex_reference PRIVATE TBB::tbb)
target_compile_options(batchtex_reference PRIVATE -ffp-contract=off)

# The kernels: one source, one object library per ISA, each with its own flags and
# namespace (embree style; xsimd 8.1 needs the flags for the whole TU). The ISA list and
# flags are cmake/isas.cmake's.
set(_batchtex_objects batchtex_core batchtex_reference)
foreach(isa IN LISTS BATCHTEX_BUILT_ISAS)
  add_library(batchtex_kernels_${isa} OBJECT)
  target_link_libraries(batchtex_kernels_${isa} PRIVATE xsimd)
  target_compile_definitions(batchtex_kernels_${isa} PRIVATE BATCHTEX_ISA_NS=${isa}
                             "BATCHTEX_ARCH=${BATCHTEX_ISA_ARCH_${isa}}"
                             $<$<BOOL:${_batchtex_sanitized}>:BATCHTEX_NO_FORCED_INLINE>)
  # -O2 even in Debug: xsimd is plain inline and crawls out of line. No FP contraction:
  # the footprint decisions must give the reference's bits (FMA is explicit).
  target_compile_options(batchtex_kernels_${isa} PRIVATE ${BATCHTEX_ISA_FLAGS_${isa}} -O2
                         -ffp-contract=off ${BATCHTEX_ISA_WARN_${isa}})
  list(APPEND _batchtex_objects batchtex_kernels_${isa})
endforeach()

foreach(t IN LISTS _batchtex_objects)
  target_compile_features(${t} PUBLIC cxx_std_17)
  target_include_directories(${t}
    PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
           $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include>
    PRIVATE ${PROJECT_SOURCE_DIR}/src ${PROJECT_BINARY_DIR}/src)
  target_link_libraries(${t} PRIVATE batchtex_warnings)
  # Only what include/batchtex/ marks BATCHTEX_API is exported (cmake/check_exports.cmake).
  set_target_properties(${t} PROPERTIES POSITION_INDEPENDENT_CODE ON
    CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
endforeach()

# BATCHTEX_API marks the public API default-visible whatever the library type (generated for
# an object library: for a static one CMake would leave the macro empty, and the export
# check could not see what a shared build exports).
generate_export_header(batchtex_core BASE_NAME batchtex EXPORT_MACRO_NAME BATCHTEX_API
  EXPORT_FILE_NAME ${PROJECT_BINARY_DIR}/include/batchtex/export.h)

add_subdirectory(base)
add_subdirectory(plan)
add_subdirectory(reference)
add_subdirectory(kernels)
add_subdirectory(image)
add_subdirectory(env)
add_subdirectory(lean)
target_sources(batchtex_core PRIVATE sampler.cpp sample_set.cpp sample_cached.cpp tile_footprint.cpp
                                     types.cpp)

# Every .cpp under src/ belongs to one of the lists above: a file left out would be
# silently missing from the library (or, in src/reference/, lose -ffp-contract=off).
file(GLOB_RECURSE _src_files RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS
     ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
get_target_property(_reference_sources batchtex_reference SOURCES)
set(_listed "")
foreach(t IN LISTS _batchtex_objects)
  get_target_property(_srcs ${t} SOURCES)
  foreach(f IN LISTS _srcs)
    cmake_path(ABSOLUTE_PATH f BASE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    cmake_path(RELATIVE_PATH f BASE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
    list(APPEND _listed ${f})
  endforeach()
endforeach()
foreach(f IN LISTS _src_files)
  if(NOT f IN_LIST _listed)
    message(FATAL_ERROR "src/${f} is in no source list: add it to its folder's CMakeLists.txt")
  endif()
  cmake_path(ABSOLUTE_PATH f BASE_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR} OUTPUT_VARIABLE _abs)
  if(f MATCHES "^reference/" AND NOT _abs IN_LIST _reference_sources)
    message(FATAL_ERROR "src/${f}: the reference belongs to batchtex_reference (-ffp-contract=off)")
  endif()
endforeach()

set(_objs "")
foreach(t IN LISTS _batchtex_objects)
  list(APPEND _objs $<TARGET_OBJECTS:${t}>)
endforeach()
add_library(batchtex ${_objs})
add_library(batchtex::batchtex ALIAS batchtex)
target_compile_features(batchtex PUBLIC cxx_std_17)
target_include_directories(batchtex
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
         $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(batchtex PRIVATE OpenImageIO::OpenImageIO TBB::tbb ZLIB::ZLIB)
set_target_properties(batchtex PROPERTIES POSITION_INDEPENDENT_CODE ON
  CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON
  VERSION ${PROJECT_VERSION} SOVERSION ${PROJECT_VERSION_MAJOR}.${PROJECT_VERSION_MINOR})

# What the tools, benchmarks and tests link: they also reach the library's internals
# (the kernel tables, the reference), which a shared library hides. So a shared build gives
# them a static copy of the same objects.
if(BUILD_SHARED_LIBS)
  add_library(batchtex_static STATIC ${_objs})
  target_link_libraries(batchtex_static PUBLIC OpenImageIO::OpenImageIO TBB::tbb ZLIB::ZLIB)
  target_include_directories(batchtex_static PUBLIC ${PROJECT_SOURCE_DIR}/include
                             ${PROJECT_BINARY_DIR}/include)
  target_compile_features(batchtex_static PUBLIC cxx_std_17)
  add_library(batchtex_internal ALIAS batchtex_static)
else()
  add_library(batchtex_internal ALIAS batchtex)
endif()
