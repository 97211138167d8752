#pragma once
// The epoch loop (ARCHITECTURE.md): each epoch is a fixed range of global photon indices split among
// the ranks; every rank traces its share into a local tally of the current structure; the tallies are
// summed exactly onto the root, which adds them to the forest, runs the criterion and broadcasts the
// list of splits; every rank applies the same splits, so node ids agree everywhere.
#include <cstdint>
#include <string>

#include "hmcrad/comm.hpp"
#include "hmcrad/scene.hpp"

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
};

// Default checkpoint path for a result path: "x.h5" -> "x.checkpoint.h5".
std::string default_checkpoint_path(const std::string& out);

// Runs the scene (its settings already overridden from the command line) on every rank of `comm`.
// Returns the process exit code: 0 done, kExitCheckpointed after a requested stop, kExitInputError.
int run(const Scene& scene, const RunOptions& options, const Comm& comm);

// Ask the running loop to checkpoint and stop at the next epoch boundary (what SIGTERM/SIGUSR1 do).
void request_stop();

}  // namespace hmcrad
