#pragma once
// Errors a user can fix. The message is one line: "FILE:LINE:COLUMN: what is wrong" (or "FILE: ..."
// where no position applies) and the command line turns it into exit code 2 with nothing written.
#include <stdexcept>
#include <string>

namespace hmcrad {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "FILE:LINE:COLUMN: message"; line/column 0 are left out.
std::string located(const std::string& file, int line, int column, const std::string& message);

inline constexpr int kExitInputError = 2;
inline constexpr int kExitCheckpointed = 75;  // stopped at a checkpoint on request; resume later

}  // namespace hmcrad
