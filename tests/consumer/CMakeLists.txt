# A project that uses an installed batchtex through find_package (tests/consumer/run.cmake
# installs the build tree, then configures, builds and runs this).
cmake_minimum_required(VERSION 3.25)
project(batchtex_consumer LANGUAGES CXX)

find_package(batchtex 0.1 CONFIG REQUIRED)
message(STATUS "batchtex ${batchtex_VERSION} from ${batchtex_DIR}")

add_executable(batchtex_consumer main.cpp)
target_link_libraries(batchtex_consumer PRIVATE batchtex::batchtex)
