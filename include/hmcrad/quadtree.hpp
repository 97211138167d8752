#pragma once
// The forest of quad-trees, one per diffuse patch, over the patch's parameter square (s, t) in [0,1]^2
// (Tobler et al.; paper section 2). Nodes live in one flat array with dense, stable integer ids, so that
// epoch tallies are plain arrays indexed by id (reduced over MPI) and the structure serialises as arrays.
//
// Layers: the `current` nodes tile each patch and form the piecewise-constant answer; every current
// node below the depth limit has four `preview` children that gauge it; nodes above the current layer
// are `interior`. A hit is tallied at the deepest node containing it and counted at every ancestor too
// (equivalent to the paper's "registered at each level"), so a node's hits always equal the sum of its
// children's hits since the children were created.
#include <cstdint>
#include <vector>

#include "hmcrad/vec3.hpp"

namespace hmcrad {

using NodeId = std::int32_t;
inline constexpr NodeId kNoNode = -1;
// Deepest depth a forest may have: ix, iy are 32-bit and 2^depth must be exact in a double.
inline constexpr int kMaxTreeDepth = 30;

enum class Role : std::uint8_t { interior = 0, current = 1, preview = 2 };

struct Node {
  NodeId parent = kNoNode;
  NodeId first_child = kNoNode;  // children are first_child + c, c = (s-high ? 1 : 0) + (t-high ? 2 : 0)
  std::int32_t patch = 0;
  std::uint8_t depth = 0;        // the root is depth 0
  Role role = Role::current;
  std::uint32_t ix = 0, iy = 0;  // bounds: s in [ix, ix+1] / 2^depth, t in [iy, iy+1] / 2^depth
  std::uint64_t start_photon = 0;  // global photon count when this node started collecting

  // Received since start_photon.
  std::uint64_t hits = 0;
  Rgb weight;     // sum of hit weights per channel
  Rgb weight_sq;  // sum of squared hit weights per channel (for the variance criterion)

  // Hits this node had when its current preview children were created; hits - preview_base is what
  // the children have seen between them.
  std::uint64_t preview_base = 0;
  std::uint32_t next_stage = 0;  // index into the stage table of the next test

  double s0() const { return double(ix) / double(1u << depth); }
  double t0() const { return double(iy) / double(1u << depth); }
  double size() const { return 1.0 / double(1u << depth); }  // side length in (s, t)
  double area_fraction() const { return size() * size(); }   // of the patch
  bool has_children() const { return first_child != kNoNode; }
  bool contains(double s, double t) const {
    return s >= s0() && s <= s0() + size() && t >= t0() && t <= t0() + size();
  }
  bool operator==(const Node&) const = default;
};

class Forest {
 public:
  Forest() = default;

  // Adaptive: one current root per patch, each with four preview children, collecting from photon 0;
  // with min_depth > 0 the current layer starts at that depth instead (all nodes split before photon 0).
  // Throws std::invalid_argument unless 0 <= max_depth <= kMaxTreeDepth.
  static Forest adaptive(int patch_count, int max_depth, int min_depth = 0);
  // Uniform a-priori grid: every patch subdivided to `depth`, its 4^depth leaves current, no previews
  // (max_depth() == depth).
  static Forest uniform(int patch_count, int depth);

  int patch_count() const { return static_cast<int>(roots_.size()); }
  NodeId root(int patch) const { return roots_[patch]; }
  std::size_t size() const { return nodes_.size(); }
  const Node& node(NodeId id) const { return nodes_[id]; }
  const std::vector<Node>& nodes() const { return nodes_; }
  int max_depth() const { return max_depth_; }

  // The deepest existing node containing (s, t) on `patch` (s, t clamped to [0,1]).
  NodeId locate(int patch, double s, double t) const;

  // Add a tally collected at node `id` (a deepest node) to it and to all of its ancestors.
  void add(NodeId id, std::uint64_t hits, const Rgb& weight, const Rgb& weight_sq);

  // Split a current node: its preview children become current, keeping what they collected, and new
  // preview children (starting at photon_now) are created below each unless at the depth limit.
  // Splits are applied in the same order on every rank, so ids agree everywhere.
  void split(NodeId current, std::uint64_t photon_now);

  // Number of nodes a split of `current` would create (0 at the depth limit, else 16).
  std::size_t split_cost(NodeId current) const;

  // The criteria record which stage a current node is tested at next (see refine.hpp).
  void set_next_stage(NodeId id, std::uint32_t next_stage);

  std::vector<NodeId> current_nodes() const;  // in id order
  std::vector<std::uint64_t> nodes_per_depth() const;  // all roles; index = depth, max_depth()+1 entries

  // Rebuild from stored nodes (checkpoint, results file); validates the structure, throws on corruption.
  static Forest from_nodes(std::vector<Node> nodes, int patch_count, int max_depth);

 private:
  NodeId add_children(NodeId parent, Role role, std::uint64_t photon_now);

  std::vector<Node> nodes_;
  std::vector<NodeId> roots_;
  int max_depth_ = 0;
};

}  // namespace hmcrad
