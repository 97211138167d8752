// Mesh scenes on one core: loading (import, checks, charts, digests) plus the BVH build, in seconds,
// and the peak memory; then photon-tracing throughput on the mesh scene as a ratio to scene1's in the
// same process (loops alternating, medians). Driven by scripts/bench-mesh.sh, which also runs 10^7
// photons on the office for its leaf count.
//
//   bench_mesh MESH_SCENE.toml SCENE1.toml [--photons N] [--repeats R]
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "hmcrad/chart.hpp"
#include "bench_timing.hpp"
#include "hmcrad/geometry.hpp"
#include "hmcrad/mesh.hpp"
#include "hmcrad/transport.hpp"
#include "hmcrad/uniform_grid.hpp"

namespace {

using namespace hmcrad;
using bench::Clock;
using bench::median;
using bench::seconds_since;

double peak_mib() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_maxrss) / 1024.0;  // Linux: kilobytes
}

struct Rate {
  double photons_per_second = 0, rays_per_photon = 0;
};

// One single-threaded tracer pass into one tally cell per patch.
Rate trace_rate(const Scene& scene, const Geometry& geometry, std::uint64_t photons, std::uint64_t first) {
  const Tracer tracer(scene, geometry);
  UniformGrid grid(scene, 0);
  TraceStats stats;
  const auto t = Clock::now();
  for (std::uint64_t i = first; i < first + photons; ++i) tracer.trace(i, grid, stats);
  return {double(photons) / seconds_since(t), double(stats.rays) / double(photons)};
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: bench_mesh MESH_SCENE.toml SCENE1.toml [--photons N] [--repeats R]\n");
    return 2;
  }
  const std::string mesh_path = argv[1], scene1_path = argv[2];
  std::uint64_t photons = 1000000;
  int repeats = 3;
  for (int i = 3; i + 1 < argc; i += 2) {
    const std::string flag = argv[i];
    if (flag == "--photons") photons = std::strtoull(argv[i + 1], nullptr, 10);
    else if (flag == "--repeats") repeats = std::atoi(argv[i + 1]);
  }
  enable_ftz_daz();
  try {
    const double before = peak_mib();
    auto t = Clock::now();
    const Scene mesh = load_scene(mesh_path);
    const double load = seconds_since(t);
    t = Clock::now();
    const Geometry mesh_geometry(mesh);
    const double bvh = seconds_since(t);
    const double peak = peak_mib();
    std::printf("scene %s: %zu patches, %zu lights from %zu mesh file(s)\n", mesh_path.c_str(), mesh.patches.size(),
                mesh.lights.size(), mesh.mesh_files.size());
    std::printf("load (import, checks, charts, digests): %.3f s\n", load);
    std::printf("BVH build: %.3f s\n", bvh);
    std::printf("load + BVH: %.3f s (target < 2 s)\n", load + bvh);
    std::printf("peak memory after load + BVH: %.0f MiB (%.0f MiB before loading; target < 1024 MiB)\n", peak, before);

    const Scene scene1 = load_scene(scene1_path);
    const Geometry scene1_geometry(scene1);
    std::vector<double> rate_mesh, rate_scene1, ratio, ray_ratio;
    for (int r = 0; r < repeats; ++r) {
      // Alternating, each pass on new photon indices, so neither scene always runs first or warm.
      const Rate a = trace_rate(scene1, scene1_geometry, photons, r * photons);
      const Rate b = trace_rate(mesh, mesh_geometry, photons, r * photons);
      rate_scene1.push_back(a.photons_per_second);
      rate_mesh.push_back(b.photons_per_second);
      ratio.push_back(b.photons_per_second / a.photons_per_second);
      ray_ratio.push_back(b.photons_per_second * b.rays_per_photon / (a.photons_per_second * a.rays_per_photon));
      std::printf("repeat %d: scene1 %.3g photons/s (%.2f rays each), mesh scene %.3g photons/s (%.2f rays each), "
                  "ratio %.3f, rays/s ratio %.3f\n",
                  r + 1, a.photons_per_second, a.rays_per_photon, b.photons_per_second, b.rays_per_photon, ratio.back(),
                  ray_ratio.back());
    }
    std::printf("photons/s per core (median of %d x %llu photons): scene1 %.3g, mesh scene %.3g, ratio %.3f "
                "(target >= 0.6)\n",
                repeats, (unsigned long long)photons, median(rate_scene1), median(rate_mesh), median(ratio));
    std::printf("rays/s ratio (median): %.3f\n", median(ray_ratio));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_mesh: %s\n", e.what());
    return 2;
  }
  return 0;
}
