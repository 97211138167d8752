#include "hmcrad/run_state.hpp"

#include <algorithm>

namespace hmcrad {

std::uint64_t next_measure_point(std::uint64_t done) {
  for (std::uint64_t decade = 1000;; decade *= 10)
    for (std::uint64_t mantissa : {1, 2, 3, 5})
      if (mantissa * decade > done) return mantissa * decade;
}

std::uint64_t epoch_end(std::uint64_t done, std::uint64_t total, std::uint64_t epoch_photons) {
  constexpr std::uint64_t kFirstEpoch = 10000, kGrowth = 16;
  if (epoch_photons > 0) return std::min(total, done + epoch_photons);
  const std::uint64_t size = std::max(kFirstEpoch, done / kGrowth);
  return std::min({total, done + size, next_measure_point(done)});
}

}  // namespace hmcrad
