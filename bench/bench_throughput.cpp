// Photon-tracing throughput on one core, against a bare Embree loop casting the very same rays into the
// same scene (measurements and their history: docs/performance.md).
//
//   bench_throughput [PHOTONS] [--scene FILE] [--grid-depth D] [--repeats N] [--mode analytic|user|both]
//                    [--tracer-only grid|forest|adaptive|null|proto]   (--tracer-only: one loop, for profiling;
//                                       proto: what a wavefront tracer could save, see 5. below)
//                    [--in-flight K]   (photons in flight in the tracer: 1, 2, 4, 8, or 0 for trace()
//                                       photon by photon; default Tracer::kInFlight, what runs use)
//
// Per sphere mode (analytic: solved in double outside Embree, the default; user: Embree user geometry):
// 1. The tracer traces PHOTONS photons of scene1, tallying
//      grid      into a UniformGrid of depth D (5),
//      forest    through TallySink into Forest::uniform(patches, D) (what `method = "uniform"` runs),
//      adaptive  through TallySink into the adaptive forest a scene1 run grows in 10^6 photons (built
//                once, untimed, by the run's own epoch loop: epoch_end, decide_splits, split).
// 2. The rays it cast are logged (origins, directions; an untimed pass), and a bare loop casts exactly
//    those rays into the same scene, i.e. including the sphere:
//      analytic  the sphere test (the same double-precision test as Geometry: hmcrad::solve_sphere)
//                followed by rtcIntersect1 with tfar clipped at the sphere: the cheapest bare loop that
//                answers the same question as the tracer's Geometry::intersect;
//      user      rtcIntersect1 on the scene holding the sphere as user geometry (its callback included).
//    "chained": each ray's origin depends on the previous result, so rays run one after the other as in
//    the tracer (latency-bound) instead of overlapping in the out-of-order core.
//    For analytic mode the old reference (room and box only, the sphere test left out) is printed too.
// 3. ratio = tracer rays/s / bare rays/s; the target for the adaptive forest is >= 0.8.
// 4. In analytic mode, the same bare rays several per Embree call (rtcIntersect1M streams of 64,
//    rtcIntersect8 packets), against one per call: whether a tracer with photons in flight could gain.
// 5. --tracer-only proto: the bare loop (analytic) on the logged rays with the tracer's own per-ray work
//    added step by step: the double-precision plane solve (ShapePlane::solve) independent of the next
//    ray or on its critical path (the next ray's origin waits for it, as in the tracer), then also the
//    random numbers and the cosine sample, and the plane solve in waves of 8 rays as one
//    structure-of-arrays loop compiled for AVX2. The difference between "chained" and "independent"
//    is what a wavefront tracer (photons in lanes, each stage run for all lanes) could save on that
//    work by taking it off the ray-to-ray path; the wave shows what vectorising it gives.
// Every loop runs N (3) times, the loops alternating within each repetition (the machine is shared and
// noisy: other jobs may run on the other core); best and median rates are printed.
#include <algorithm>
#include <ctime>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/comm.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/run.hpp"
#include "hmcrad/run_state.hpp"
#include "hmcrad/tally.hpp"
#include "hmcrad/transport.hpp"
#include "hmcrad/uniform_grid.hpp"

// The in-code scenes of the tests, used when no scene file is found. Their source_path() is not used.
#define HMCRAD_SOURCE_DIR ""
#include "../tests/scene_fixtures.hpp"

