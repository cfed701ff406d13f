find_package(doctest CONFIG REQUIRED)
include(/usr/lib/cmake/doctest/doctest.cmake OPTIONAL RESULT_VARIABLE _doctest_module)
if(NOT _doctest_module)
  include(doctest)
endif()
find_program(BATCHTEX_MAKETX maketx REQUIRED)

add_executable(batchtex_tests
  test_main.cpp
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
  env_map_test.cpp
  env_convert_test.cpp
  env_sample_test.cpp
  scene_file_test.cpp
  report_test.cpp
)
target_link_libraries(batchtex_tests PRIVATE batchtex::batchtex doctest::doctest
  OpenImageIO::OpenImageIO batchtex_warnings)
target_include_directories(batchtex_tests PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_definitions(batchtex_tests PRIVATE
  BATCHTEX_MAKETX="${BATCHTEX_MAKETX}"
  BATCHTEX_CLI="$<TARGET_FILE:batchtex_cli>"
  BATCHTEX_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp"
  BATCHTEX_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  BATCHTEX_SCENES_DIR="${PROJECT_SOURCE_DIR}/tools/scenes")
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)
doctest_discover_tests(batchtex_tests)

# The whole suite again on every code path (simdjson style): BATCHTEX_ISA lowers the ISA
# that Auto picks, so the property tests run on the scalar reference and on each kernel.
foreach(isa scalar sse4 avx2 avx512)
  add_test(NAME batchtex_tests_isa_${isa} COMMAND batchtex_tests)
  set_tests_properties(batchtex_tests_isa_${isa} PROPERTIES ENVIRONMENT BATCHTEX_ISA=${isa}
                       LABELS per_isa)
endforeach()

# No inline or template code compiled with ISA flags may be shared with other code.
set(_isa_objects "")
foreach(isa IN LISTS BATCHTEX_ISAS)
  list(APPEND _isa_objects $<TARGET_OBJECTS:batchtex_kernels_${isa}>)
endforeach()
add_test(NAME batchtex_isa_symbol_guard
  COMMAND ${CMAKE_COMMAND} -DNM=${CMAKE_NM} "-DBASELINE=$<TARGET_OBJECTS:batchtex_core>"
          "-DISA_OBJECTS=${_isa_objects}" -P ${PROJECT_SOURCE_DIR}/cmake/check_isa_objects.cmake)
set_tests_properties(batchtex_isa_symbol_guard PROPERTIES LABELS guard)

# Install the build, then build and run a find_package(batchtex) consumer against it.
add_test(NAME batchtex_install_consumer
  COMMAND ${CMAKE_COMMAND} -DBATCHTEX_BUILD_DIR=${PROJECT_BINARY_DIR}
          -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/consumer -DCONFIG=$<CONFIG>
          "-DGENERATOR=${CMAKE_GENERATOR}"
          -P ${CMAKE_CURRENT_SOURCE_DIR}/consumer/run.cmake)
set_tests_properties(batchtex_install_consumer PROPERTIES LABELS install TIMEOUT 600)
