find_package(doctest CONFIG REQUIRED)
# OpenEXR's own environment-map functions, against which env_exr_test.cpp checks batchtex.
find_package(OpenEXR CONFIG REQUIRED)
find_program(BATCHTEX_MAKETX maketx REQUIRED)

# Every *_test.cpp of the main suite. Each becomes one ctest shard (a process per file, not
# per test case: a process start costs about 0.3 s of CPU, mostly loading OIIO, and 176
# cases paid it 176 times).
set(BATCHTEX_TEST_SOURCES
  footprint_test.cpp
  pyramid_test.cpp
  filter_test.cpp
  hard_input_test.cpp
  hard_input_table_test.cpp
  scene_test.cpp
  io_test.cpp
  kernel_test.cpp
  direction_test.cpp
  hdr_merge_test.cpp
  lean_test.cpp
  leadr_test.cpp
  env_map_test.cpp
  env_convert_test.cpp
  env_sample_test.cpp
  env_exr_test.cpp
  scene_file_test.cpp
  report_test.cpp
  fuzz_replay_test.cpp
  bad_file_test.cpp
  texture_set_test.cpp
  stochastic_test.cpp
  npot_truth_test.cpp
  derivs_test.cpp
  texel_format_test.cpp
  tiled_layout_test.cpp
  tile_cache_test.cpp
  out_of_core_test.cpp
)
# doctest's main, compiled once for both test binaries.
add_library(batchtex_test_main OBJECT test_main.cpp)
target_link_libraries(batchtex_test_main PRIVATE doctest::doctest batchtex_internal batchtex_warnings)

add_executable(batchtex_tests
  ${BATCHTEX_TEST_SOURCES}
  fuzz/fuzz_sample.cpp
  fuzz/fuzz_image.cpp
  fuzz/fuzz_scene.cpp
  fuzz/fuzz_env.cpp
)
target_link_libraries(batchtex_tests PRIVATE batchtex_test_main batchtex_report batchtex_internal doctest::doctest
  OpenImageIO::OpenImageIO OpenEXR::OpenEXR batchtex_warnings)
target_include_directories(batchtex_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
# The headers every test file parses, parsed once.
target_precompile_headers(batchtex_tests PRIVATE
  <OpenImageIO/imageio.h> <algorithm> <filesystem> <fstream> <sstream> <string> <vector>
  "${CMAKE_CURRENT_SOURCE_DIR}/test_util.h")
target_compile_definitions(batchtex_tests PRIVATE
  BATCHTEX_MAKETX="${BATCHTEX_MAKETX}"
  BATCHTEX_CLI="$<TARGET_FILE:batchtex_cli>"
  BATCHTEX_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  BATCHTEX_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BATCHTEX_FUZZ_DIR="${CMAKE_CURRENT_SOURCE_DIR}/fuzz"
  BATCHTEX_SCENES_DIR="${PROJECT_SOURCE_DIR}/tools/scenes")
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)

# The full-size statistical tests (more seeds and samples, doctest suite "full" or
# test::full_size()): opt-in, `ctest -L full`. Every other run excludes them.
set(_skip_full -tse=full)
foreach(src IN LISTS BATCHTEX_TEST_SOURCES)
  get_filename_component(stem ${src} NAME_WE)
  add_test(NAME batchtex_tests.${stem} COMMAND batchtex_tests -sf=*/${src} ${_skip_full})
  set_tests_properties(batchtex_tests.${stem} PROPERTIES LABELS suite TIMEOUT 1200)
endforeach()
# A test case outside the listed files would otherwise never run.
add_test(NAME batchtex_tests.unlisted COMMAND batchtex_tests -sfe=*_test.cpp)
set_tests_properties(batchtex_tests.unlisted PROPERTIES LABELS suite)
add_test(NAME batchtex_tests.full COMMAND batchtex_tests -sf=*/env_sample_test.cpp)
set_tests_properties(batchtex_tests.full PROPERTIES LABELS full TIMEOUT 3600
  ENVIRONMENT BATCHTEX_TEST_FULL=1)

# Many threads on one sampler (and environment distribution, and tile cache) at once: its own small binary,
# so that the ThreadSanitizer stage of tools/test.sh builds only this. The other stages
# run it through ctest too.
# The tile cache's many-threads case (tile_cache_threads_test.cpp) writes its files with OIIO.
add_executable(batchtex_tsan_tests concurrency_test.cpp tile_cache_threads_test.cpp)
target_link_libraries(batchtex_tsan_tests PRIVATE batchtex_test_main batchtex_internal doctest::doctest
  OpenImageIO::OpenImageIO batchtex_warnings)
