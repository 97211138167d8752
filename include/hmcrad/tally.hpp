#pragma once
// Epoch tallies: what the ranks collect between two subdivision decisions. Weights are accumulated
// as fixed-point integers (2^-32 resolution on relative weights <= 1, see Tracer::watts_per_weight), so
// the sum over ranks is exact and independent of how photons were split among them; the root converts
// once, in node-id order, when it adds an epoch to the forest.
#include <algorithm>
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
  void prefetch(NodeId id) const { __builtin_prefetch(&data_[static_cast<std::size_t>(id) * kFields], 1); }
  // Add the (reduced) tally to the forest's nodes and their ancestors, in id order.
  void add_to(Forest& forest) const;

  std::vector<std::uint64_t>& data() { return data_; }
  const std::vector<std::uint64_t>& data() const { return data_; }

 private:
  std::vector<std::uint64_t> data_;
};

// Routes each hit to the deepest node containing it: the node Forest::locate finds. The descent reads
// a compact copy of the forest's first_child links (4 bytes a node instead of a 104-byte Node; for a
// scene1 forest of 10^6 photons, 76 kB instead of 2 MB, so it stays in cache), taken at construction
// and taken again whenever the forest's node array has changed size or place (a split adds nodes). A
// forest overwritten in place by another of the same size (copy-assigned) needs a new sink.
class TallySink : public HitSink {
 public:
  TallySink(const Forest& forest, EpochTally& tally) : forest_(forest), tally_(tally) { snapshot(); }
  void record(const Hit& hit) override { tally_.record(locate(hit.patch, hit.s, hit.t), hit.weight); }
  // record() in two steps, for the tracer (see UniformGrid::prepare): the node, its tally row loading.
  NodeId prepare(const Hit& hit) {
    const NodeId id = locate(hit.patch, hit.s, hit.t);
    tally_.prefetch(id);
    return id;
  }
  void commit(NodeId id, const Rgb& weight) { tally_.record(id, weight); }

  // Forest::locate(patch, s, t), by the same descent (see descend() in quadtree.hpp).
  NodeId locate(int patch, double s, double t) {
    if (forest_.size() != first_child_.size() || forest_.nodes().data() != nodes_seen_) snapshot();
    const std::size_t p = static_cast<std::size_t>(patch);
    return descend(
        roots_.at(p), root_cell_[p], s, t, [this](NodeId id) { return first_child_[std::size_t(id)] != kNoNode; },
        [this](NodeId id, int c) { return first_child_[std::size_t(id)] + NodeId(c); });
  }

 private:
  void snapshot() {
    first_child_.resize(forest_.size());
    for (std::size_t i = 0; i < first_child_.size(); ++i) first_child_[i] = forest_.node(NodeId(i)).first_child;
    roots_.resize(std::size_t(forest_.patch_count()));
    root_cell_.resize(roots_.size());
    for (int p = 0; p < forest_.patch_count(); ++p) {
      roots_[std::size_t(p)] = forest_.root(p);
      root_cell_[std::size_t(p)] = forest_.node(forest_.root(p)).cell;
    }
    nodes_seen_ = forest_.nodes().data();
  }

  const Forest& forest_;
  EpochTally& tally_;
  std::vector<NodeId> first_child_, roots_;
  std::vector<Cell> root_cell_;
  const Node* nodes_seen_ = nullptr;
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
