#pragma once
// The forest of quad-trees, one per diffuse patch, over the patch's parameter square (s, t) in [0,1]^2
// (Tobler et al.; paper section 2), or over a triangle patch's (s, t) >= 0, s + t <= 1, which splits
// into four at its edge midpoints (docs/triangle-elements.md has the addressing). Nodes live in one flat array with dense, stable integer ids, so that
// epoch tallies are plain arrays indexed by id (reduced over MPI) and the structure serialises as arrays.
//
// Layers: the `current` nodes tile each patch and form the piecewise-constant answer; every current
// node below the depth limit has four `preview` children that gauge it; nodes above the current layer
// are `interior`. A hit is tallied at the deepest node containing it and counted at every ancestor too
// (equivalent to the paper's "registered at each level"), so a node's hits always equal the sum of its
// children's hits since the children were created.
#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <vector>

#include "hmcrad/vec3.hpp"

namespace hmcrad {

using NodeId = std::int32_t;
inline constexpr NodeId kNoNode = -1;
// Deepest depth a forest may have: ix, iy are 32-bit and 2^depth must be exact in a double.
inline constexpr int kMaxTreeDepth = 30;

enum class Role : std::uint8_t { interior = 0, current = 1, preview = 2 };

// The shape of a node's cell in its patch's (s, t), all inside the square [ix, ix+1] x [iy, iy+1] / 2^depth:
// square: that square. triangle: its lower-left half, corners (ix, iy), (ix+1, iy), (ix, iy+1), oriented as
// the root triangle. triangle_flipped: its upper-right half, rotated 180 degrees: corners (ix+1, iy+1),
// (ix, iy+1), (ix+1, iy) in that (origin, edge_u, edge_v) order. A triangle root is a `triangle`.
enum class Cell : std::uint8_t { square = 0, triangle = 1, triangle_flipped = 2 };

// Child c's cell and indices (the one rule add_children and the validation share):
// square: c = (s-high ? 1 : 0) + (t-high ? 2 : 0). triangle: 0 at the node's origin corner, 1 at its
// edge_u corner, 2 at its edge_v corner (each the same orientation as the node), 3 the middle, rotated.
struct ChildCell {
  Cell cell;
  std::uint32_t ix, iy;
};
inline ChildCell child_cell(Cell cell, std::uint32_t ix, std::uint32_t iy, int c) {
  const std::uint32_t hs = std::uint32_t(c & 1), ht = std::uint32_t(c >> 1);
  switch (cell) {
    case Cell::square: return {Cell::square, 2 * ix + hs, 2 * iy + ht};
    case Cell::triangle:
      return c == 3 ? ChildCell{Cell::triangle_flipped, 2 * ix, 2 * iy} : ChildCell{Cell::triangle, 2 * ix + hs, 2 * iy + ht};
    case Cell::triangle_flipped:
      return c == 3 ? ChildCell{Cell::triangle, 2 * ix + 1, 2 * iy + 1}
                    : ChildCell{Cell::triangle_flipped, 2 * ix + 1 - hs, 2 * iy + 1 - ht};
  }
  return {cell, ix, iy};
}

// One node's structure: what every rank holds (its statistics are the root's, see statistics.hpp). A
// small value type; the forest stores each field as its own array.
struct Node {
  NodeId parent = kNoNode;
  NodeId first_child = kNoNode;  // children are first_child + c, c = (s-high ? 1 : 0) + (t-high ? 2 : 0)
  std::int32_t patch = 0;
  std::uint8_t depth = 0;        // the root is depth 0
  Role role = Role::current;
  Cell cell = Cell::square;      // the shape within the square below
  std::uint32_t ix = 0, iy = 0;  // bounding square: s in [ix, ix+1] / 2^depth, t in [iy, iy+1] / 2^depth
  std::uint64_t start_photon = 0;  // global photon count when this node started collecting

