# libFuzzer targets (configure with clang and HMCRAD_FUZZ=ON: the "sanitize" preset). Each runs under
# ctest as fuzz.NAME: first every input in regressions/NAME/ (crashes found before), then a bounded
# run from the seed corpus corpus/NAME/ (HMCRAD_FUZZ_SECONDS, default 60, per target).
file(GLOB HMCRAD_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp)
foreach(src ${HMCRAD_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  string(REPLACE "fuzz_" "" short ${name})
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE hmcrad_core)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  add_test(NAME fuzz.${short}
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:${name}> ${CMAKE_CURRENT_SOURCE_DIR} ${short})
  set_tests_properties(fuzz.${short} PROPERTIES TIMEOUT 600 LABELS fuzz)
endforeach()
