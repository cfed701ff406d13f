# Install + find_package test. Run as
#   cmake -DBATCHTEX_BUILD_DIR=<batchtex build dir> -DWORK_DIR=<scratch dir>
#         [-DCONFIG=<build config>] [-DGENERATOR=<generator>] -P run.cmake
# Installs the build into WORK_DIR/prefix, configures tests/consumer against that prefix
# only (in WORK_DIR/build), builds it and runs it. Any failure is a FATAL_ERROR.
cmake_minimum_required(VERSION 3.25)

foreach(_var BATCHTEX_BUILD_DIR WORK_DIR)
  if(NOT DEFINED ${_var} OR "${${_var}}" STREQUAL "")
    message(FATAL_ERROR "run.cmake: pass -D${_var}=...")
  endif()
endforeach()
if(NOT EXISTS "${BATCHTEX_BUILD_DIR}/CMakeCache.txt")
  message(FATAL_ERROR "run.cmake: ${BATCHTEX_BUILD_DIR} is not a configured build directory")
endif()

set(_prefix "${WORK_DIR}/prefix")
set(_build "${WORK_DIR}/build")
set(_source "${CMAKE_CURRENT_LIST_DIR}")
file(REMOVE_RECURSE "${_prefix}" "${_build}")
file(MAKE_DIRECTORY "${WORK_DIR}")

set(_config_args "")
set(_build_type_args "")
if(DEFINED CONFIG AND NOT "${CONFIG}" STREQUAL "")
  set(_config_args --config "${CONFIG}")
  set(_build_type_args "-DCMAKE_BUILD_TYPE=${CONFIG}")
endif()
set(_generator_args "")
if(DEFINED GENERATOR AND NOT "${GENERATOR}" STREQUAL "")
  set(_generator_args -G "${GENERATOR}")
endif()

# Runs a command; FATAL_ERROR with its output unless it exits with 0.
function(run_step _what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE _rc OUTPUT_VARIABLE _out
                  ERROR_VARIABLE _out)
  if(NOT _rc STREQUAL "0")
    list(JOIN ARGN " " _cmd)
    message(FATAL_ERROR "consumer test: ${_what} failed (${_rc})\n  ${_cmd}\n${_out}")
  endif()
  message(STATUS "consumer test: ${_what}: ok")
  set(_step_output "${_out}" PARENT_SCOPE)
endfunction()

run_step("install" "${CMAKE_COMMAND}" --install "${BATCHTEX_BUILD_DIR}" --prefix "${_prefix}"
         ${_config_args})
if(NOT EXISTS "${_prefix}/include/batchtex/version.h")
  message(FATAL_ERROR "consumer test: install did not put include/batchtex/version.h in ${_prefix}")
endif()

# Only the install prefix may provide batchtex: no package registries.
run_step("configure" "${CMAKE_COMMAND}" -S "${_source}" -B "${_build}" ${_generator_args}
         "-DCMAKE_PREFIX_PATH=${_prefix}" ${_build_type_args}
         -DCMAKE_FIND_USE_PACKAGE_REGISTRY=OFF -DCMAKE_FIND_USE_SYSTEM_PACKAGE_REGISTRY=OFF)

# The package really came from the prefix, not from the build tree or elsewhere.
file(STRINGS "${_build}/CMakeCache.txt" _dir_line REGEX "^batchtex_DIR:")
string(REGEX REPLACE "^batchtex_DIR:[A-Z]+=" "" _found_dir "${_dir_line}")
file(REAL_PATH "${_prefix}" _real_prefix)
if(_found_dir STREQUAL "" OR NOT EXISTS "${_found_dir}")
  message(FATAL_ERROR "consumer test: batchtex_DIR not set by find_package")
endif()
file(REAL_PATH "${_found_dir}" _real_found)
string(FIND "${_real_found}/" "${_real_prefix}/" _pos)
if(NOT _pos EQUAL 0)
  message(FATAL_ERROR "consumer test: batchtex was found in ${_found_dir}, not under ${_prefix}")
endif()

run_step("build" "${CMAKE_COMMAND}" --build "${_build}" ${_config_args})

set(_exe "")
foreach(_cand "${_build}/batchtex_consumer" "${_build}/${CONFIG}/batchtex_consumer"
        "${_build}/batchtex_consumer.exe" "${_build}/${CONFIG}/batchtex_consumer.exe")
  if(EXISTS "${_cand}" AND NOT IS_DIRECTORY "${_cand}")
    set(_exe "${_cand}")
    break()
  endif()
endforeach()
if(_exe STREQUAL "")
  message(FATAL_ERROR "consumer test: the built batchtex_consumer was not found in ${_build}")
endif()
run_step("run" "${_exe}")
message(STATUS "consumer test: ${_step_output}")

# The same program through pkg-config (batchtex.pc), compiled by hand.
find_program(_pkg_config NAMES pkg-config pkgconf REQUIRED)
set(ENV{PKG_CONFIG_PATH} "${_prefix}/lib/pkgconfig:${_prefix}/lib/x86_64-linux-gnu/pkgconfig")
run_step("pkg-config" "${_pkg_config}" --static --cflags --libs batchtex)
string(STRIP "${_step_output}" _pc_flags)
separate_arguments(_pc_flags UNIX_COMMAND "${_pc_flags}")
run_step("pkg-config build" c++ "${_source}/main.cpp" -o "${WORK_DIR}/batchtex_consumer_pc" ${_pc_flags})
run_step("pkg-config run" "${WORK_DIR}/batchtex_consumer_pc")
