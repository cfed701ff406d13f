find_package(benchmark CONFIG REQUIRED)
add_executable(batchtex_bench bench_sample.cpp workloads.cpp oiio_texture.cpp)
target_link_libraries(batchtex_bench PRIVATE batchtex::batchtex benchmark::benchmark
  OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
# The roofline probe calls the kernel tables directly.
target_include_directories(batchtex_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)

# LEAN: lobe lookups and the NDF/BRDF kernels (a separate executable: no workload files).
add_executable(batchtex_bench_lean bench_lean.cpp)
target_link_libraries(batchtex_bench_lean PRIVATE batchtex::batchtex benchmark::benchmark batchtex_warnings)
target_include_directories(batchtex_bench_lean PRIVATE ${PROJECT_SOURCE_DIR}/src)
