# A program built against an installed hmcrad (tests/e2e/install.sh): find_package(hmcrad) and hmcrad::core.
cmake_minimum_required(VERSION 3.20)
project(hmcrad_consumer LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
find_package(hmcrad 0.1 REQUIRED)
add_executable(consumer consumer.cpp)
target_link_libraries(consumer PRIVATE hmcrad::core)