  double s0() const { return double(ix) / double(1u << depth); }
  double t0() const { return double(iy) / double(1u << depth); }
  double size() const { return 1.0 / double(1u << depth); }  // side length in (s, t) of the bounding square
  double area_fraction() const { return size() * size(); }   // of the patch (4^-depth for every cell)
  bool has_children() const { return first_child != kNoNode; }
  bool is_triangle() const { return cell != Cell::square; }
  // The node's own coordinates (a, b) of the patch point (s, t): a, b in [0,1] inside a square cell;
  // a, b >= 0, a + b <= 1 inside a triangle (a along its edge_u, b along its edge_v).
  void local(double s, double t, double& a, double& b) const {
    a = (s - s0()) / size();
    b = (t - t0()) / size();
    if (cell == Cell::triangle_flipped) a = 1 - a, b = 1 - b;
  }
  // The patch point (s, t) at the node's own coordinates (a, b).
  void patch_point(double a, double b, double& s, double& t) const {
    if (cell == Cell::triangle_flipped) a = 1 - a, b = 1 - b;
    s = s0() + a * size();
    t = t0() + b * size();
  }
  bool contains(double s, double t) const {
    double a, b;
    local(s, t, a, b);
    if (!is_triangle()) return a >= 0 && a <= 1 && b >= 0 && b <= 1;
    return a >= 0 && b >= 0 && a + b <= 1;
  }
  bool operator==(const Node&) const = default;
};

// The fixed-point coordinate of the descent: S = floor(s 2^30), s clamped into [0, 1] (NaN to 0).
inline std::uint32_t descent_fixed(double x) {
  constexpr std::uint32_t kOne = 1u << kMaxTreeDepth;
  if (!(x >= 0.0)) return 0u;  // also NaN
  return x >= 1.0 ? kOne : static_cast<std::uint32_t>(x * 0x1p30);
}

// The same on a square root, where s == 1 ends in the last cell.
inline std::uint32_t descent_fixed_square(double x) {
  return std::min(descent_fixed(x), (1u << kMaxTreeDepth) - 1);
}

// 2^-e for 0 <= e <= 1022, exactly, from its bits: the descent's coordinates are divided by powers of
// two, and multiplying by the exact reciprocal gives the same double without a division.
inline double exact_power_of_two_inverse(int e) {
  return std::bit_cast<double>(static_cast<std::uint64_t>(1023 - e) << 52);
}

// The square descent from `id`, a node at `depth` that contains (S, T) (S, T < 2^30): the child at
// depth d is bit 29 - d of S plus twice that of T. With `local`, the point's own coordinates in the
// node found: the bits below its depth, in units of 2^-(30 - depth) of its side.
template <class Id, class HasChildren, class Child>
Id descend_square(Id id, int depth, std::uint32_t S, std::uint32_t T, HasChildren&& has_children, Child&& child,
                  std::array<double, 2>* local = nullptr) {
  int bit = kMaxTreeDepth - 1 - depth;
  for (; has_children(id); --bit) id = child(id, static_cast<int>(((S >> bit) & 1u) | (((T >> bit) & 1u) << 1)));
  if (local) {
    const std::uint32_t mask = (1u << (bit + 1)) - 1;
    const double inverse = exact_power_of_two_inverse(bit + 1);
    *local = {double(S & mask) * inverse, double(T & mask) * inverse};
  }
  return id;
}

// The descent from a root to the deepest node containing (s, t), by exact integer arithmetic on
// S = floor(s 2^30), T = floor(t 2^30) (s, t clamped into the root's cell). has_children(id) and
// child(id, c) walk the caller's tree: Forest::locate and the triangulation's lookup tree share this
// with their own arrays.
// Square roots (why by bits: src/quadtree.cpp): descend_square from the root.
// Triangle roots, in the node's own integer coordinates (S, T >= 0, S + T <= n, n = 2^(30 - d)) with
// h = n / 2: S >= h -> child 1 (S -= h); else T >= h -> child 2 (T -= h); else S + T < h -> child 0;
// else child 3, whose own coordinates are (h - S, h - T) (it is rotated 180 degrees). A point on a
// shared edge goes to the child tested first; every point of the triangle lands in exactly one leaf.
// With `local`, also the point's own coordinates (a, b) in the node found (Node::local, to 2^-30 of
// the patch), which the descent has at hand: the tally's moments need them.
template <class Id, class HasChildren, class Child>
Id descend(Id id, Cell root, double s, double t, HasChildren&& has_children, Child&& child,
           std::array<double, 2>* local = nullptr) {
  constexpr std::uint32_t kOne = 1u << kMaxTreeDepth;
  if (root == Cell::square)
    return descend_square(id, 0, descent_fixed_square(s), descent_fixed_square(t), has_children, child, local);
  std::uint32_t S = descent_fixed(s), T = std::min(descent_fixed(t), kOne - S);
  int log_n = kMaxTreeDepth;  // the node's side in the integer coordinates is 2^log_n
  for (std::uint32_t h = kOne / 2; has_children(id); h /= 2, --log_n) {
    int c;
    if (S >= h) {
      c = 1, S -= h;
    } else if (T >= h) {
      c = 2, T -= h;
    } else if (S + T < h) {
      c = 0;
    } else {
      c = 3, S = h - S, T = h - T;
    }
    id = child(id, c);
  }
  if (local) {
    const double inverse = exact_power_of_two_inverse(log_n);
    *local = {double(S) * inverse, double(T) * inverse};
  }
  return id;
}

// The structure of the forest (structure of arrays: one array per field, indexed by NodeId). Every
// rank holds the same structure and applies the same splits; the counts live apart, on the root only.
class Forest {
 public:
  Forest() = default;

