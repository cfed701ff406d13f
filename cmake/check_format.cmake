# Fails when a C++ source or header of the project differs from .clang-format: run with
#   cmake -DCLANG_FORMAT=clang-format-14 -DSOURCE_DIR=<repo> -P cmake/check_format.cmake
# Fix with: clang-format-14 -i $(git ls-files '*.cpp' '*.h')
if(NOT CLANG_FORMAT)
  message(FATAL_ERROR "clang-format not found (tools/install-deps.sh installs it)")
endif()
file(GLOB_RECURSE files RELATIVE ${SOURCE_DIR}
  ${SOURCE_DIR}/src/*.cpp ${SOURCE_DIR}/src/*.h ${SOURCE_DIR}/include/*.h
  ${SOURCE_DIR}/tools/*.cpp ${SOURCE_DIR}/tools/*.h ${SOURCE_DIR}/bench/*.cpp ${SOURCE_DIR}/bench/*.h
  ${SOURCE_DIR}/tests/*.cpp ${SOURCE_DIR}/tests/*.h)
list(SORT files)
set(bad "")
foreach(f IN LISTS files)
  execute_process(COMMAND ${CLANG_FORMAT} --dry-run --Werror ${f}
    WORKING_DIRECTORY ${SOURCE_DIR} RESULT_VARIABLE rc OUTPUT_QUIET ERROR_QUIET)
  if(NOT rc EQUAL 0)
    list(APPEND bad ${f})
  endif()
endforeach()
list(LENGTH files n)
if(bad)
  list(LENGTH bad nbad)
  list(JOIN bad "\n  " listing)
  message(FATAL_ERROR "${nbad} of ${n} files differ from .clang-format:\n  ${listing}\n"
    "Fix with: ${CLANG_FORMAT} -i FILE...")
endif()
message(STATUS "format: all ${n} files match .clang-format")
