// hmcrad reference SCENE.toml: a fine uniform-grid solution with many photons, cached, with its own noise
// estimated from two independent halves; with --points, irradiance at world points by backward path
// tracing (point_reference.hpp), each with its standard error.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "commands.hpp"
#include "hmcrad/comm.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/evaluate.hpp"
#include "hmcrad/point_reference.hpp"
#include "hmcrad/probe.hpp"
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
  std::string points;                 // --points: the point reference instead of a grid
  std::size_t area_points = 0;        // --area-points: that many area-uniform points instead of a file
  std::uint64_t point_seed = 1;       // of the area-uniform points
  std::uint64_t paths = 4096;         // per point
  unsigned threads = 0;               // 0: all cores
};

std::string reference_path(const ReferenceArgs& a) {
  if (!a.out.empty()) return a.out;
  const std::string stem = std::filesystem::path(a.scene).stem().string();
  return (std::filesystem::path(a.cache) / (stem + "-d" + std::to_string(a.depth) + "-n" + std::to_string(a.photons) + ".h5"))
      .string();
}

// The two halves summed: the same grid, twice the photons; hits and weights add exactly.
RunState combine(const RunFile& a, const RunFile& b) {
  if (a.state.forest.nodes() != b.state.forest.nodes())
    throw std::runtime_error("the two reference halves have different grids");
  RunState out;
  out.forest = a.state.forest;
  out.statistics = a.state.statistics;
  const NodeStatistics& sb = b.state.statistics;
  for (std::size_t i = 0; i < out.statistics.size(); ++i) {
    out.statistics.hits[i] += sb.hits[i];
    out.statistics.weight[i] += sb.weight[i];
    out.statistics.weight_sq[i] += sb.weight_sq[i];
  }
  out.statistics.check(out.forest);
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

// The table: probe's columns, then the standard errors of E, the paths per point and the area each
// point stands for (0 for points given by a file).
std::string point_csv(const Scene& scene, const std::vector<AreaPoint>& points,
                      const std::vector<PointEstimate>& estimates) {
  std::string out = "x,y,z,patch,E_r,E_g,E_b,B_r,B_g,B_b,E_se_r,E_se_g,E_se_b,paths,area\n";
  char buf[64];
  auto number = [&](double v) {
    std::snprintf(buf, sizeof buf, "%.17g,", v);
    out += buf;
  };
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Patch& patch = scene.patches[points[i].at.patch];
    for (int k = 0; k < 3; ++k) number(points[i].at.point[k]);
    out += patch.name + ",";
    const PointEstimate& e = estimates[i];
    for (int c = 0; c < kChannels; ++c) number(e.irradiance[c]);
    for (int c = 0; c < kChannels; ++c) number(patch.reflectance[c] * e.irradiance[c]);
    for (int c = 0; c < kChannels; ++c) number(e.std_error[c]);
    out += std::to_string(e.paths) + ",";
    std::snprintf(buf, sizeof buf, "%.17g\n", points[i].area);
    out += buf;
  }
  return out;
}

// Written to OUT.tmp and renamed, so a failed or stopped run leaves no partial table.
void write_atomically(const std::string& path, const std::string& text) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot write " + tmp);
    f << text;
    f.close();
    if (!f) throw std::runtime_error("writing " + tmp + " failed");
  }
  std::filesystem::rename(tmp, path);
}

