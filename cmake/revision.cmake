# Writes OUT (a header with the source revision, `git describe --always --dirty`) only when it changed,
# so that every build records the revision it was built from and rebuilds nothing when it did not move.
# Run as: cmake -DSOURCE_DIR=... -DOUT=... -DFALLBACK=... -P revision.cmake
execute_process(COMMAND git -C "${SOURCE_DIR}" describe --always --dirty --tags
                OUTPUT_VARIABLE rev OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET RESULT_VARIABLE rc)
if(NOT rc EQUAL 0 OR rev STREQUAL "")
  set(rev "${FALLBACK}")
endif()
set(text "#pragma once\n// Generated at build time by cmake/revision.cmake.\nnamespace hmcrad {\ninline constexpr const char* kSourceRevision = \"${rev}\";\n}\n")
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUT}" "${text}")
endif()