  // Adaptive: one current root per patch (a square or a triangle cell, as `roots` says), each with four
  // preview children, collecting from photon 0; patch p's current layer starts at start_depth[p] instead
  // where that is > 0 (its nodes split before photon 0, level by level, in id order).
  // Throws std::invalid_argument unless 0 <= max_depth <= kMaxTreeDepth and the sizes agree.
  static Forest adaptive(const std::vector<Cell>& roots, int max_depth, const std::vector<int>& start_depth);
  // All roots squares, all starting at min_depth.
  static Forest adaptive(int patch_count, int max_depth, int min_depth = 0);
  // Uniform a-priori grid: every patch subdivided to `depth`, its 4^depth leaves current, no previews
  // (max_depth() == depth).
  static Forest uniform(const std::vector<Cell>& roots, int depth);
  static Forest uniform(int patch_count, int depth) { return uniform(std::vector<Cell>(std::size_t(std::max(0, patch_count)), Cell::square), depth); }

  int patch_count() const { return static_cast<int>(roots_.size()); }
  NodeId root(int patch) const { return roots_[patch]; }
  std::size_t size() const { return first_child_.size(); }
  int max_depth() const { return max_depth_; }
  // Room for `nodes` nodes in every per-node array, so that splits up to that size never move them.
  void reserve(std::size_t nodes);
  static constexpr std::size_t kBytesPerNode = 2 * sizeof(NodeId) + sizeof(std::int32_t) + sizeof(std::uint8_t) +
                                               sizeof(Role) + sizeof(Cell) + 2 * sizeof(std::uint32_t) +
                                               sizeof(std::uint64_t);

  // One node's fields, gathered.
  Node node(NodeId id) const;
  // Every node in id order (a copy, for validation, comparison and storage).
  std::vector<Node> nodes() const;
  // Single fields, for the loops that read only one (the descent, the decision, the files).
  NodeId parent(NodeId id) const { return parent_[id]; }
  NodeId first_child(NodeId id) const { return first_child_[id]; }
  Role role(NodeId id) const { return role_[id]; }
  Cell cell(NodeId id) const { return cell_[id]; }
  std::uint8_t depth(NodeId id) const { return depth_[id]; }
  std::uint64_t start_photon(NodeId id) const { return start_photon_[id]; }
  bool has_children(NodeId id) const { return first_child_[id] != kNoNode; }
  const std::vector<NodeId>& first_children() const { return first_child_; }
  const std::vector<NodeId>& roots() const { return roots_; }

  Cell root_cell(int patch) const { return lookup_patch_[std::size_t(patch)].cell; }

  // The deepest existing node containing (s, t) on `patch` (s, t clamped to [0,1], and for a triangle
  // patch t lowered until s + t <= 1): the node descend() finds from the patch's root. With `local`,
  // also the point's own coordinates in that node (see descend). Square patches start the descent
  // from the lookup table below instead of the root; the node found is the same.
  NodeId locate(int patch, double s, double t, std::array<double, 2>* local = nullptr) const;
  // The lookup table's depth on a patch (0 for triangle patches) and the node locate starts from (for
  // the tests: it must be the found node's ancestor at that depth, or the node itself above it).
  // Starts loading the lookup entry locate(patch, s, t) will start from (square patches; a hint only).
  void prefetch_lookup(int patch, double s, double t) const;
  int lookup_depth(int patch) const { return lookup_patch_.at(std::size_t(patch)).k; }
  NodeId lookup_start(int patch, double s, double t) const;

  // Split a current node: its preview children become current, and new preview children (starting
  // at photon_now) are created below each unless at the depth limit. Splits are applied in the same
  // order on every rank, so ids agree everywhere. New nodes are appended: existing ids never change.
  void split(NodeId current, std::uint64_t photon_now);

  // Number of nodes a split of `current` would create (0 at the depth limit, else 16).
  std::size_t split_cost(NodeId current) const;

