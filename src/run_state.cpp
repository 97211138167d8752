#include "hmcrad/run_state.hpp"

#include <algorithm>

namespace hmcrad {

std::uint64_t next_measure_point(std::uint64_t done) {
  for (std::uint64_t decade = 1000;; decade *= 10)
    for (std::uint64_t mantissa : {1, 2, 3, 5})
      if (mantissa * decade > done) return mantissa * decade;
}

std::size_t nodes_started_before(const Forest& forest, std::uint64_t done) {
  // Nodes are appended with the photon count of their split, which never decreases: a binary search.
  std::size_t lo = 0, hi = forest.size();
  while (lo < hi) {
    const std::size_t mid = lo + (hi - lo) / 2;
    if (forest.start_photon(NodeId(mid)) < done) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}

std::uint64_t epoch_end(std::uint64_t done, std::uint64_t total, std::uint64_t epoch_photons, const Forest& forest) {
  constexpr std::uint64_t kFirstEpoch = 10000, kGrowth = 16;
  if (epoch_photons > 0) return std::min(total, done + epoch_photons);
  // At least kEpochPhotonsPerNode photons per node: an epoch's exchange and decision cost about a row
  // per node, its tracing a photon's time per photon, so this bounds the exchange's share of an epoch
  // on a large forest (docs/performance.md, "Epochs bounded by the forest").
  const std::uint64_t size =
      std::max({kFirstEpoch, done / kGrowth, kEpochPhotonsPerNode * std::uint64_t(nodes_started_before(forest, done))});
  return std::min({total, done + size, next_measure_point(done)});
}

}  // namespace hmcrad
