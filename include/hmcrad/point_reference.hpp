#pragma once
// An independent reference: irradiance at world points by backward path tracing with next-event
// estimation (Kajiya's path integral, sampled from the receiver), on the same Embree scene as the
// photon tracer but sharing none of its estimator. Each point gets a mean over independent paths and
// the standard error of that mean, so a comparison can weigh its own noise.
//
// The estimator at a diffuse vertex x (normal n) of a path with throughput T (T = 1 at the probed
// point; irradiance units, E = integral of L cos over the hemisphere):
//  * next-event estimation: a light chosen by power (probability p_l), a uniform point y on it,
//    T * Phi_l cos_x cos_y / (pi d^2 p_l) if the segment x-y is unoccluded (spheres occlude shadow rays);
//  * a cosine-distributed direction continues the path, so the hemisphere integral is pi L(hit).
//    At a diffuse front hit T *= reflectance (pi L_out = rho E there) and the vertex repeats.
//  * A light hit right after a diffuse vertex adds nothing (next-event estimation counted it). Light
//    seen only through glass cannot be reached by a shadow ray, so a light hit after one or more glass
//    interactions (Fresnel-chosen reflection or refraction, weight unchanged as in the photon tracer)
//    adds T * Phi_l / A_l (= pi L_e). That is how the caustic enters: by the path itself, unbiased, with
//    its variance in the standard error.
//  * Back sides of patches and lights absorb (as for photons); Russian roulette on max(T) below 0.1.
#include <cstdint>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/random.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad {

struct PointEstimate {
  Rgb irradiance;  // mean over paths, W/m^2 per channel
  Rgb std_error;   // standard error of that mean (sample standard deviation / sqrt(paths))
  std::uint64_t paths = 0;
};

class PathTracer {
 public:
  PathTracer(const Scene& scene, const Geometry& geometry);

  // One path's estimate of the irradiance on the front side of `patch` at `point` (on the patch).
  Rgb sample(int patch, const Vec3& point, PhotonRng& rng) const;

  // `paths` independent paths at one point; stream k uses the random numbers (seed, stream * 2^32 + k),
  // so the answer depends on (seed, stream, paths) only, never on threads.
  PointEstimate estimate(int patch, const Vec3& point, std::uint64_t seed, std::uint64_t stream,
                         std::uint64_t paths) const;

 private:
  Rgb next_event(const Vec3& x, const Vec3& n, PhotonRng& rng) const;

  const Scene& scene_;
  const Geometry& geometry_;
  std::vector<double> light_cdf_;         // by power summed over channels, as photons are emitted
  std::vector<double> light_probability_;
  std::vector<Frame> patch_frame_;
  std::vector<Vec3> light_normal_;
};

struct ReferencePoint {
  int patch = -1;
  Vec3 point;  // on the patch
};

// About `count` area-uniform points over the diffuse patches, stratified by patch: patch p gets
// max(1, round(count A_p / A)) points, uniform on it, from Philox(seed, p); each stands for the area
// A_p / (its patch's count), the weight of an area-weighted RMS over the points.
struct AreaPoint {
  ReferencePoint at;
  double area = 0;
};
std::vector<AreaPoint> area_uniform_points(const Scene& scene, std::size_t count, std::uint64_t seed);

// Every point with `paths` paths, point i on stream i, on `threads` threads (0: all cores).
std::vector<PointEstimate> estimate_points(const PathTracer& tracer, const std::vector<ReferencePoint>& points,
                                           std::uint64_t seed, std::uint64_t paths, unsigned threads = 0);

}  // namespace hmcrad
