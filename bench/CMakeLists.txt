find_package(benchmark CONFIG REQUIRED)
add_executable(batchtex_bench bench_sample.cpp workloads.cpp oiio_texture.cpp bench_env.cpp)
target_link_libraries(batchtex_bench PRIVATE batchtex::batchtex benchmark::benchmark
  OpenImageIO::OpenImageIO OpenImageIO::OpenImageIO_Util batchtex_warnings)
# The roofline probe calls the kernel tables directly.
target_include_directories(batchtex_bench PRIVATE ${PROJECT_SOURCE_DIR}/src)
