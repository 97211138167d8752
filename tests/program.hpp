#pragma once
// For tests that drive the built program: where it and the source tree are, and a shell runner.
#include <sys/wait.h>

#include <cstdlib>
#include <string>

namespace hmcrad::test_support {

inline const std::string kBinary = HMCRAD_BINARY;
inline const std::string kSource = HMCRAD_SOURCE_DIR;

// Runs a shell command; returns its exit code (-1 if it did not exit normally).
inline int shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace hmcrad::test_support