target_include_directories(batchtex_tsan_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(batchtex_tsan_tests PRIVATE BATCHTEX_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
add_test(NAME batchtex_tsan_tests COMMAND batchtex_tsan_tests)
set_tests_properties(batchtex_tsan_tests PROPERTIES LABELS suite)

# The test cases whose result depends on the ISA that Auto resolves to (doctest suite
# "isa": they sample with the default config and do not loop over supported_isas()
# themselves) run again with BATCHTEX_ISA forced to each lower path, simdjson style. A
# forced ISA at or above the CPU's best repeats the default run, so the binary skips it
# (exit 77, BATCHTEX_TEST_SKIP_BEST).
foreach(isa scalar ${BATCHTEX_BUILT_ISAS})
  add_test(NAME batchtex_tests_isa_${isa} COMMAND batchtex_tests -ts=isa ${_skip_full})
  set_tests_properties(batchtex_tests_isa_${isa} PROPERTIES
    ENVIRONMENT "BATCHTEX_ISA=${isa};BATCHTEX_TEST_SKIP_BEST=1" SKIP_RETURN_CODE 77
    LABELS per_isa TIMEOUT 1200)
endforeach()

# No inline or template code compiled with ISA flags may be shared with other code.
set(_isa_objects "")
foreach(isa IN LISTS BATCHTEX_BUILT_ISAS)
  list(APPEND _isa_objects $<TARGET_OBJECTS:batchtex_kernels_${isa}>)
endforeach()
add_test(NAME batchtex_isa_symbol_guard
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DBASELINE=$<TARGET_OBJECTS:batchtex_core>;$<TARGET_OBJECTS:batchtex_reference>;$<TARGET_OBJECTS:batchtex_report>"
          "-DISA_OBJECTS=${_isa_objects}" -P ${PROJECT_SOURCE_DIR}/cmake/check_isa_objects.cmake)
set_tests_properties(batchtex_isa_symbol_guard PROPERTIES LABELS guard)

# No #include points up the layer table of docs/architecture.md.
add_test(NAME batchtex_layering_guard
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_layers.cmake)
set_tests_properties(batchtex_layering_guard PROPERTIES LABELS guard)

# Every C++ file as .clang-format has it (cmake/check_format.cmake lists the ones that
# differ and the command that fixes them).
find_program(BATCHTEX_CLANG_FORMAT NAMES clang-format-14 clang-format)
add_test(NAME batchtex_format_guard
  COMMAND ${CMAKE_COMMAND} "-DCLANG_FORMAT=${BATCHTEX_CLANG_FORMAT}" -DSOURCE_DIR=${PROJECT_SOURCE_DIR}
          -P ${PROJECT_SOURCE_DIR}/cmake/check_format.cmake)
set_tests_properties(batchtex_format_guard PROPERTIES LABELS guard)

# Install the build, then build and run a find_package(batchtex) consumer against it.
add_test(NAME batchtex_install_consumer
  COMMAND ${CMAKE_COMMAND} -DBATCHTEX_BUILD_DIR=${PROJECT_BINARY_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer -DCONFIG=$<CONFIG>
          "-DGENERATOR=${CMAKE_GENERATOR}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(batchtex_install_consumer PROPERTIES LABELS install TIMEOUT 600)

# Only the public API is default-visible in the library's objects (what a shared build exports).
# Not in sanitizer builds: their instrumentation adds default-visible type descriptors.
if(NOT BATCHTEX_SANITIZE)
  set(_lib_objects $<TARGET_OBJECTS:batchtex_core> $<TARGET_OBJECTS:batchtex_reference> ${_isa_objects})
  add_test(NAME batchtex_export_guard
    COMMAND ${CMAKE_COMMAND} -DREADELF=${CMAKE_READELF} -DCXXFILT=c++filt "-DOBJECTS=${_lib_objects}"
            -DOUT=${CMAKE_CURRENT_BINARY_DIR} -P ${PROJECT_SOURCE_DIR}/cmake/check_exports.cmake)
  set_tests_properties(batchtex_export_guard PROPERTIES LABELS guard)
endif()