namespace {

using namespace hmcrad;
// Timing is this thread's CPU time (CLOCK_THREAD_CPUTIME_ID): on the shared 2-core machine other jobs
// time-slice us away, and wall time then measures them. (Cache and memory contention still count.)
struct Clock {
  using time_point = double;
  static double now() {
    timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return double(ts.tv_sec) + 1e-9 * double(ts.tv_nsec);
  }
};

int g_repeats = 3;     // --repeats
int g_grid_depth = 5;  // --grid-depth

struct Figures {
  double best = 0, median = 0;
};

// Rates (per second) from repeated runs: best = fastest, median = the middle one.
Figures summarise(std::vector<double> rates) {
  std::sort(rates.begin(), rates.end());
  return {rates.back(), rates[rates.size() / 2]};
}

double seconds_since(Clock::time_point t0) { return Clock::now() - t0; }

// ---- the tracer ----------------------------------------------------------------------------------------

// One timed pass of photons [0, photons) into `sink`: rays/s. The sink is the static type the callers
// use (UniformGrid, TallySink), so the tracer's path for it is the one run.cpp gets.
// Photons in flight (--in-flight K): Tracer::trace_range<K>, what run.cpp calls with the library's
// default K; 0 is Tracer::trace photon by photon.
int g_in_flight = Tracer::kInFlight;

template <class Sink>
double trace_pass(const Tracer& tracer, Sink& sink, std::uint64_t photons, TraceStats& stats) {
  stats = TraceStats{};
  ExactStats exact;
  const auto t0 = Clock::now();
  switch (g_in_flight) {
    case 0: for (std::uint64_t i = 0; i < photons; ++i) tracer.trace(i, sink, stats); break;
    case 1: tracer.trace_range<1>(0, photons, sink, exact); break;
    case 2: tracer.trace_range<2>(0, photons, sink, exact); break;
    case 4: tracer.trace_range<4>(0, photons, sink, exact); break;
    case 8: tracer.trace_range<8>(0, photons, sink, exact); break;
    default: std::fprintf(stderr, "bench_throughput: --in-flight must be 0, 1, 2, 4 or 8\n"); std::exit(2);
  }
  const double seconds = seconds_since(t0);
  if (g_in_flight != 0) stats = exact.totals();
  return double(stats.rays) / seconds;
}

// ---- the bare loops ----------------------------------------------------------------------------------------

enum class Bare { embree_only, sphere_then_embree };

// Only the intersection work on the logged rays; the hit count keeps the loop honest. With `chained`,
// each ray's origin is made to depend on the previous ray's result (by adding min(tfar, 1e30) * 0, which
// the compiler cannot fold).
double bare_pass(const Geometry& geometry, const Scene& scene, const std::vector<LoggedRay>& rays, Bare kind,
                 bool chained, std::uint64_t& hits) {
  const RTCScene rtc = geometry.embree_scene();
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  hits = 0;
  float dependency = 0;
  const auto t0 = Clock::now();
  for (const LoggedRay& r : rays) {
    // The same record the tracer builds (embree_ray); float -> double -> float is exact.
    const Vec3 o(chained ? r.org[0] + dependency : r.org[0], r.org[1], r.org[2]), d(r.dir[0], r.dir[1], r.dir[2]);
    double tmax = INFINITY;
    bool sphere_hit = false;
    if (kind == Bare::sphere_then_embree) {
      double t;
      for (const Sphere& s : scene.spheres)
        if (solve_sphere(s.centre, s.radius, o, d, 0.0, tmax, t)) tmax = t, sphere_hit = true;
    }
    RTCRayHit rh = embree_ray(o, d, 0.0, tmax);
    rtcIntersect1(rtc, &context, &rh);
    hits += sphere_hit || rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
    if (chained) dependency = std::min(rh.ray.tfar, 1e30f) * 0.0f;
  }
  return double(rays.size()) / seconds_since(t0);
}

// The same rays as bare_pass (sphere test first, then Embree), several in flight per Embree call: a
// stream of `width` rays through rtcIntersect1M, or packets of 8 through rtcIntersect8. If neither
// beats one ray per call on these rays, a tracer that keeps several photons in flight cannot either.
// Only for the analytic sphere: the scene then holds no user geometry, whose callback takes one ray.
enum class Packet { stream, eight };

double bare_packet_pass(const Geometry& geometry, const Scene& scene, const std::vector<LoggedRay>& rays,
                        Packet packet, std::uint64_t& hits) {
  constexpr std::size_t kWidth = 64;  // the stream's length; a multiple of 8
  const RTCScene rtc = geometry.embree_scene();
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  std::vector<RTCRayHit> block(kWidth);
  std::vector<bool> sphere_hit(kWidth);
  hits = 0;
  const auto t0 = Clock::now();
  for (std::size_t first = 0; first < rays.size(); first += kWidth) {
    const std::size_t n = std::min(kWidth, rays.size() - first);
    for (std::size_t k = 0; k < n; ++k) {
      const LoggedRay& r = rays[first + k];
      const Vec3 o(r.org[0], r.org[1], r.org[2]), d(r.dir[0], r.dir[1], r.dir[2]);
      double tmax = INFINITY, t;
      sphere_hit[k] = false;
      for (const Sphere& sp : scene.spheres)
        if (solve_sphere(sp.centre, sp.radius, o, d, 0.0, tmax, t)) tmax = t, sphere_hit[k] = true;
      block[k] = embree_ray(o, d, 0.0, tmax);
    }
    if (packet == Packet::stream) {
      rtcIntersect1M(rtc, &context, block.data(), unsigned(n), sizeof(RTCRayHit));
    } else {
      for (std::size_t at = 0; at < n; at += 8) {
        alignas(32) int valid[8];
        alignas(32) RTCRayHit8 p;
        for (int k = 0; k < 8; ++k) {
          const bool on = at + k < n;
          valid[k] = on ? -1 : 0;
          const RTCRayHit& h = block[on ? at + k : at];
          p.ray.org_x[k] = h.ray.org_x, p.ray.org_y[k] = h.ray.org_y, p.ray.org_z[k] = h.ray.org_z;
          p.ray.dir_x[k] = h.ray.dir_x, p.ray.dir_y[k] = h.ray.dir_y, p.ray.dir_z[k] = h.ray.dir_z;
          p.ray.tnear[k] = h.ray.tnear, p.ray.tfar[k] = h.ray.tfar, p.ray.time[k] = 0;
          p.ray.mask[k] = 0xFFFFFFFFu, p.ray.id[k] = 0, p.ray.flags[k] = 0;
          p.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID, p.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        }
        rtcIntersect8(valid, rtc, &context, &p);
        for (int k = 0; k < 8 && at + k < n; ++k) block[at + k].hit.geomID = p.hit.geomID[k];
      }
    }
    for (std::size_t k = 0; k < n; ++k) hits += sphere_hit[k] || block[k].hit.geomID != RTC_INVALID_GEOMETRY_ID;
  }
  return double(rays.size()) / seconds_since(t0);
}

// ---- the adaptive forest ------------------------------------------------------------------------------------

// The forest a run of scene1 grows in `photons` photons: the run's epochs on one rank (epoch_end,
// TallySink, the library's close_epoch), untimed.
Forest grow_adaptive_forest(const Scene& scene, const Tracer& tracer, std::uint64_t photons) {
  RunState state;
  state.forest =
      Forest::adaptive(static_cast<int>(scene.patches.size()), scene.settings.max_depth, scene.settings.min_depth);
  state.statistics.resize(state.forest.size());
  const Criterion criterion = parse_criterion(scene.settings.method, scene.settings);
  const Comm one_rank;
  EpochTally tally;
  for (std::uint64_t done = 0; done < photons;) {
    const std::uint64_t end = epoch_end(done, photons, scene.settings.epoch_photons, state.forest);
    tally.reset(state.forest.size());
    TallySink sink(state.forest, tally);
    ExactStats stats;
    for (std::uint64_t i = done; i < end; ++i) {
      TraceStats photon;
      tracer.trace(i, sink, photon);
      stats.add(photon);
    }
    close_epoch(one_rank, state, tally, stats, &criterion, scene.settings.max_nodes, end);
    done = end;
  }
  return state.forest;
}

std::string depth_histogram(const Forest& forest) {
  std::vector<std::uint64_t> leaves(forest.max_depth() + 1, 0);
  for (NodeId id : forest.current_nodes()) ++leaves[forest.node(id).depth];
  std::string out;
  for (std::size_t d = 0; d < leaves.size(); ++d)
    if (leaves[d]) out += " d" + std::to_string(d) + ":" + std::to_string(leaves[d]);
  return out;
}

// ---- one sphere mode -------------------------------------------------------------------------------------

struct Series {
  Series(std::string l, std::function<double()> p) : label(std::move(l)), pass(std::move(p)) {}
  std::string label;
  std::function<double()> pass;  // one timed pass: rays/s
  std::vector<double> rates;
  Figures figures() const { return summarise(rates); }
};

void print_rate(const Series& s, const char* extra = "") {
  const Figures f = s.figures();
  std::printf("  %-62s %8.3f M / %8.3f M rays/s%s\n", s.label.c_str(), f.best * 1e-6, f.median * 1e-6, extra);
}

void print_ratio(const Series& tracer, const Series& bare) {
  const Figures t = tracer.figures(), b = bare.figures();
  std::printf("    %-30s / %-28s %.3f (best) / %.3f (median)\n", tracer.label.substr(0, 30).c_str(),
              bare.label.substr(0, 28).c_str(), t.best / b.best, t.median / b.median);
}

// The rays of photons [0, photons), logged in an untimed pass, for the bare loops.
std::vector<LoggedRay> log_rays(const Geometry& geometry, const Tracer& tracer, std::uint64_t photons, TraceStats& stats) {
  std::vector<LoggedRay> rays;
  fixtures::NullSink sink;
  geometry.set_ray_log(&rays);
  for (std::uint64_t i = 0; i < photons; ++i) tracer.trace(i, sink, stats);
  geometry.set_ray_log(nullptr);
  return rays;
}

void measure(const Scene& scene, SphereMode mode, const Forest& adaptive, std::uint64_t photons) {
  const bool analytic = mode == SphereMode::analytic;
  const Geometry geometry(scene, mode);
  const Tracer tracer(scene, geometry);
  std::printf("\n== sphere %s ==\n", analytic ? "analytic outside Embree (the default)" : "as Embree user geometry");

  TraceStats stats;
  const std::vector<LoggedRay> rays = log_rays(geometry, tracer, photons, stats);
  std::printf("  %llu photons, %zu rays (%.3f per photon), %.3f diffuse hits per photon, escaped %llu, capped %llu\n",
              (unsigned long long)stats.photons, rays.size(), double(stats.rays) / stats.photons,
              double(stats.diffuse_hits) / stats.photons, (unsigned long long)stats.escaped_photons,
              (unsigned long long)stats.capped_photons);

  UniformGrid grid(scene, g_grid_depth);
  const Forest uniform = Forest::uniform(static_cast<int>(scene.patches.size()), g_grid_depth);
  EpochTally uniform_tally, adaptive_tally;
  TallySink uniform_sink(uniform, uniform_tally), adaptive_sink(adaptive, adaptive_tally);
  std::uint64_t hits_bare = 0, hits_chained = 0, hits_old = 0;
  const Bare honest = analytic ? Bare::sphere_then_embree : Bare::embree_only;
  const std::string bare_what = analytic ? "sphere test + rtcIntersect1" : "rtcIntersect1 (user-geometry sphere)";
  const std::string d = std::to_string(g_grid_depth);

  std::vector<Series> series;
  series.emplace_back("tracer -> UniformGrid depth " + d, [&] { grid.clear(); return trace_pass(tracer, grid, photons, stats); });
  series.emplace_back("bare " + bare_what, [&] { return bare_pass(geometry, scene, rays, honest, false, hits_bare); });
  series.emplace_back("tracer -> TallySink, Forest::uniform depth " + d, [&] {
                      uniform_tally.reset(uniform.size());
                      return trace_pass(tracer, uniform_sink, photons, stats);
                    });
  series.emplace_back("bare " + bare_what + ", chained",
                    [&] { return bare_pass(geometry, scene, rays, honest, true, hits_chained); });
  series.emplace_back("tracer -> TallySink, adaptive forest", [&] {
                      adaptive_tally.reset(adaptive.size());
                      return trace_pass(tracer, adaptive_sink, photons, stats);
                    });
  if (analytic && !scene.spheres.empty())
    series.emplace_back("old reference: rtcIntersect1 on room and box only (no sphere)",
                      [&] { return bare_pass(geometry, scene, rays, Bare::embree_only, false, hits_old); });
  std::uint64_t hits_stream = 0, hits_eight = 0;
  const std::size_t first_packet = series.size();
  if (analytic) {
    series.emplace_back("bare sphere test + rtcIntersect1M, streams of 64",
                        [&] { return bare_packet_pass(geometry, scene, rays, Packet::stream, hits_stream); });
    series.emplace_back("bare sphere test + rtcIntersect8, packets of 8",
                        [&] { return bare_packet_pass(geometry, scene, rays, Packet::eight, hits_eight); });
  }

  for (int rep = 0; rep < g_repeats; ++rep)
    for (Series& s : series) s.rates.push_back(s.pass());

  std::printf("  rates, best / median of %d (loops alternating):\n", g_repeats);
  for (const Series& s : series) print_rate(s);
  std::printf("  bare hits: %llu of %zu rays (chained %llu)\n", (unsigned long long)hits_bare, rays.size(),
              (unsigned long long)hits_chained);
  std::printf("  ratio tracer / bare (target for the adaptive forest >= 0.8):\n");
  for (int t : {0, 2, 4}) print_ratio(series[t], series[1]);
  std::printf("  ratio tracer / chained bare:\n");
  for (int t : {0, 2, 4}) print_ratio(series[t], series[3]);
  if (series.size() > 5 && first_packet > 5) {
    std::printf("  ratio against the old reference (no sphere in the bare loop):\n");
    print_ratio(series[0], series[5]);
  }
  if (series.size() > first_packet) {
    std::printf("  several rays per Embree call against one (same rays; hits %llu and %llu of %llu):\n",
                (unsigned long long)hits_stream, (unsigned long long)hits_eight, (unsigned long long)hits_bare);
    for (std::size_t k = first_packet; k < series.size(); ++k) {
      const Figures p = series[k].figures(), one = series[1].figures();
      std::printf("    %-50s %.3f (best) / %.3f (median)\n", series[k].label.c_str(), p.best / one.best,
                  p.median / one.median);
    }
  }
}

// ---- prototype: the double hit outside Embree, chained, independent, and in waves ---------------------

// Each logged ray's plane (the patch or light Embree finds; nullptr for none or a sphere), found untimed.
std::vector<const ShapePlane*> planes_of(const Geometry& geometry, const Scene& scene, const std::vector<LoggedRay>& rays,
                                         std::vector<ShapePlane>& store) {
  store.clear();
  store.reserve(scene.patches.size() + scene.lights.size());
  for (const Patch& p : scene.patches) store.push_back(ShapePlane::of(p.shape));
  for (const Light& l : scene.lights) store.push_back(ShapePlane::of(l.shape));
  std::vector<const ShapePlane*> out;
  out.reserve(rays.size());
  for (const LoggedRay& r : rays) {
    const SurfaceHit h = geometry.intersect(Vec3(r.org[0], r.org[1], r.org[2]), Vec3(r.dir[0], r.dir[1], r.dir[2]));
    const ShapePlane* p = nullptr;
    if (h.kind == SurfaceKind::patch) p = &store[std::size_t(h.index)];
    if (h.kind == SurfaceKind::light) p = &store[scene.patches.size() + std::size_t(h.index)];
    out.push_back(p);
  }
  return out;
}

enum class Solve { none, independent, chained, sample_independent, sample_chained };

double proto_pass(const Geometry& geometry, const Scene& scene, const std::vector<LoggedRay>& rays,
                  const std::vector<const ShapePlane*>& planes, Solve solve, double& sum) {
  const RTCScene rtc = geometry.embree_scene();
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  double dependency = 0, acc = 0;
  StreamRng rng(1, 2);
  const Frame frame = Frame::from_normal(Vec3(0, 0, 1));
  const bool sample = solve == Solve::sample_independent || solve == Solve::sample_chained;
  const bool chained = solve == Solve::chained || solve == Solve::sample_chained;
  const auto t0 = Clock::now();
  for (std::size_t i = 0; i < rays.size(); ++i) {
    const LoggedRay& r = rays[i];
    const Vec3 o(r.org[0] + dependency, r.org[1], r.org[2]), d(r.dir[0], r.dir[1], r.dir[2]);
    double tmax = INFINITY, t;
    for (const Sphere& s : scene.spheres)
      if (solve_sphere(s.centre, s.radius, o, d, 0.0, tmax, t)) tmax = t;
    RTCRayHit rh = embree_ray(o, d, 0.0, tmax);
    rtcIntersect1(rtc, &context, &rh);
    if (solve != Solve::none && rh.hit.geomID != RTC_INVALID_GEOMETRY_ID && planes[i]) {
      double dist = 0, s = 0, tt = 0;
      planes[i]->solve(o, d, dist, s, tt);
      acc += s + tt;
      double chain = dist + s + tt;
      if (sample) {
        const Vec3 dir = detail::sample_cosine(frame, rng);
        acc += dir.x;
        chain += dir.x + dir.y + dir.z;
      }
      if (chained) dependency = chain * 0.0;
    }
  }
  sum = acc;
  return double(rays.size()) / seconds_since(t0);
}

// Waves of 8: Embree per lane, then the eight lanes' plane solves as one structure-of-arrays loop.
__attribute__((target("avx2"))) double proto_wave_pass(const Geometry& geometry, const Scene& scene, const std::vector<LoggedRay>& rays,
                       const std::vector<const ShapePlane*>& planes, double& sum) {
  constexpr int W = 8;
  const RTCScene rtc = geometry.embree_scene();
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  alignas(64) double ox[W], oy[W], oz[W], dx[W], dy[W], dz[W];
  alignas(64) double px[W], py[W], pz[W], ux[W], uy[W], uz[W], vx[W], vy[W], vz[W], nx[W], ny[W], nz[W], inn[W];
  alignas(64) double out_s[W], out_t[W];
  double acc = 0;
  const auto t0 = Clock::now();
  for (std::size_t first = 0; first + W <= rays.size(); first += W) {
    for (int k = 0; k < W; ++k) {
      const LoggedRay& r = rays[first + k];
      const Vec3 o(r.org[0], r.org[1], r.org[2]), d(r.dir[0], r.dir[1], r.dir[2]);
      double tmax = INFINITY, t;
      for (const Sphere& s : scene.spheres)
        if (solve_sphere(s.centre, s.radius, o, d, 0.0, tmax, t)) tmax = t;
      RTCRayHit rh = embree_ray(o, d, 0.0, tmax);
      rtcIntersect1(rtc, &context, &rh);
      static const ShapePlane none{Vec3(), Vec3(1, 0, 0), Vec3(0, 1, 0), Vec3(0, 0, 1), 1};
      const ShapePlane& p = (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID && planes[first + k]) ? *planes[first + k] : none;
      ox[k] = o.x, oy[k] = o.y, oz[k] = o.z, dx[k] = d.x, dy[k] = d.y, dz[k] = d.z;
      px[k] = p.origin.x, py[k] = p.origin.y, pz[k] = p.origin.z;
      ux[k] = p.edge_u.x, uy[k] = p.edge_u.y, uz[k] = p.edge_u.z;
      vx[k] = p.edge_v.x, vy[k] = p.edge_v.y, vz[k] = p.edge_v.z;
      nx[k] = p.n.x, ny[k] = p.n.y, nz[k] = p.n.z, inn[k] = p.inv_nn;
    }
    for (int k = 0; k < W; ++k) {
      const double denom = dx[k] * nx[k] + dy[k] * ny[k] + dz[k] * nz[k];
      const double dist = ((px[k] - ox[k]) * nx[k] + (py[k] - oy[k]) * ny[k] + (pz[k] - oz[k]) * nz[k]) / denom;
      const double qx = ox[k] + dx[k] * dist - px[k], qy = oy[k] + dy[k] * dist - py[k], qz = oz[k] + dz[k] * dist - pz[k];
      const double cx = qy * vz[k] - qz * vy[k], cy = qz * vx[k] - qx * vz[k], cz = qx * vy[k] - qy * vx[k];
      const double ex = uy[k] * qz - uz[k] * qy, ey = uz[k] * qx - ux[k] * qz, ez = ux[k] * qy - uy[k] * qx;
      out_s[k] = (cx * nx[k] + cy * ny[k] + cz * nz[k]) * inn[k];
      out_t[k] = (ex * nx[k] + ey * ny[k] + ez * nz[k]) * inn[k];
    }
    for (int k = 0; k < W; ++k) acc += out_s[k] + out_t[k];
  }
  sum = acc;
  return double(rays.size()) / seconds_since(t0);
}

void measure_prototype(const Scene& scene, std::uint64_t photons) {
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  TraceStats stats;
  const std::vector<LoggedRay> rays = log_rays(geometry, tracer, photons, stats);
  std::vector<ShapePlane> store;
  const std::vector<const ShapePlane*> planes = planes_of(geometry, scene, rays, store);
  double s1 = 0, s2 = 0, s3 = 0, s4 = 0;
  std::vector<Series> series;
  series.emplace_back("bare sphere test + rtcIntersect1", [&] { return proto_pass(geometry, scene, rays, planes, Solve::none, s1); });
  series.emplace_back("  + plane solve, independent of the next ray", [&] { return proto_pass(geometry, scene, rays, planes, Solve::independent, s2); });
  series.emplace_back("  + plane solve, the next ray waits for it", [&] { return proto_pass(geometry, scene, rays, planes, Solve::chained, s3); });
  series.emplace_back("  + solve + Philox + sample_cosine, independent", [&] { return proto_pass(geometry, scene, rays, planes, Solve::sample_independent, s2); });
  series.emplace_back("  + solve + Philox + sample_cosine, chained", [&] { return proto_pass(geometry, scene, rays, planes, Solve::sample_chained, s3); });
  series.emplace_back("  + plane solve in waves of 8 (SoA loop)", [&] { return proto_wave_pass(geometry, scene, rays, planes, s4); });
  for (int rep = 0; rep < g_repeats; ++rep)
    for (Series& s : series) s.rates.push_back(s.pass());
  std::printf("%zu rays; checksums %.6g %.6g %.6g\n", rays.size(), s2, s3, s4);
  for (const Series& s : series) {
    const Figures f = s.figures(), b = series[0].figures();
    std::printf("  %-50s %8.3f M rays/s  %6.1f ns a ray  (+%5.1f ns)\n", s.label.c_str(), f.best * 1e-6, 1e9 / f.best,
                1e9 / f.best - 1e9 / b.best);
  }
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
  std::string scene_path, tracer_only, mode = "both";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--scene" && i + 1 < argc) {
      scene_path = argv[++i];
    } else if (a == "--grid-depth" && i + 1 < argc) {
      g_grid_depth = std::atoi(argv[++i]);
    } else if (a == "--repeats" && i + 1 < argc) {
      g_repeats = std::max(1, std::atoi(argv[++i]));
    } else if (a == "--mode" && i + 1 < argc) {
      mode = argv[++i];
    } else if (a == "--in-flight" && i + 1 < argc) {
      g_in_flight = std::atoi(argv[++i]);
    } else if (a == "--tracer-only" && i + 1 < argc) {
      tracer_only = argv[++i];
    } else if (a == "-h" || a == "--help") {
      std::printf("usage: %s [PHOTONS] [--scene FILE] [--grid-depth D] [--repeats N] [--mode analytic|user|both]\n"
                  "       [--tracer-only grid|forest|adaptive|null|proto] [--in-flight 0|1|2|4|8]\n", argv[0]);
      return 0;
    } else {
      photons = static_cast<std::uint64_t>(std::strtod(a.c_str(), nullptr));  // accepts 2e6
    }
  }
  enable_ftz_daz();
  const Scene scene = load_or_build_scene1(scene_path);
  std::printf("photons: %llu, one core, %d repetitions (best / median), thread CPU time\n", (unsigned long long)photons, g_repeats);

  // Grown once (untimed) for the adaptive-forest loops.
  Forest adaptive;
  if (tracer_only.empty() || tracer_only == "adaptive") {
    const Geometry analytic_geometry(scene);
    adaptive = grow_adaptive_forest(scene, Tracer(scene, analytic_geometry), 1000000);
    std::printf("adaptive forest after 10^6 photons (method %s): %zu nodes, %zu current; current per depth:%s\n",
                scene.settings.method.c_str(), adaptive.size(), adaptive.current_nodes().size(),
                depth_histogram(adaptive).c_str());
  }

  if (tracer_only == "proto") {
    measure_prototype(scene, photons);
    return 0;
  }
  if (!tracer_only.empty()) {
    const SphereMode m = mode == "user" ? SphereMode::user_geometry : SphereMode::analytic;
    const Geometry geometry(scene, m);
    const Tracer tracer(scene, geometry);
    TraceStats stats;
    std::vector<double> rates;
    UniformGrid grid(scene, g_grid_depth);
    const Forest uniform = Forest::uniform(static_cast<int>(scene.patches.size()), g_grid_depth);
    EpochTally tally;
    fixtures::NullSink null_sink;
    for (int rep = 0; rep < g_repeats; ++rep) {
      if (tracer_only == "grid") {
        grid.clear();
        rates.push_back(trace_pass(tracer, grid, photons, stats));
      } else if (tracer_only == "forest" || tracer_only == "adaptive") {
        const Forest& f = tracer_only == "forest" ? uniform : adaptive;
        tally.reset(f.size());
        TallySink sink(f, tally);
        rates.push_back(trace_pass(tracer, sink, photons, stats));
      } else {
        rates.push_back(trace_pass(tracer, null_sink, photons, stats));
      }
    }
    const Figures f = summarise(rates);
    std::printf("tracer -> %s: %.3f M / %.3f M rays/s\n", tracer_only.c_str(), f.best * 1e-6, f.median * 1e-6);
    return 0;
  }
  if (mode != "user") measure(scene, SphereMode::analytic, adaptive, photons);
  if (mode != "analytic") measure(scene, SphereMode::user_geometry, adaptive, photons);
  return 0;
}
