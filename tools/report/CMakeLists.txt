# The report harness: scenes, scene files, the scene runner, the truth, metrics, the LEAN
# scene. Not installed; the command, the benchmarks and the tests link it.
add_library(batchtex_report STATIC
  ground_plane.cpp
  geometry.cpp
  plane.cpp
  sphere.cpp
  screen_quad.cpp
  procedural.cpp
  scene_file.cpp
  scene_run.cpp
  scene_lean.cpp
  scene_ibl.cpp
  lean_scene.cpp
  leadr_scene.cpp
  metrics.cpp
  truth.cpp
  pixel_filter.cpp
)
target_include_directories(batchtex_report PUBLIC ${PROJECT_SOURCE_DIR}/tools
  PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(batchtex_report PUBLIC batchtex_internal
  PRIVATE TBB::tbb nlohmann_json::nlohmann_json batchtex_warnings)
set_target_properties(batchtex_report PROPERTIES POSITION_INDEPENDENT_CODE ON)
# The truth is an oracle like the reference: no FP contraction.
set_source_files_properties(truth.cpp pixel_filter.cpp PROPERTIES COMPILE_OPTIONS "-ffp-contract=off")

if(BATCHTEX_BUILD_TOOLS OR BATCHTEX_BUILD_BENCH)
  # The OpenImageIO TextureSystem adapter, one copy for the benchmark and
  # `batchtex report --compare oiio`.
  add_library(batchtex_oiio_texture STATIC oiio_texture.cpp)
  target_include_directories(batchtex_oiio_texture PUBLIC ${PROJECT_SOURCE_DIR}/tools)
  target_link_libraries(batchtex_oiio_texture PUBLIC batchtex_internal
    PRIVATE OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
endif()
