#pragma once
// One photon's path (particle tracing): emission from the lights by power, uniform over area and
// cosine-distributed; at each diffuse hit the incoming weight is recorded, then the weight is scaled by
// the reflectance (absorption suppressed, as the paper does) and the photon reflected cosine-distributed,
// with Russian roulette below a weight threshold; glass spheres are smooth dielectrics (Fresnel choice
// of reflection or refraction, total internal reflection). Pattanaik's reflect-or-absorb is an option.
#include <cstdint>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/hit.hpp"
#include "hmcrad/random.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad {

// Energy bookkeeping of traced photons, in relative weight units (multiply by watts_per_weight()/N
// for watts). emitted = absorbed_surfaces + absorbed_lights + escaped + capped: exactly per photon with
// roulette off, in expectation with roulette on.
struct TraceStats {
  std::uint64_t photons = 0;
  std::uint64_t rays = 0;             // intersect calls
  std::uint64_t diffuse_hits = 0;     // hits recorded
  std::uint64_t capped_photons = 0;   // ended by the path-length cap
  std::uint64_t escaped_photons = 0;  // left the scene
  std::uint64_t roulette_kills = 0;
  Rgb emitted, absorbed_surfaces, absorbed_lights, escaped, capped;

  void merge(const TraceStats& o);
};

// Dielectric interface physics, named as in the literature (exposed for tests).
double fresnel_dielectric(double cos_i, double eta_i, double eta_t);  // unpolarised reflectance
// Refract unit direction d about unit normal n facing the incoming side; false on total internal reflection.
bool refract(const Vec3& d, const Vec3& n, double eta_ratio, Vec3& out);
Vec3 reflect(const Vec3& d, const Vec3& n);

class Tracer {
 public:
  Tracer(const Scene& scene, const Geometry& geometry);

  // Trace photon `index` of the run: its random numbers come from (seed, index) only.
  void trace(std::uint64_t index, HitSink& sink, TraceStats& stats) const;

  // Watts carried by one unit of relative weight when summed over N photons and divided by N:
  // irradiance = sum(weights) * watts_per_weight() / (N * area).
  double watts_per_weight() const { return watts_per_weight_; }

 private:
  const Scene& scene_;
  const Geometry& geometry_;
  std::uint64_t seed_;
  double watts_per_weight_ = 1;
  std::vector<double> light_cdf_;     // light choice by power summed over channels
  std::vector<Rgb> emission_weight_;  // relative weight a photon of each light starts with
  template <class Sink>
  void trace_with(std::uint64_t index, Sink& sink, TraceStats& stats) const;  // trace()'s body

  struct PatchData {
    Frame frame;  // about the front normal, for cosine sampling; frame.n is the unit normal
    Parallelogram shape;
    Rgb reflectance;
    double mean_reflectance;
  };
  std::vector<PatchData> patch_data_;
  std::vector<Frame> light_frame_;  // about each front normal, for cosine sampling
};

}  // namespace hmcrad
