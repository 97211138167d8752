#pragma once
// The epoch loop (ARCHITECTURE.md): each epoch is a fixed range of global photon indices split among
// the ranks; every rank traces its share into a local tally of the current structure; the tallies are
// summed exactly onto the root, which adds them to the forest, runs the criterion and broadcasts the
// list of splits; every rank applies the same splits, so node ids agree everywhere.
#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>
#include <vector>

#include "hmcrad/comm.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/run_state.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/statistics.hpp"
#include "hmcrad/trace_stats.hpp"
#include "hmcrad/transport.hpp"

namespace hmcrad {

struct RunOptions {
  std::string out = "result.h5";
  bool force = false;                      // replace an existing result
  std::string resume;                      // checkpoint to continue from
  std::string checkpoint;                  // where checkpoints go ("" = OUT with .checkpoint.h5)
  std::uint64_t checkpoint_every_epochs = 0;
  double checkpoint_seconds = 0;
  bool quiet = false;
  std::string reference;                   // record the error against this reference in /history
  int threads = 0;                         // tracing threads per rank (0 = the cores this rank may use)
};

// The cores this process may run on (its CPU affinity mask): the default thread count.
int default_threads();

// Test-only: HMCRAD_TEST_SLOW_RANK=R:US makes rank R sleep US microseconds per photon it takes, to show
// that the load balance gives a slow rank fewer photons and the result stays the same.
struct SlowDown {
  double microseconds_per_photon = 0;
};
SlowDown test_slow_down(int rank);

// Photons of an epoch traced before the forest they are tallied in exists: while a rank waits for
// the root's decision (the other ranks; the root's other threads while its first thread decides), it
// traces the next epoch's chunks and keeps their hits. A photon's path does not depend on the forest,
// only where its hits are counted does, and the tallies are exact integer sums, so counting the kept
// hits once the new structure has arrived gives the same result as tracing then (docs/performance.md,
// "Overlap"). One buffer per thread; at most kBytes of hits in all, after which the rank waits.
struct TracedAhead {
  static constexpr std::size_t kBytes = std::size_t(32) << 20;
  std::vector<std::vector<Hit>> hits;  // per thread
  std::vector<ExactStats> stats;       // per thread
  std::vector<std::uint64_t> photons;  // per thread, traced and kept
  // Per thread, photons [first, last) of the chunk it was in when told to stop: taken, not traced.
  std::vector<std::array<std::uint64_t, 2>> rest;
  // The threads tracing ahead, by thread index: each may finish its last chunk after the decision
  // has arrived, so the next epoch's thread t joins thread t's before it counts its hits.
  std::vector<std::thread> running;
  std::atomic<bool> stop{false};  // set by the root's first thread once it has decided

  TracedAhead() = default;
  TracedAhead(const TracedAhead&) = delete;
  TracedAhead& operator=(const TracedAhead&) = delete;
  ~TracedAhead() { join(); }
  void resize(int threads);
  void join();   // waits for every thread still tracing ahead
  void clear();  // keeps the buffers' storage
};

// One rank's part of an epoch: photons [first, last) of the run, taken in chunks from the counter
// every rank shares (Comm::fetch_add_counter), by `threads` threads sharing the forest and tracer.
struct EpochWork {
  std::uint64_t first = 0, last = 0;
  int threads = 1;
  SlowDown slow;
  // The other threads' tallies, kept from epoch to epoch so that their storage is reused (null: made
  // for this epoch alone).
  std::vector<EpochTally>* thread_tallies = nullptr;
  int counter = 0;  // which of Comm's counters this epoch's chunks come from (epochs alternate)
  // This epoch's photons already traced while the previous one closed (null: none); each thread
  // counts its own buffer's hits first, and the buffers are cleared.
  TracedAhead* ahead = nullptr;
};

// Traces this rank's chunks into `tally` (sized to the forest) and `stats`; each thread fills its own
// tally, added in thread order (exact integers: the sum is the same for any ranks x threads). Returns
// the photons this rank traced (those traced ahead included).
std::uint64_t trace_epoch(const Comm& comm, const Tracer& tracer, const Forest& forest, const EpochWork& work,
                          EpochTally& tally, ExactStats& stats);

// What close_epoch may trace while this rank waits: the next epoch (`next.ahead` receives it).
struct LookAhead {
  const Tracer* tracer = nullptr;
  EpochWork next;
};

// Closes one epoch on every rank of `comm`: sums the tally and the energy bookkeeping exactly onto the
// root, which adds them to its statistics and decides (criterion null: a uniform grid, no decisions);
// the splits go to every rank, which applies them in the same order. Meanwhile, with `ahead`, the
// other ranks and the root's other threads trace the next epoch's photons (TracedAhead). Records the
// exchange's time and bytes in `state`; `tally` is left unspecified. Returns the number of splits.
std::uint64_t close_epoch(const Comm& comm, RunState& state, EpochTally& tally, const ExactStats& stats,
                          const Criterion* criterion, std::uint64_t max_nodes, std::uint64_t photon_now,
                          const LookAhead* ahead = nullptr);

// Default checkpoint path for a result path: "x.h5" -> "x.checkpoint.h5".
std::string default_checkpoint_path(const std::string& out);

// Runs the scene (its settings already overridden from the command line) on every rank of `comm`.
// Returns the process exit code: 0 done, kExitCheckpointed after a requested stop, kExitInputError.
int run(const Scene& scene, const RunOptions& options, const Comm& comm);

// SIGTERM and SIGUSR1 request a stop (checkpoint at the next epoch boundary, exit 75). Installed by
// the command line before anything slow (MPI start-up, reading a checkpoint), so a signal during
// start-up ends in the same clean exit.
void install_stop_handlers();

// Ask the running loop to checkpoint and stop at the next epoch boundary (what SIGTERM/SIGUSR1 do).
void request_stop();

}  // namespace hmcrad
