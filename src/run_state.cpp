#include "hmcrad/run_state.hpp"

#include <algorithm>

namespace hmcrad {

std::uint64_t epoch_end(std::uint64_t done, std::uint64_t total, std::uint64_t epoch_photons) {
  constexpr std::uint64_t kFirstEpoch = 10000, kGrowth = 16;
  const std::uint64_t size = epoch_photons > 0 ? epoch_photons : std::max(kFirstEpoch, done / kGrowth);
  return std::min(total, done + size);
}

}  // namespace hmcrad
