#pragma once
// Errors a user can fix. The message is one line: "FILE:LINE:COLUMN: what is wrong" (or "FILE: ..."
// where no position applies) and the command line turns it into exit code 2 with nothing written.
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>

namespace hmcrad {

class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// "FILE:LINE:COLUMN: message"; line/column 0 are left out.
std::string located(const std::string& file, int line, int column, const std::string& message);

// "; did you mean 'x'?" when one valid name is close to `given`, else "; expected one of: a, b, c".
std::string did_you_mean(std::string_view given, std::span<const std::string_view> valid);

inline constexpr int kExitInputError = 2;
inline constexpr int kExitCheckpointed = 75;  // stopped at a checkpoint on request; resume later

}  // namespace hmcrad
