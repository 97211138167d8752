#pragma once
// The epoch loop (ARCHITECTURE.md): each epoch is a fixed range of global photon indices split among
// the ranks; every rank traces its share into a local tally of the current structure; the tallies are
// summed exactly onto the root, which adds them to the forest, runs the criterion and broadcasts the
// list of splits; every rank applies the same splits, so node ids agree everywhere.
#include <cstdint>
#include <string>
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

// One rank's part of an epoch: photons [first, last) of the run, taken in chunks from the counter
// every rank shares (Comm::fetch_add_counter), by `threads` threads sharing the forest and tracer.
struct EpochWork {
  std::uint64_t first = 0, last = 0;
  int threads = 1;
  SlowDown slow;
  // The other threads' tallies, kept from epoch to epoch so that their storage is reused (null: made
  // for this epoch alone).
  std::vector<EpochTally>* thread_tallies = nullptr;
};

// Traces this rank's chunks into `tally` (sized to the forest) and `stats`; each thread fills its own
// tally, added in thread order (exact integers: the sum is the same for any ranks x threads). Returns
// the photons this rank traced.
std::uint64_t trace_epoch(const Comm& comm, const Tracer& tracer, const Forest& forest, const EpochWork& work,
                          EpochTally& tally, ExactStats& stats);

// Closes one epoch on every rank of `comm`: sums the tally and the energy bookkeeping exactly onto the
// root, which adds them to its statistics and decides (criterion null: a uniform grid, no decisions);
// the splits go to every rank, which applies them in the same order. Records the exchange's time and
// bytes in `state`; `tally` is left unspecified. Returns the number of splits.
std::uint64_t close_epoch(const Comm& comm, RunState& state, EpochTally& tally, const ExactStats& stats,
                          const Criterion* criterion, std::uint64_t max_nodes, std::uint64_t photon_now);

// Makes the process's allocator keep freed memory instead of returning it to the kernel, so that the
// per-epoch buffers of the forest's size do not fault their pages in again every epoch. run() calls
// it; so do the benchmarks that time the exchange.
void keep_freed_memory();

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
