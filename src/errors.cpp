#include "hmcrad/errors.hpp"

#include <algorithm>
#include <limits>
#include <vector>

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

namespace hmcrad {

namespace {

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t substitute = diagonal + (a[i - 1] == b[j - 1] ? 0 : 1);
      diagonal = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, substitute});
    }
  }
  return row[b.size()];
}

}  // namespace

std::string did_you_mean(std::string_view given, std::span<const std::string_view> valid) {
  std::string_view best;
  std::size_t best_distance = std::numeric_limits<std::size_t>::max();
  for (std::string_view v : valid) {
    const std::size_t d = edit_distance(given, v);
    if (d < best_distance) best = v, best_distance = d;
  }
  // Allow about one typo per three letters; a short key is too easily "close" to anything.
  if (best_distance <= std::max<std::size_t>(1, given.size() / 3)) return "; did you mean '" + std::string(best) + "'?";
  std::string list;
  for (std::string_view k : valid) list += (list.empty() ? "" : ", ") + std::string(k);
  return "; expected one of: " + list;
}

}  // namespace hmcrad
