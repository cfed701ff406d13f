# libFuzzer targets (clang only), built in the sanitizer build (cmake --preset asan &&
# cmake --build --preset asan), run by tools/fuzz.sh SECONDS. The entry functions are also compiled into batchtex_tests, which
# replays the checked-in corpora and regressions with any compiler.
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "BATCHTEX_FUZZ=ON needs clang (-DCMAKE_CXX_COMPILER=clang++-14): libFuzzer is clang's")
endif()
foreach(target sample image scene env)
  add_executable(batchtex_fuzz_${target} fuzz_main.cpp fuzz_${target}.cpp)
  target_compile_definitions(batchtex_fuzz_${target} PRIVATE BATCHTEX_FUZZ_ENTRY=${target}_input)
  target_link_libraries(batchtex_fuzz_${target} PRIVATE batchtex_report batchtex_internal)
  target_link_options(batchtex_fuzz_${target} PRIVATE -fsanitize=fuzzer)
endforeach()
