# Fails when a C++ source or header of the project differs from .clang-format: run with
#   cmake -DCLANG_FORMAT=clang-format-14 -DSOURCE_DIR=<repo> -P cmake/check_format.cmake
# Fix with: clang-format-14 -i $(git ls-files '*.cpp' '*.h')
if(NOT CLANG_FORMAT OR CLANG_FORMAT MATCHES "NOTFOUND$")
  message(FATAL_ERROR "clang-format not found (tools/install-deps.sh installs it)")
endif()
file(GLOB_RECURSE files RELATIVE ${SOURCE_DIR}
  ${SOURCE_DIR}/src/*.cpp ${SOURCE_DIR}/src/*.h ${SOURCE_DIR}/include/*.h
  ${SOURCE_DIR}/tools/*.cpp ${SOURCE_DIR}/tools/*.h ${SOURCE_DIR}/bench/*.cpp ${SOURCE_DIR}/bench/*.h
  ${SOURCE_DIR}/tests/*.cpp ${SOURCE_DIR}/tests/*.h)
list(SORT files)
# One clang-format process for every file (a process each took 17 s for 150 files).
execute_process(COMMAND ${CLANG_FORMAT} --dry-run --Werror ${files}
  WORKING_DIRECTORY ${SOURCE_DIR} RESULT_VARIABLE rc OUTPUT_QUIET ERROR_VARIABLE err)
set(bad "")
if(NOT rc EQUAL 0)
  # "FILE:LINE:COL: error: code should be clang-formatted" for each difference.
  string(REGEX MATCHALL "[^\n:]+:[0-9]+:[0-9]+: error" hits "${err}")
  foreach(h IN LISTS hits)
    string(REGEX REPLACE ":[0-9]+:[0-9]+: error$" "" f "${h}")
    list(APPEND bad ${f})
  endforeach()
  list(REMOVE_DUPLICATES bad)
  if(NOT bad)
    message(FATAL_ERROR "clang-format failed (${rc}):\n${err}")
  endif()
endif()
list(LENGTH files n)
if(bad)
  list(LENGTH bad nbad)
  list(JOIN bad "\n  " listing)
  message(FATAL_ERROR "${nbad} of ${n} files differ from .clang-format:\n  ${listing}\n"
    "Fix with: ${CLANG_FORMAT} -i FILE...")
endif()
message(STATUS "format: all ${n} files match .clang-format")