int make_point_reference(const ReferenceArgs& a) {
  if (!a.out.empty() && std::filesystem::exists(a.out) && !a.force)
    throw InputError(a.out + ": exists; pass --force to replace it or choose another --out");
  const Scene scene = load_scene(a.scene);
  std::vector<AreaPoint> points;
  if (a.area_points > 0) {
    points = area_uniform_points(scene, a.area_points, a.point_seed);
  } else {
    for (const ProbePoint& p : read_points_csv(a.points)) {
      const PatchPoint where = locate_point(scene, p, a.points);
      // The given point, not its projection: the table's x, y, z are the file's.
      points.push_back({{where.patch, p.point}, 0.0});
    }
  }
  std::vector<ReferencePoint> on;
  for (const AreaPoint& p : points) {
    const Shape& shape = scene.patches[p.at.patch].shape;
    double s, t;
    parallelogram_coordinates(shape, p.at.point, s, t);
    on.push_back({p.at.patch, shape.point(std::clamp(s, 0.0, 1.0), std::clamp(t, 0.0, 1.0))});
  }
  enable_ftz_daz();
  const Geometry geometry(scene);
  const PathTracer tracer(scene, geometry);
  const auto start = std::chrono::steady_clock::now();
  const std::vector<PointEstimate> estimates = estimate_points(tracer, on, a.seed, a.paths, a.threads);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::string table = point_csv(scene, points, estimates);
  if (a.out.empty()) {
    std::fwrite(table.data(), 1, table.size(), stdout);
    if (std::fflush(stdout) != 0) return 1;
  } else {
    write_atomically(a.out, table);
  }
  if (!a.quiet)
    std::fprintf(stderr, "hmcrad: point reference: %zu points x %llu paths in %.1f s%s%s\n", points.size(),
                 (unsigned long long)a.paths, seconds, a.out.empty() ? "" : ", wrote ", a.out.c_str());
  return 0;
}

}  // namespace

void add_reference(CLI::App& app, Action& action, int* argc, char*** argv) {
  auto args = std::make_shared<ReferenceArgs>();
  CLI::App* cmd = app.add_subcommand("reference",
                                     "A fine uniform-grid reference solution (cached), with its noise estimated.");
  cmd->add_option("scene", args->scene, "Scene file (TOML)")->required()->check(CLI::ExistingFile);
  CLI::Option* depth = cmd->add_option("--depth,-d", args->depth, "Grid depth: 2^D x 2^D cells per patch")->check(CLI::Range(1, 10))->capture_default_str();
  CLI::Option* photons = cmd->add_option("--photons,-n", args->photons, "Photons in total (two independent halves)")
      ->check(CLI::Range(std::uint64_t(2), std::uint64_t(1) << 50))
      ->capture_default_str();
  cmd->add_option("--seed", args->seed, "Seed of the first half (the second uses seed + 1)")->capture_default_str();
  cmd->add_option("--cache", args->cache, "Folder of cached references")->capture_default_str();
  cmd->add_option("--out,-o", args->out, "Reference file (default: CACHE/SCENE-dD-nN.h5); with --points the CSV table (default stdout)");
  cmd->add_flag("--force", args->force, "Remake a cached reference");
  cmd->add_flag("--quiet,-q", args->quiet, "No progress output");
  cmd->add_option("--points,-p", args->points,
                  "CSV of world points (x, y, z columns, as for probe): irradiance there by backward path "
                  "tracing with next-event estimation, with standard errors, instead of a grid")
      ->check(CLI::ExistingFile)
      ->excludes(depth)
      ->excludes(photons);
  cmd->add_option("--area-points", args->area_points,
                  "Instead of --points: about N area-uniform points over the patches, stratified by patch "
                  "(the 'area' column weighs them)")
      ->excludes(depth)
      ->excludes(photons)
      ->excludes("--points");
  cmd->add_option("--point-seed", args->point_seed, "With --area-points: the points' seed")->capture_default_str();
  cmd->add_option("--paths", args->paths, "With --points: paths per point")
      ->check(CLI::Range(std::uint64_t(2), std::uint64_t(1) << 32))
      ->capture_default_str();
  cmd->add_option("--threads", args->threads, "With --points: threads (0: all cores)")->capture_default_str();
  cmd->footer("Grid: run on all cores with mpirun. Its discretisation error can be bounded by comparing depth D with\n"
              "D + 1: hmcrad error REF_D.h5 --reference REF_D+1.h5 (README, 'Reference solutions').\n"
              "Points: one process, all cores by threads; --out is the CSV (default stdout), columns\n"
              "x,y,z,patch,E_r,E_g,E_b,B_r,B_g,B_b,E_se_r,E_se_g,E_se_b,paths,area (docs/point-reference.md).");
  cmd->callback([&action, args, argc, argv] {
    action = [args, argc, argv]() -> int {
      const bool points = !args->points.empty() || args->area_points > 0;
      return points ? make_point_reference(*args) : make_reference(*args, argc, argv);
    };
  });
}

}  // namespace hmcrad::cli
