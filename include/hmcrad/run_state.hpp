#pragma once
// Everything a run has computed so far: the forest and its statistics, the photons and epochs done, the
// energy bookkeeping, the refinement report and the per-epoch history. A checkpoint stores exactly this;
// with counter-based random numbers there is no generator state to save.
#include <cstdint>
#include <vector>

#include "hmcrad/quadtree.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/statistics.hpp"
#include "hmcrad/trace_stats.hpp"

namespace hmcrad {

struct EpochRecord {
  std::uint64_t photons = 0;  // global photons done at the end of the epoch
  std::uint64_t leaves = 0;   // current nodes after the epoch's splits
  std::uint64_t nodes = 0;
  std::uint64_t splits = 0;
  double seconds = 0;         // wall time since the run started (not part of the bit-identical result)
  double error = -1;          // relative RMS error against --reference (constant), -1 when not measured
  double error_interpolated = -1;
};

struct RunState {
  Forest forest;                // the structure (every rank)
  NodeStatistics statistics;    // the counts (root; the other ranks leave it empty)
  std::uint64_t photons_done = 0;
  std::uint64_t epochs_done = 0;
  ExactStats stats;
  RefineReport refine;
  std::vector<EpochRecord> history;
  double seconds = 0;  // wall time spent, summed over resumed segments

  // Where the root's time between epochs went, and what it moved (summed over resumed segments):
  // reduce (including waiting for the slowest rank), decide (criteria), broadcast (and applying splits).
  double reduce_seconds = 0, decide_seconds = 0, broadcast_seconds = 0;
  std::uint64_t bytes_reduced = 0, bytes_broadcast = 0;
};

// Photon counts 1, 2, 3, 5 x 10^k (k >= 3): where a run measures its error against a reference, and
// where automatic epochs end, so any run is also, exactly, every shorter run of those budgets.
std::uint64_t next_measure_point(std::uint64_t done);

// Photons per node of the forest an automatic epoch has at least (run_state.cpp, epoch_end).
inline constexpr std::uint64_t kEpochPhotonsPerNode = 4;

// The forest's nodes that existed before photon `done` (started before it): the same before and after
// the splits made at `done`, and in a checkpoint written there.
std::size_t nodes_started_before(const Forest& forest, std::uint64_t done);

// The photon count at which the epoch starting at `done` ends. Fixed epochs when epoch_photons > 0;
// otherwise epochs grow with the run (max(10^4, done/16, kEpochPhotonsPerNode x the nodes started
// before `done`), cut at the measure points) so decisions are frequent early, when nodes are few, and
// the per-epoch exchange stays a small share of the work late and on large forests. It depends only
// on the settings, `done` and the forest's history, never on the rank count, and it is known before
// the decision at `done` arrives (the look-ahead traces that epoch meanwhile).
std::uint64_t epoch_end(std::uint64_t done, std::uint64_t total, std::uint64_t epoch_photons, const Forest& forest);

}  // namespace hmcrad
