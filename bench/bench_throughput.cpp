// Photon-tracing throughput on one core, against a bare Embree loop casting the very same rays.
//
//   bench_throughput [PHOTONS] [--scene FILE] [--grid-depth D] [--tracer-only]   (--tracer-only: for profiling)
//
// 1. The tracer traces PHOTONS photons of scene1 into a UniformGrid (depth 5): photons/s, rays/s.
// 2. The rays it cast are logged (origins, directions), and a loop that only calls rtcIntersect1 on
//    the same device and scene casts exactly those rays: rays/s, and the ratio tracer / bare, i.e. the
//    share of the time Embree's traversal would leave for sampling, bookkeeping and tallying.
// 3. Both of the sphere choices: analytic outside Embree (the default; its bare loop then casts against
//    the room and box only, so the sphere test counts as tracer work) and Embree user geometry.
// Every measurement is repeated 3 times; best and median are printed.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/transport.hpp"
#include "hmcrad/uniform_grid.hpp"

// The in-code scenes of the tests, used when no scene file is found. Their source_path() is not used.
#define HMCRAD_SOURCE_DIR ""
#include "../tests/scene_fixtures.hpp"

namespace {

using namespace hmcrad;
using Clock = std::chrono::steady_clock;

constexpr int kRepeats = 3;

struct Figures {
  double best = 0, median = 0;
};

// Rates (per second) from repeated runs: best = fastest, median = the middle one.
Figures summarise(std::vector<double> rates) {
  std::sort(rates.begin(), rates.end());
  return {rates.back(), rates[rates.size() / 2]};
}

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

struct TracerRun {
  Figures photons_per_s, rays_per_s;
  TraceStats stats;  // of the last repeat
};

int g_grid_depth = 5;  // --grid-depth

TracerRun time_tracer(const Scene& scene, const Geometry& geometry, std::uint64_t photons) {
  const Tracer tracer(scene, geometry);
  UniformGrid grid(scene, g_grid_depth);
  std::vector<double> p_rate, r_rate;
  TracerRun run;
  for (int rep = 0; rep < kRepeats; ++rep) {
    grid.clear();
    TraceStats stats;
    const auto t0 = Clock::now();
    for (std::uint64_t i = 0; i < photons; ++i) tracer.trace(i, grid, stats);
    const double dt = seconds_since(t0);
    p_rate.push_back(double(stats.photons) / dt);
    r_rate.push_back(double(stats.rays) / dt);
    run.stats = stats;
  }
  run.photons_per_s = summarise(p_rate);
  run.rays_per_s = summarise(r_rate);
  return run;
}

// Only rtcIntersect1 on the logged rays; the hit count keeps the loop honest. With `chained`, each
// ray's origin is made to depend on the previous ray's result (by adding min(tfar, 1e30) * 0, which
// the compiler cannot fold): the rays then run one after the other as in the tracer, where the next
// ray needs the last hit, instead of overlapping in the out-of-order core. (Measured: within a few
// per cent of the free loop, so the tracer/bare gap is the tracer's own work, not lost overlap.)
Figures time_bare_embree(const Geometry& geometry, const std::vector<LoggedRay>& rays, std::uint64_t& hits,
                         bool chained) {
  std::vector<double> rate;
  for (int rep = 0; rep < kRepeats; ++rep) {
    hits = 0;
    float dependency = 0;
    const auto t0 = Clock::now();
    for (const LoggedRay& r : rays) {
      RTCIntersectContext context;
      rtcInitIntersectContext(&context);
      RTCRayHit rh;
      rh.ray.org_x = chained ? r.org[0] + dependency : r.org[0];
      rh.ray.org_y = r.org[1];
      rh.ray.org_z = r.org[2];
      rh.ray.dir_x = r.dir[0];
      rh.ray.dir_y = r.dir[1];
      rh.ray.dir_z = r.dir[2];
      rh.ray.tnear = 0;
      rh.ray.tfar = INFINITY;
      rh.ray.time = 0;
      rh.ray.mask = 0xFFFFFFFFu;
      rh.ray.id = 0;
      rh.ray.flags = 0;
      rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
      rtcIntersect1(geometry.embree_scene(), &context, &rh);
      hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
      if (chained) dependency = std::min(rh.ray.tfar, 1e30f) * 0.0f;
    }
    rate.push_back(double(rays.size()) / seconds_since(t0));
  }
  return summarise(rate);
}

struct ModeFigures {
  Figures tracer, bare;
};

// The tracer with one sphere mode, then a bare Embree loop on the same Geometry casting its rays.
ModeFigures measure(const Scene& scene, SphereMode mode, const char* label, std::uint64_t photons) {
  const Geometry geometry(scene, mode);
  const TracerRun tracer = time_tracer(scene, geometry, photons);
  const TraceStats& s = tracer.stats;
  std::printf("%s\n", label);
  std::printf("  tracer, tallying into a depth-%d uniform grid:\n", g_grid_depth);
  std::printf("    photons/s %9.3f M / %9.3f M\n", tracer.photons_per_s.best * 1e-6, tracer.photons_per_s.median * 1e-6);
  std::printf("    rays/s    %9.3f M / %9.3f M   (%.2f rays, %.2f diffuse hits per photon; escaped %llu, capped %llu)\n",
              tracer.rays_per_s.best * 1e-6, tracer.rays_per_s.median * 1e-6, double(s.rays) / s.photons,
              double(s.diffuse_hits) / s.photons, static_cast<unsigned long long>(s.escaped_photons),
              static_cast<unsigned long long>(s.capped_photons));

  // Log the same photons' rays (an untimed pass), then cast exactly those with nothing else.
  std::vector<LoggedRay> rays;
  rays.reserve(s.rays);
  {
    const Tracer t(scene, geometry);
    fixtures::NullSink sink;
    TraceStats unused;
    geometry.set_ray_log(&rays);
    for (std::uint64_t i = 0; i < photons; ++i) t.trace(i, sink, unused);
    geometry.set_ray_log(nullptr);
  }
  std::uint64_t hits = 0;
  const Figures bare = time_bare_embree(geometry, rays, hits, false);
  std::printf("  bare rtcIntersect1, same device and scene, the same %zu rays (%llu hit):\n", rays.size(),
              static_cast<unsigned long long>(hits));
  std::printf("    rays/s    %9.3f M / %9.3f M\n", bare.best * 1e-6, bare.median * 1e-6);
  std::printf("  tracer / bare: %.3f (best) / %.3f (median)   target >= 0.7\n", tracer.rays_per_s.best / bare.best,
              tracer.rays_per_s.median / bare.median);
  const Figures chained = time_bare_embree(geometry, rays, hits, true);
  std::printf("  bare, each ray waiting for the previous one's result (latency-bound like the tracer):\n");
  std::printf("    rays/s    %9.3f M / %9.3f M   tracer / chained bare: %.3f (best) / %.3f (median)\n",
              chained.best * 1e-6, chained.median * 1e-6, tracer.rays_per_s.best / chained.best,
              tracer.rays_per_s.median / chained.median);
  return {tracer.rays_per_s, bare};
}

Scene load_or_build_scene1(std::string path) {
  if (path.empty()) {
    const auto shipped = std::filesystem::path(__FILE__).parent_path().parent_path() / "config" / "scene1.toml";
    if (std::filesystem::exists(shipped)) path = shipped.string();
  }
  if (!path.empty()) {
    Scene scene = load_scene(path);
    std::printf("scene: %s\n", path.c_str());
    return scene;
  }
  std::printf("scene: scene1 built in code\n");
  return fixtures::scene1();
}

}  // namespace

