cmake_minimum_required(VERSION 3.25)
# Fails if the library's objects give default visibility to anything but the public API:
# the internals (batchtex::detail, reference, base, fpm ... : a lower-case namespace below
# batchtex) must stay hidden, so that a shared build exports only what include/batchtex/
# marks BATCHTEX_API. Symbols outside namespace batchtex are not ours to police: template
# instantiations of the standard library and OIIO keep their namespaces' default
# visibility.
# Usage: cmake -DREADELF=readelf -DCXXFILT=c++filt "-DOBJECTS=a.o;b.o" -DOUT=dir -P this
set(names "")
set(api 0)
foreach(obj IN LISTS OBJECTS)
  execute_process(COMMAND ${READELF} -sW ${obj} OUTPUT_VARIABLE text RESULT_VARIABLE rc)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "readelf failed on ${obj}")
  endif()
  string(REGEX MATCHALL "[^\n]+" lines "${text}")
  foreach(line IN LISTS lines)
    # Num: Value Size Type Bind Vis Ndx Name
    if(line MATCHES "^ *[0-9]+: [0-9a-f]+ +[0-9]+ [A-Z_]+ +(GLOBAL|WEAK|UNIQUE) +(DEFAULT|PROTECTED) +([0-9]+|COM) (.+)$")
      list(APPEND names "${CMAKE_MATCH_4}")
    endif()
  endforeach()
endforeach()
list(REMOVE_DUPLICATES names)
string(REPLACE ";" "\n" joined "${names}")
file(WRITE ${OUT}/exported_symbols.txt "${joined}\n")
execute_process(COMMAND ${CXXFILT} INPUT_FILE ${OUT}/exported_symbols.txt
                OUTPUT_VARIABLE demangled RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "c++filt failed")
endif()
string(REGEX MATCHALL "[^\n]+" demangled "${demangled}")
set(bad "")
foreach(sym IN LISTS demangled)
  string(REGEX REPLACE "^(typeinfo name for |typeinfo for |vtable for |VTT for |guard variable for )" "" core "${sym}")
  # The name's own scope: drop a leading return type of a template instantiation.
  string(REGEX REPLACE "^[^:(<]+ (batchtex::|std::|__gnu_cxx::)" "\\1" core "${core}")
  if(core MATCHES "^batchtex::[a-z_][a-z0-9_]*::" OR core MATCHES "^batchtex::.*\\(anonymous namespace\\)")
    list(APPEND bad "${sym}")
  elseif(core MATCHES "^batchtex::")
    math(EXPR api "${api} + 1")
  endif()
endforeach()
list(LENGTH bad nbad)
if(nbad GREATER 0)
  list(SUBLIST bad 0 40 shown)
  string(REPLACE ";" "\n  " shown "${shown}")
  message(FATAL_ERROR "${nbad} internal symbols have default visibility (the first 40):\n  ${shown}")
endif()
if(api LESS 20)
  message(FATAL_ERROR "only ${api} public symbols are exported: is BATCHTEX_API empty?")
endif()
message(STATUS "${api} public symbols exported, no internal one")
