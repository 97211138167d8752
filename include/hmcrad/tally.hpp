#pragma once
// Epoch tallies: what the ranks collect between two subdivision decisions. Weights are accumulated
// as fixed-point integers (2^-32 resolution on relative weights <= 1, see Tracer::watts_per_weight), so
// the sum over ranks is exact and independent of how photons were split among them; the root converts
// once, in node-id order, when it adds an epoch to the forest.
#include <cstdint>
#include <vector>

#include "hmcrad/hit.hpp"
#include "hmcrad/quadtree.hpp"
#include "hmcrad/transport.hpp"

namespace hmcrad {

inline constexpr double kFixedPointScale = 0x1p32;

inline std::uint64_t to_fixed(double w) { return static_cast<std::uint64_t>(w * kFixedPointScale + 0.5); }
inline double from_fixed(std::uint64_t f) { return static_cast<double>(f) / kFixedPointScale; }

// Per node: hits, weight per channel, squared weight per channel.
class EpochTally {
 public:
  static constexpr int kFields = 1 + 2 * kChannels;

  void reset(std::size_t node_count) { data_.assign(node_count * kFields, 0); }
  void record(NodeId id, const Rgb& weight) {
    std::uint64_t* f = &data_[static_cast<std::size_t>(id) * kFields];
    f[0] += 1;
    for (int c = 0; c < kChannels; ++c) {
      f[1 + c] += to_fixed(weight[c]);
      f[1 + kChannels + c] += to_fixed(weight[c] * weight[c]);
    }
  }
  // Add the (reduced) tally to the forest's nodes and their ancestors, in id order.
  void add_to(Forest& forest) const;

  std::vector<std::uint64_t>& data() { return data_; }
  const std::vector<std::uint64_t>& data() const { return data_; }

 private:
  std::vector<std::uint64_t> data_;
};

// Routes each hit to the deepest node containing it.
class TallySink : public HitSink {
 public:
  TallySink(const Forest& forest, EpochTally& tally) : forest_(forest), tally_(tally) {}
  void record(const Hit& hit) override { tally_.record(forest_.locate(hit.patch, hit.s, hit.t), hit.weight); }

 private:
  const Forest& forest_;
  EpochTally& tally_;
};

// Energy bookkeeping summed exactly over ranks: counts as integers, weights in fixed point per photon.
struct ExactStats {
  static constexpr int kCounts = 6;        // photons, rays, diffuse_hits, capped, escaped, roulette_kills
  static constexpr int kEnergies = 5;      // emitted, absorbed_surfaces, absorbed_lights, escaped, capped
  std::vector<std::uint64_t> data = std::vector<std::uint64_t>(kCounts + kEnergies * kChannels, 0);

  void add(const TraceStats& photon);      // one photon's stats
  TraceStats totals() const;               // converted back to TraceStats
};

}  // namespace hmcrad
