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

// One node's structure: what every rank holds (its statistics are the root's, see statistics.hpp). A
// small value type; the forest stores each field as its own array.
struct Node {
  NodeId parent = kNoNode;
  NodeId first_child = kNoNode;  // children are first_child + c, c = (s-high ? 1 : 0) + (t-high ? 2 : 0)
  std::int32_t patch = 0;
  std::uint8_t depth = 0;        // the root is depth 0
  Role role = Role::current;
  std::uint32_t ix = 0, iy = 0;  // bounds: s in [ix, ix+1] / 2^depth, t in [iy, iy+1] / 2^depth
  std::uint64_t start_photon = 0;  // global photon count when this node started collecting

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

// The structure of the forest (structure of arrays: one array per field, indexed by NodeId). Every
// rank holds the same structure and applies the same splits; the counts live apart, on the root only.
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
  std::size_t size() const { return first_child_.size(); }
  int max_depth() const { return max_depth_; }

  // One node's fields, gathered.
  Node node(NodeId id) const;
  // Every node in id order (a copy, for validation, comparison and storage).
  std::vector<Node> nodes() const;
  // Single fields, for the loops that read only one (the descent, the decision, the files).
  NodeId parent(NodeId id) const { return parent_[id]; }
  NodeId first_child(NodeId id) const { return first_child_[id]; }
  Role role(NodeId id) const { return role_[id]; }
  std::uint8_t depth(NodeId id) const { return depth_[id]; }
  std::uint64_t start_photon(NodeId id) const { return start_photon_[id]; }
  bool has_children(NodeId id) const { return first_child_[id] != kNoNode; }
  const std::vector<NodeId>& first_children() const { return first_child_; }
  const std::vector<NodeId>& roots() const { return roots_; }

  // The deepest existing node containing (s, t) on `patch` (s, t clamped to [0,1]).
  NodeId locate(int patch, double s, double t) const;

  // Split a current node: its preview children become current, and new preview children (starting
  // at photon_now) are created below each unless at the depth limit. Splits are applied in the same
  // order on every rank, so ids agree everywhere. New nodes are appended: existing ids never change.
  void split(NodeId current, std::uint64_t photon_now);

  // Number of nodes a split of `current` would create (0 at the depth limit, else 16).
  std::size_t split_cost(NodeId current) const;

  std::vector<NodeId> current_nodes() const;  // in id order
  std::vector<std::uint64_t> nodes_per_depth() const;  // all roles; index = depth, max_depth()+1 entries

  // Rebuild from stored nodes (checkpoint, results file); validates the structure, throws on corruption.
  static Forest from_nodes(const std::vector<Node>& nodes, int patch_count, int max_depth);

 private:
  NodeId push(const Node& n);
  NodeId add_children(NodeId parent, Role role, std::uint64_t photon_now);

  std::vector<NodeId> parent_, first_child_;
  std::vector<std::int32_t> patch_;
  std::vector<std::uint8_t> depth_;
  std::vector<Role> role_;
  std::vector<std::uint32_t> ix_, iy_;
  std::vector<std::uint64_t> start_photon_;
  std::vector<NodeId> roots_;
  int max_depth_ = 0;
};

}  // namespace hmcrad
