#include "hmcrad/errors.hpp"

namespace hmcrad {

std::string located(const std::string& file, int line, int column, const std::string& message) {
  std::string where = file;
  if (line > 0) {
    where += ":" + std::to_string(line);
    if (column > 0) where += ":" + std::to_string(column);
  }
  return where + ": " + message;
}

}  // namespace hmcrad
