add_executable(batchtex_cli
  main.cpp
  cli.cpp
  cmd_sample.cpp
  cmd_info.cpp
  cmd_scene.cpp
  cmd_report.cpp
  report_out.cpp
  cmd_hdrmerge.cpp
  cmd_lean.cpp
  cmd_leadr.cpp
  cmd_envconvert.cpp
  cmd_envsky.cpp
  cmd_envview.cpp
  cmd_env.cpp
)
# The timer (cli.h) and cmd_env.cpp's uniforms come from src/base/.
target_include_directories(batchtex_cli PRIVATE ${PROJECT_SOURCE_DIR}/src)
set_target_properties(batchtex_cli PROPERTIES OUTPUT_NAME batchtex)
target_link_libraries(batchtex_cli PRIVATE batchtex_report batchtex_internal batchtex_oiio_texture
  OpenImageIO::OpenImageIO batchtex_warnings)
install(TARGETS batchtex_cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
