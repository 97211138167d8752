cmake_minimum_required(VERSION 3.20)
# C is enabled because FindHDF5's C component needs it.
project(hmcrad VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(HMCRAD_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(HMCRAD_TESTS "Build the GoogleTest suite" ON)
option(HMCRAD_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)

find_package(MPI REQUIRED COMPONENTS CXX)
find_package(embree 3 REQUIRED)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenEXR 3 REQUIRED)
find_package(cereal REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(assimp REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)

add_compile_options(-Wall -Wextra)
if(HMCRAD_SANITIZE)
  # Undefined behaviour stops the program (a test or fuzz run fails) instead of printing and going on.
  add_compile_options(-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(HMCRAD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HMCRAD_FUZZ needs clang (the sanitize preset sets it)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link)  # coverage for libFuzzer, in the library as well
endif()

# One library holds every concept (one .cpp per header); the executables are thin.
file(GLOB HMCRAD_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cpp ${PROJECT_SOURCE_DIR}/src/io/*.cpp)
add_library(hmcrad_core STATIC ${HMCRAD_SOURCES})
target_include_directories(hmcrad_core PUBLIC ${PROJECT_SOURCE_DIR}/include ${RANDOM123_INCLUDE_DIR}
                                              ${PROJECT_BINARY_DIR}/generated)
target_link_libraries(hmcrad_core PUBLIC MPI::MPI_CXX embree hdf5::hdf5 OpenEXR::OpenEXR cereal::cereal
                                         tomlplusplus::tomlplusplus CLI11::CLI11 PNG::PNG assimp::assimp
                                         OpenSSL::Crypto)
configure_file(${PROJECT_SOURCE_DIR}/include/hmcrad/version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/hmcrad/version.hpp @ONLY)

file(GLOB HMCRAD_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.cpp)
add_executable(hmcrad ${HMCRAD_CLI_SOURCES})
target_link_libraries(hmcrad PRIVATE hmcrad_core)

# Benchmarks print figures; they are programs, never timed tests.
file(GLOB HMCRAD_BENCH_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/bench/*.cpp)
foreach(src ${HMCRAD_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE hmcrad_core)
endforeach()

if(HMCRAD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  if(HMCRAD_FUZZ)
    add_subdirectory(tests/fuzz)
  endif()
endif()
