#pragma once
// Energy bookkeeping of traced photons: per photon in double (TraceStats), and summed exactly over
// photons, threads and ranks in fixed point (ExactStats).
#include <cstdint>
#include <vector>

#include "hmcrad/vec3.hpp"

namespace hmcrad {

// In relative weight units (multiply by watts_per_weight()/N for watts). emitted = absorbed_surfaces +
// absorbed_lights + escaped + capped: exactly per photon with roulette off, in expectation with it on.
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

// Counts as integers, weights in fixed point per photon.
struct ExactStats {
  static constexpr int kCounts = 6;        // photons, rays, diffuse_hits, capped, escaped, roulette_kills
  static constexpr int kEnergies = 5;      // emitted, absorbed_surfaces, absorbed_lights, escaped, capped
  std::vector<std::uint64_t> data = std::vector<std::uint64_t>(kCounts + kEnergies * kChannels, 0);

  void add(const TraceStats& photon);      // one photon's stats
  void merge(const ExactStats& other);     // exact
  TraceStats totals() const;               // converted back to TraceStats
};

}  // namespace hmcrad