int main(int argc, char** argv) {
  std::uint64_t photons = 2000000;
  std::string scene_path;
  bool tracer_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scene" && i + 1 < argc) {
      scene_path = argv[++i];
    } else if (a == "--grid-depth" && i + 1 < argc) {
      g_grid_depth = std::atoi(argv[++i]);
    } else if (a == "--tracer-only") {
      tracer_only = true;
    } else if (a == "-h" || a == "--help") {
      std::printf("usage: %s [PHOTONS] [--scene FILE] [--grid-depth D] [--tracer-only]\n", argv[0]);
      return 0;
    } else {
      photons = static_cast<std::uint64_t>(std::strtod(a.c_str(), nullptr));  // accepts 2e6
    }
  }
  enable_ftz_daz();
  const Scene scene = load_or_build_scene1(scene_path);
  std::printf("photons: %llu, one core, %d repeats (best / median)\n", static_cast<unsigned long long>(photons),
              kRepeats);

  if (tracer_only) {
    const Geometry geometry(scene);
    const TracerRun run = time_tracer(scene, geometry, photons);
    std::printf("tracer rays/s %.3f M / %.3f M\n", run.rays_per_s.best * 1e-6, run.rays_per_s.median * 1e-6);
    return 0;
  }
  const ModeFigures a = measure(scene, SphereMode::analytic, "sphere analytic outside Embree (default)", photons);
  const ModeFigures u = measure(scene, SphereMode::user_geometry, "sphere as Embree user geometry", photons);
  std::printf("sphere choice, tracer rays/s analytic / user geometry: %.3f (best) / %.3f (median)\n",
              a.tracer.best / u.tracer.best, a.tracer.median / u.tracer.median);
  return 0;
}
