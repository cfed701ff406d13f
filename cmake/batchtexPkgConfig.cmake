# batchtex.pc beside the CMake package, for builds that use pkg-config:
#   pkg-config --cflags --libs --static batchtex
# The prefix is found from the .pc file's own place, so an install moved with
# `cmake --install --prefix` stays right.
file(RELATIVE_PATH _batchtex_pc_to_prefix "/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/")
string(REGEX REPLACE "/$" "" _batchtex_pc_to_prefix "${_batchtex_pc_to_prefix}")
configure_file(${PROJECT_SOURCE_DIR}/cmake/batchtex.pc.in ${PROJECT_BINARY_DIR}/batchtex.pc @ONLY)
install(FILES ${PROJECT_BINARY_DIR}/batchtex.pc DESTINATION ${CMAKE_INSTALL_LIBDIR}/pkgconfig)
