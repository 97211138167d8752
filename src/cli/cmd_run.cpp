// hmcrad run SCENE.toml: trace photons into the forest (or a uniform grid) and write the result.
#include <memory>

#include "commands.hpp"
#include "hmcrad/comm.hpp"
#include "hmcrad/run.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad::cli {

namespace {

struct RunArgs {
  std::string scene;
  std::optional<std::uint64_t> photons, seed, epoch_photons, max_nodes;
  std::optional<std::string> method;
  std::optional<int> grid_depth, max_depth, min_depth;
  RunOptions options;
};

void apply_overrides(const RunArgs& a, RunSettings& s) {
  if (a.photons) s.photons = *a.photons;
  if (a.seed) s.seed = *a.seed;
  if (a.method) s.method = *a.method;
  if (a.grid_depth) s.grid_depth = *a.grid_depth;
  if (a.max_depth) s.max_depth = *a.max_depth;
  if (a.min_depth) s.min_depth = *a.min_depth;
  if (a.max_nodes) s.max_nodes = *a.max_nodes;
  if (a.epoch_photons) s.epoch_photons = *a.epoch_photons;
}

}  // namespace

void add_run(CLI::App& app, Action& action, int* argc, char*** argv) {
  auto args = std::make_shared<RunArgs>();
  CLI::App* cmd = app.add_subcommand("run", "Trace photons for a scene and write its radiosity solution (HDF5).");
  cmd->add_option("scene", args->scene, "Scene file (TOML), e.g. config/scene1.toml")->required()->check(CLI::ExistingFile);
  cmd->add_option("--photons,-n", args->photons, "Photons to trace in total (overrides [run] photons)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--seed,-s", args->seed, "Random seed: photon i draws from Philox(seed, i)");
  cmd->add_option("--method,-m", args->method,
                  "uniform | count | multichannel | variance, each but uniform optionally +multistage");
  cmd->add_option("--grid-depth", args->grid_depth, "uniform: 2^D x 2^D cells per patch")->check(CLI::Range(0, 12));
  cmd->add_option("--max-depth", args->max_depth, "Quad-tree depth limit")->check(CLI::Range(1, 20));
  cmd->add_option("--min-depth", args->min_depth, "Adaptive methods: start the current layer at this depth")
      ->check(CLI::Range(0, 8));
  cmd->add_option("--max-nodes", args->max_nodes, "Quad-tree node limit over all patches")->check(CLI::PositiveNumber);
  cmd->add_option("--epoch-photons", args->epoch_photons,
                  "Photons per epoch between subdivision decisions (0 = growing epochs, the default)");
  cmd->add_option("--out,-o", args->options.out, "Result file (HDF5)")->capture_default_str();
  cmd->add_flag("--force", args->options.force, "Replace an existing result file");
  cmd->add_option("--resume", args->options.resume, "Continue from this checkpoint (any rank count)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--checkpoint", args->options.checkpoint, "Checkpoint file (default: OUT with .checkpoint.h5)");
  cmd->add_option("--checkpoint-every", args->options.checkpoint_every_epochs, "Checkpoint every K epochs (0 = off)");
  cmd->add_option("--checkpoint-seconds", args->options.checkpoint_seconds, "Checkpoint every T seconds (0 = off)");
  cmd->add_option("--reference", args->options.reference,
                  "Reference result (or 'closed-form' for open-floor): record the error at 1,2,3,5 x 10^k photons")
      ->check(CLI::ExistingFile | CLI::IsMember({"closed-form"}));
  cmd->add_option("--threads,-t", args->options.threads,
                  "Tracing threads per rank (default: the cores this rank may use); results do not depend on it")
      ->check(CLI::Range(1, 4096));
  cmd->add_flag("--quiet,-q", args->options.quiet, "No progress output");
  cmd->footer("SIGTERM or SIGUSR1 checkpoints at the next epoch boundary and exits with code 75.\n"
              "Run on several ranks with: mpirun -np P hmcrad run SCENE.toml");
  cmd->callback([&action, args, argc, argv] {
    action = [args, argc, argv]() -> int {
      install_stop_handlers();  // before MPI's start-up and the scene: a stop request then is kept
      Scene scene = load_scene(args->scene);
      apply_overrides(*args, scene.settings);
      Comm comm(argc, argv);
      return run(scene, args->options, comm);
    };
  });
}

}  // namespace hmcrad::cli
