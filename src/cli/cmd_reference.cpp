// hmcrad reference SCENE.toml: a fine uniform-grid solution with many photons, cached, with its own noise
// estimated from two independent halves.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "commands.hpp"
#include "hmcrad/comm.hpp"
#include "hmcrad/evaluate.hpp"
#include "hmcrad/io/results.hpp"
#include "hmcrad/provenance.hpp"
#include "hmcrad/run.hpp"

namespace hmcrad::cli {

namespace {

struct ReferenceArgs {
  std::string scene, cache = "results/reference", out;
  int depth = 7;
  std::uint64_t photons = 50000000, seed = 1000001;
  bool force = false, quiet = false;
};

std::string reference_path(const ReferenceArgs& a) {
  if (!a.out.empty()) return a.out;
  const std::string stem = std::filesystem::path(a.scene).stem().string();
  return (std::filesystem::path(a.cache) / (stem + "-d" + std::to_string(a.depth) + "-n" + std::to_string(a.photons) + ".h5"))
      .string();
}

// The two halves summed: the same grid, twice the photons; hits and weights add exactly.
RunState combine(const RunFile& a, const RunFile& b) {
  std::vector<Node> nodes = a.state.forest.nodes();
  for (std::size_t i = 0; i < nodes.size(); ++i) {
    const Node& nb = b.state.forest.node(NodeId(i));
    nodes[i].hits += nb.hits;
    nodes[i].weight += nb.weight;
    nodes[i].weight_sq += nb.weight_sq;
  }
  RunState out;
  out.forest = Forest::from_nodes(std::move(nodes), a.state.forest.patch_count(), a.state.forest.max_depth());
  out.photons_done = a.state.photons_done + b.state.photons_done;
  out.epochs_done = a.state.epochs_done + b.state.epochs_done;
  out.stats = a.state.stats;
  for (std::size_t i = 0; i < out.stats.data.size(); ++i) out.stats.data[i] += b.state.stats.data[i];
  out.seconds = a.state.seconds + b.state.seconds;
  return out;
}

int make_reference(const ReferenceArgs& a, int* argc, char*** argv) {
  const std::string path = reference_path(a);
  if (std::filesystem::exists(path) && !a.force) {
    if (launcher_rank() == 0) std::printf("hmcrad: reference %s exists (cached); --force remakes it\n", path.c_str());
    return 0;
  }
  Scene scene = load_scene(a.scene);
  scene.settings.method = "uniform";
  scene.settings.grid_depth = a.depth;
  scene.settings.photons = a.photons / 2;
  std::filesystem::create_directories(std::filesystem::path(path).parent_path().empty()
                                          ? std::filesystem::path(".")
                                          : std::filesystem::path(path).parent_path());
  Comm comm(argc, argv);
  const std::vector<std::string> hosts = comm.gather_to_root(host_name());  // collective: before the root goes on alone
  const std::string half[2] = {path + ".half-a.h5", path + ".half-b.h5"};
  for (int h = 0; h < 2; ++h) {
    scene.settings.seed = a.seed + std::uint64_t(h);
    RunOptions options;
    options.out = half[h];
    options.force = true;
    options.quiet = a.quiet;
    if (const int rc = run(scene, options, comm); rc != 0) return rc;
  }
  if (!comm.is_root()) return 0;
  const RunFile fa = read_run_file(half[0]), fb = read_run_file(half[1]);
  const Solution sa(fa), sb(fb);
  // Independent halves: RMS(A - B) = sqrt(2) sigma_half, and the sum has sigma_half / sqrt(2).
  const double noise = ReferenceSamples(scene, field_of(sa, false)).error(field_of(sb, false)).combined / 2;
  RunMeta meta = fa.meta;
  meta.reference_noise = noise;
  meta.ranks = comm.size();
  meta.hosts = hosts;
  scene.settings.photons = a.photons;
  scene.settings.seed = a.seed;
  write_run_file(path, false, scene, meta, combine(fa, fb));
  for (const auto& h : half) std::filesystem::remove(h);
  std::printf("hmcrad: wrote reference %s: uniform depth %d, %llu photons, own noise %.4f (relative RMS)\n",
              path.c_str(), a.depth, (unsigned long long)a.photons, noise);
  return 0;
}

}  // namespace

void add_reference(CLI::App& app, Action& action, int* argc, char*** argv) {
  auto args = std::make_shared<ReferenceArgs>();
  CLI::App* cmd = app.add_subcommand("reference",
                                     "A fine uniform-grid reference solution (cached), with its noise estimated.");
  cmd->add_option("scene", args->scene, "Scene file (TOML)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--depth,-d", args->depth, "Grid depth: 2^D x 2^D cells per patch")->check(CLI::Range(1, 10))->capture_default_str();
  cmd->add_option("--photons,-n", args->photons, "Photons in total (two independent halves)")
      ->check(CLI::Range(std::uint64_t(2), std::uint64_t(1) << 50))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the first half (the second uses seed + 1)")->capture_default_str();
  cmd->add_option("--cache", args->cache, "Folder of cached references")->capture_default_str();
  cmd->add_option("--out,-o", args->out, "Reference file (default: CACHE/SCENE-dD-nN.h5)");
  cmd->add_flag("--force", args->force, "Remake a cached reference");
  cmd->add_flag("--quiet,-q", args->quiet, "No progress output");
  cmd->footer("Run on all cores with mpirun. Its discretisation error can be bounded by comparing depth D with\n"
              "D + 1: hmcrad error REF_D.h5 --reference REF_D+1.h5 (README, 'Reference solutions').");
  cmd->callback([&action, args, argc, argv] {
    action = [args, argc, argv]() -> int { return make_reference(*args, argc, argv); };
  });
}

}  // namespace hmcrad::cli
