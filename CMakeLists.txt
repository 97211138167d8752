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

find_package(MPI REQUIRED COMPONENTS C)  # the C API only: no libmpi_cxx to load at start-up
find_package(embree 3 REQUIRED)
# HDF5 is linked statically where the static library exists (Debian's libhdf5-dev ships it): the shared
# one pulls in libcurl for its S3 driver, and with it 36 more libraries that every run spent start-up
# time loading and relocating. --as-needed then keeps only the libraries the program calls.
option(HMCRAD_STATIC_HDF5 "Link HDF5 statically (no libcurl and its dependencies at start-up)" ON)
set(HDF5_USE_STATIC_LIBRARIES ${HMCRAD_STATIC_HDF5})
# FindHDF5 caches what it found: a build folder configured before (or with the option flipped) would
# keep the other kind of library, so a cached choice that disagrees with the option is forgotten.
if(DEFINED CACHE{HDF5_C_LIBRARY_hdf5})
  if((HMCRAD_STATIC_HDF5 AND NOT HDF5_C_LIBRARY_hdf5 MATCHES "\\.a$") OR
     (NOT HMCRAD_STATIC_HDF5 AND HDF5_C_LIBRARY_hdf5 MATCHES "\\.a$"))
    get_cmake_property(hmcrad_cached CACHE_VARIABLES)
    foreach(v IN LISTS hmcrad_cached)
      if(v MATCHES "^HDF5_")
        unset(${v} CACHE)
      endif()
    endforeach()
  endif()
endif()
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenEXR 3 REQUIRED)
find_package(cereal REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PNG REQUIRED)
find_package(assimp REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_path(RANDOM123_INCLUDE_DIR Random123/philox.h REQUIRED)
include(GNUInstallDirs)

add_compile_options(-Wall -Wextra)
add_link_options(LINKER:--as-needed)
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
add_library(hmcrad::core ALIAS hmcrad_core)
set_target_properties(hmcrad_core PROPERTIES EXPORT_NAME core)
target_include_directories(hmcrad_core PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include>
                                              $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>
                                              $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                              ${RANDOM123_INCLUDE_DIR})
target_link_libraries(hmcrad_core PUBLIC MPI::MPI_C embree hdf5::hdf5 OpenEXR::OpenEXR cereal::cereal
                                         tomlplusplus::tomlplusplus CLI11::CLI11 PNG::PNG OpenSSL::Crypto
                                         ${CMAKE_DL_LIBS})

# The mesh importer (assimp) is a module of its own, loaded by read_mesh_file on first use (see
# include/hmcrad/mesh_importer.hpp): runs without meshes never load assimp. It sits next to the program
# in the build tree and in ${CMAKE_INSTALL_LIBDIR}/hmcrad when installed.
add_library(hmcrad_assimp MODULE ${PROJECT_SOURCE_DIR}/src/importer/assimp_importer.cpp)
set_target_properties(hmcrad_assimp PROPERTIES PREFIX "" LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}
                                               CXX_VISIBILITY_PRESET hidden VISIBILITY_INLINES_HIDDEN ON)
target_include_directories(hmcrad_assimp PRIVATE ${PROJECT_SOURCE_DIR}/include)
target_link_libraries(hmcrad_assimp PRIVATE assimp::assimp)
add_dependencies(hmcrad_core hmcrad_assimp)  # whatever links the library can import meshes
file(RELATIVE_PATH HMCRAD_IMPORTER_FROM_BINDIR ${CMAKE_INSTALL_FULL_BINDIR} ${CMAKE_INSTALL_FULL_LIBDIR}/hmcrad)
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/mesh.cpp PROPERTIES
                            COMPILE_DEFINITIONS HMCRAD_IMPORTER_FROM_BINDIR="${HMCRAD_IMPORTER_FROM_BINDIR}")
if(HMCRAD_STATIC_HDF5)
  # The static archive's own dependencies (szip, zlib, ...), which the imported target leaves out.
  target_link_libraries(hmcrad_core PUBLIC ${HDF5_C_LIBRARIES})
endif()
configure_file(${PROJECT_SOURCE_DIR}/include/hmcrad/version.hpp.in
               ${PROJECT_BINARY_DIR}/generated/hmcrad/version.hpp @ONLY)
# The source revision is taken at every build (not only at configure time); only src/provenance.cpp sees it.
add_custom_target(hmcrad_revision
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DFALLBACK=${PROJECT_VERSION}-unknown
          -DOUT=${PROJECT_BINARY_DIR}/generated/hmcrad/revision.hpp -P ${PROJECT_SOURCE_DIR}/cmake/revision.cmake
  BYPRODUCTS ${PROJECT_BINARY_DIR}/generated/hmcrad/revision.hpp
  COMMENT "Source revision")
add_dependencies(hmcrad_core hmcrad_revision)

# The viewer's page (viewer/) and three.js from npm (scripts/install-deps.sh runs npm ci in viewer/)
# are compiled into the program, so `hmcrad view` needs nothing at run time.
set(HMCRAD_THREE_JS ${PROJECT_SOURCE_DIR}/viewer/node_modules/three/build/three.min.js)
set(HMCRAD_VIEW_DEPS ${PROJECT_SOURCE_DIR}/viewer/index.html ${PROJECT_SOURCE_DIR}/viewer/viewer.js
                     ${PROJECT_SOURCE_DIR}/cmake/embed.cmake)
if(EXISTS ${HMCRAD_THREE_JS})
  list(APPEND HMCRAD_VIEW_DEPS ${HMCRAD_THREE_JS})
else()
  message(WARNING "three.js not found (${HMCRAD_THREE_JS}): 'hmcrad view' will refuse to run; "
                  "run scripts/install-deps.sh and configure again")
endif()
add_custom_command(OUTPUT ${PROJECT_BINARY_DIR}/generated/view_assets.cpp
  COMMAND ${CMAKE_COMMAND} -DOUT=${PROJECT_BINARY_DIR}/generated/view_assets.cpp -DTHREE=${HMCRAD_THREE_JS}
          -DSOURCE=${PROJECT_SOURCE_DIR}/viewer -P ${PROJECT_SOURCE_DIR}/cmake/embed.cmake
  DEPENDS ${HMCRAD_VIEW_DEPS}
  COMMENT "Viewer page and three.js")

file(GLOB HMCRAD_CLI_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/cli/*.cpp)
add_executable(hmcrad ${HMCRAD_CLI_SOURCES} ${PROJECT_BINARY_DIR}/generated/view_assets.cpp)
target_include_directories(hmcrad PRIVATE ${PROJECT_SOURCE_DIR}/src/cli)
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

include(cmake/install.cmake)