  std::vector<NodeId> current_nodes() const;  // in id order
  std::size_t current_count() const;          // current_nodes().size(), without building the list
  std::vector<std::uint64_t> nodes_per_depth() const;  // all roles; index = depth, max_depth()+1 entries

  // Rebuild from stored nodes (checkpoint, results file); validates the structure, throws on corruption.
  static Forest from_nodes(const std::vector<Node>& nodes, int patch_count, int max_depth);

 private:
  NodeId push(const Node& n);
  NodeId add_root(int patch, Cell cell);
  NodeId add_children(NodeId parent, Role role, std::uint64_t photon_now);
  void lookup_added(NodeId parent);
  void rebuild_lookup(int patch, int k);
  struct LookupPatch;
  NodeId lookup_entry(const LookupPatch& p, std::uint32_t S, std::uint32_t T) const;
  const NodeId* lookup_slot(const LookupPatch& p, std::uint32_t S, std::uint32_t T) const;

  std::vector<NodeId> parent_, first_child_;
  std::vector<std::int32_t> patch_;
  std::vector<std::uint8_t> depth_;
  std::vector<Role> role_;
  std::vector<Cell> cell_;
  std::vector<std::uint32_t> ix_, iy_;
  std::vector<std::uint64_t> start_photon_;
  std::vector<NodeId> roots_;
  int max_depth_ = 0;

  // The descent's shortcut on square patches. A hit's node used to be found from the patch's root,
  // one dependent load of first_child per level (up to max_depth of them). Each square patch keeps a
  // 2^k x 2^k table: entry (T >> (30 - k)) 2^k + (S >> (30 - k)) is the deepest node whose cell holds
  // that whole table cell (a node of depth k, or a leaf above it); the descent finishes from there.
  // k grows with the patch's deepest node, while 4^k <= 2 (the patch's nodes) (about 11 bytes a node)
  // and k <= kLookupDepth. Kept up to date in add_children: a split rewrites only the entries under
  // its new nodes, and a patch's table is rebuilt only when its k grows (the old one is left unused in
  // lookup_: at most a third more). Triangle patches descend from the root.
  static constexpr int kLookupDepth = 8;
  struct LookupPatch {
    NodeId root = kNoNode;
    Cell cell = Cell::square;
    std::uint8_t k = 0;        // the table's depth
    std::uint8_t deepest = 0;  // of the patch's nodes
    std::uint32_t offset = 0;  // of its table in lookup_
    std::uint32_t nodes = 0;   // on the patch
  };
  std::vector<LookupPatch> lookup_patch_;
  std::vector<NodeId> lookup_;
};

inline const NodeId* Forest::lookup_slot(const LookupPatch& p, std::uint32_t S, std::uint32_t T) const {
  const int shift = kMaxTreeDepth - p.k;
  return &lookup_[p.offset + ((T >> shift) << p.k) + (S >> shift)];
}
inline NodeId Forest::lookup_entry(const LookupPatch& p, std::uint32_t S, std::uint32_t T) const {
  return *lookup_slot(p, S, T);
}

inline NodeId Forest::locate(int patch, double s, double t, std::array<double, 2>* local) const {
  const LookupPatch& p = lookup_patch_.at(std::size_t(patch));
  const NodeId* first_child = first_child_.data();
  const auto has_children = [first_child](NodeId id) { return first_child[id] != kNoNode; };
  const auto child = [first_child](NodeId id, int c) { return first_child[id] + NodeId(c); };
  if (p.cell != Cell::square) return descend(p.root, p.cell, s, t, has_children, child, local);
  const std::uint32_t S = descent_fixed_square(s), T = descent_fixed_square(t);
  const NodeId start = lookup_entry(p, S, T);
  return descend_square(start, depth_[std::size_t(start)], S, T, has_children, child, local);
}

inline void Forest::prefetch_lookup(int patch, double s, double t) const {
  const LookupPatch& p = lookup_patch_[std::size_t(patch)];
  if (p.cell != Cell::square) return;
  __builtin_prefetch(lookup_slot(p, descent_fixed_square(s), descent_fixed_square(t)));
}

inline NodeId Forest::lookup_start(int patch, double s, double t) const {
  const LookupPatch& p = lookup_patch_.at(std::size_t(patch));
  if (p.cell != Cell::square) return p.root;
  return lookup_entry(p, descent_fixed_square(s), descent_fixed_square(t));
}

}  // namespace hmcrad
