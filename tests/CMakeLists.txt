find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/test_*.cpp is its own GoogleTest program, registered test by test with ctest.
# Tests find the shipped scenes and the built program through these definitions.
file(GLOB HMCRAD_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/test_*.cpp)
foreach(src ${HMCRAD_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE hmcrad_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE
    HMCRAD_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    HMCRAD_BINARY="$<TARGET_FILE:hmcrad>")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()

# Shell-driven end-to-end tests (MPI rank counts, restart, Slurm) live in tests/e2e/*.sh.
file(GLOB HMCRAD_E2E CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/e2e/*.sh)
foreach(script ${HMCRAD_E2E})
  get_filename_component(name ${script} NAME_WE)
  add_test(NAME e2e.${name} COMMAND bash ${script} $<TARGET_FILE:hmcrad> ${PROJECT_SOURCE_DIR})
  set_tests_properties(e2e.${name} PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)
endforeach()

# The Python package's tests (python/tests), with Debian's python3 (numpy, h5py, pytest); tests that
# need result files make them with the built program.
add_test(NAME python.pytest
         COMMAND /usr/bin/python3 -m pytest -q -p no:cacheprovider ${PROJECT_SOURCE_DIR}/python/tests)
set_tests_properties(python.pytest PROPERTIES TIMEOUT 600
                     ENVIRONMENT "HMCRAD_BINARY=$<TARGET_FILE:hmcrad>;HMCRAD_SOURCE_DIR=${PROJECT_SOURCE_DIR}")
