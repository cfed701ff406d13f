find_package(benchmark CONFIG REQUIRED)
add_executable(batchtex_bench
  bench_sample.cpp
  bench_formats.cpp
  workloads.cpp
  bench_env.cpp
  bench_env_lookup.cpp
  env_workloads.cpp
  bench_calls.cpp
)
target_link_libraries(batchtex_bench PRIVATE batchtex_report batchtex_internal batchtex_oiio_texture benchmark::benchmark
  OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
# The roofline probe calls the kernel tables directly.
target_include_directories(batchtex_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)
# The hard/ cases run the hard-input table the tests check (tests/hard_inputs_table.h).
target_include_directories(batchtex_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# One ground-plane call for instruction counts under callgrind (see ground_once.cpp).
add_executable(batchtex_ground_once ground_once.cpp workloads.cpp)
target_link_libraries(batchtex_ground_once PRIVATE batchtex_report batchtex_internal batchtex_oiio_texture
  OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
target_include_directories(batchtex_ground_once PRIVATE ${PROJECT_SOURCE_DIR}/src)

# One environment lookup or sampling call for instruction counts (see env_once.cpp).
add_executable(batchtex_env_once env_once.cpp env_workloads.cpp)
target_link_libraries(batchtex_env_once PRIVATE batchtex_report batchtex_internal batchtex_warnings)
target_include_directories(batchtex_env_once PRIVATE ${PROJECT_SOURCE_DIR}/src)

# One texture-set call for instruction counts (see set_once.cpp).
add_executable(batchtex_set_once set_once.cpp set_workload.cpp)
target_link_libraries(batchtex_set_once PRIVATE batchtex_report batchtex_internal batchtex_warnings)
target_include_directories(batchtex_set_once PRIVATE ${PROJECT_SOURCE_DIR}/src)

# LEAN: lobe lookups and the NDF/BRDF kernels (a separate executable: no workload files).
add_executable(batchtex_bench_lean bench_lean.cpp)
target_link_libraries(batchtex_bench_lean PRIVATE batchtex_report batchtex_internal benchmark::benchmark batchtex_warnings)
target_include_directories(batchtex_bench_lean PRIVATE ${PROJECT_SOURCE_DIR}/src)

# Texture sets: what mixing textures in one batch costs.
add_executable(batchtex_bench_sets bench_texture_set.cpp set_workload.cpp)
target_link_libraries(batchtex_bench_sets PRIVATE batchtex_report batchtex_internal benchmark::benchmark batchtex_warnings)
target_include_directories(batchtex_bench_sets PRIVATE ${PROJECT_SOURCE_DIR}/src)
# Stochastic filtering: exact against K = 1, 4, 16 draws per request, per ISA.
add_executable(batchtex_bench_stochastic bench_stochastic.cpp)
target_link_libraries(batchtex_bench_stochastic PRIVATE batchtex_report batchtex_internal benchmark::benchmark batchtex_warnings)
# Derivatives of the result (dresultds, dresultdt): each filter with and without, beside OIIO.
add_executable(batchtex_bench_derivs bench_derivs.cpp)
target_link_libraries(batchtex_bench_derivs PRIVATE batchtex_report batchtex_internal batchtex_oiio_texture benchmark::benchmark
  OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
# Out of core: the tile cache against OIIO's TextureSystem at the same memory cap.
add_executable(batchtex_bench_ooc bench_out_of_core.cpp workloads.cpp)
target_link_libraries(batchtex_bench_ooc PRIVATE batchtex_report batchtex_internal batchtex_oiio_texture benchmark::benchmark
  OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
# The distinct-tile count uses the library's tile footprints (src/tile_footprint.h).
target_include_directories(batchtex_bench_ooc PRIVATE ${PROJECT_SOURCE_DIR}/src)
# The tile cache: tile-by-tile reads against load_texture, warm acquires, a thrashing cap.
add_executable(batchtex_bench_tile_cache bench_tile_cache.cpp)
target_link_libraries(batchtex_bench_tile_cache PRIVATE batchtex_internal benchmark::benchmark
  OpenImageIO::OpenImageIO batchtex_warnings)
target_include_directories(batchtex_bench_tile_cache PRIVATE ${PROJECT_SOURCE_DIR}/src)
