// The forest of quad-trees: construction, lookup, tallies, splits and validation (paper section 2).
#include "hmcrad/quadtree.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hmcrad {

namespace {

void check_depth(int depth, const char* what) {
  if (depth < 0 || depth > kMaxTreeDepth)
    throw std::invalid_argument(std::string(what) + " " + std::to_string(depth) + " is outside [0, " +
                                std::to_string(kMaxTreeDepth) + "]");
}

Node make_root(int patch, Cell cell) {
  Node root;
  root.patch = patch;
  root.cell = cell;
  root.role = Role::current;
  return root;
}

void check_roots(const std::vector<Cell>& roots) {
  for (Cell c : roots)
    if (c != Cell::square && c != Cell::triangle)
      throw std::invalid_argument("a root is a square or an unflipped triangle");
}

}  // namespace

NodeId Forest::push(const Node& n) {
  const auto id = static_cast<NodeId>(first_child_.size());
  parent_.push_back(n.parent);
  first_child_.push_back(n.first_child);
  patch_.push_back(n.patch);
  depth_.push_back(n.depth);
  role_.push_back(n.role);
  cell_.push_back(n.cell);
  ix_.push_back(n.ix);
  iy_.push_back(n.iy);
  start_photon_.push_back(n.start_photon);
  return id;
}

void Forest::reserve(std::size_t nodes) {
  parent_.reserve(nodes);
  first_child_.reserve(nodes);
  patch_.reserve(nodes);
  depth_.reserve(nodes);
  role_.reserve(nodes);
  cell_.reserve(nodes);
  ix_.reserve(nodes);
  iy_.reserve(nodes);
  start_photon_.reserve(nodes);
}

Node Forest::node(NodeId id) const {
  return Node{parent_[id], first_child_[id], patch_[id], depth_[id], role_[id], cell_[id], ix_[id], iy_[id],
              start_photon_[id]};
}

std::vector<Node> Forest::nodes() const {
  std::vector<Node> out;
  out.reserve(size());
  for (NodeId id = 0; id < static_cast<NodeId>(size()); ++id) out.push_back(node(id));
  return out;
}

NodeId Forest::add_children(NodeId parent, Role role, std::uint64_t photon_now) {
  const NodeId first = static_cast<NodeId>(size());
  const Node p = node(parent);
  for (int c = 0; c < 4; ++c) {
    Node child;
    child.parent = parent;
    child.patch = p.patch;
    child.depth = static_cast<std::uint8_t>(p.depth + 1);
    child.role = role;
    const ChildCell cc = child_cell(p.cell, p.ix, p.iy, c);
    child.cell = cc.cell;
    child.ix = cc.ix;
    child.iy = cc.iy;
    child.start_photon = photon_now;
    push(child);
  }
  first_child_[parent] = first;
  lookup_added(parent);
  return first;
}

NodeId Forest::add_root(int patch, Cell cell) {
  const NodeId root = push(make_root(patch, cell));
  roots_.push_back(root);
  LookupPatch p;
  p.root = root;
  p.cell = cell;
  p.nodes = 1;
  p.offset = static_cast<std::uint32_t>(lookup_.size());
  lookup_.push_back(root);  // k = 0: the root holds the patch
  lookup_patch_.push_back(p);
  return root;
}

// ---- the descent's lookup table (see LookupPatch in the header) ---------------------------------

// The descent (descend_square in the header), square roots: child index c of a point against a
// node's midlines: s-high adds 1, t-high adds 2. A point on a midline goes high, so s == 1 ends in the
// last cell. Computed by bits: with S = floor(s 2^30) (s == 1 taken as 2^30 - 1), a node at depth d
// that contains s has ix = S >> (30 - d), and s is on the high side of its s-midline exactly when bit
// 29 - d of S is set (s >= (2 ix + 1) / 2^(d+1) <=> floor(s 2^(d+1)) = 2 ix + 1; scaling by a power
// of two is exact). Likewise the table cell at depth k that holds s is S >> (30 - k). Triangle roots:
// see descend() in the header.

namespace {

// The table depth a square patch wants: up to its deepest node, while 4^k <= 2 nodes, at most `cap`.
int wanted_lookup_depth(std::uint32_t nodes, int deepest, int cap) {
  int k = 0;
  while (k < std::min(cap, deepest) && (std::uint64_t(1) << (2 * (k + 1))) <= 2 * std::uint64_t(nodes)) ++k;
  return k;
}

}  // namespace

// Children were just added below `parent`: they are now the deepest nodes holding the table cells
// inside them (their parent held those before), so only those entries change, unless k grows.
void Forest::lookup_added(NodeId parent) {
  const int patch = patch_[parent];
  LookupPatch& p = lookup_patch_[std::size_t(patch)];
  const int depth = depth_[parent] + 1;
  p.nodes += 4;
  p.deepest = static_cast<std::uint8_t>(std::max<int>(p.deepest, depth));
  if (p.cell != Cell::square) return;
  const int k = wanted_lookup_depth(p.nodes, p.deepest, kLookupDepth);
  if (k > p.k) return rebuild_lookup(patch, k);
  if (depth > p.k) return;  // the children are below the table: its entries stand
  const int span = p.k - depth;
  for (NodeId child = first_child_[parent]; child < first_child_[parent] + 4; ++child) {
    const std::uint32_t x0 = ix_[child] << span, y0 = iy_[child] << span;
    for (std::uint32_t y = y0; y < y0 + (1u << span); ++y)
      for (std::uint32_t x = x0; x < x0 + (1u << span); ++x) lookup_[p.offset + (y << p.k) + x] = child;
  }
}

// A new table of depth k for a square patch, each entry by the descent from the root (stopping at
// depth k), appended to lookup_; the patch's old table is no longer used.
void Forest::rebuild_lookup(int patch, int k) {
  LookupPatch& p = lookup_patch_[std::size_t(patch)];
  const std::uint32_t side = 1u << k;
  if (lookup_.size() + std::size_t(side) * side > UINT32_MAX) throw std::length_error("forest lookup table too large");
  p.k = static_cast<std::uint8_t>(k);
  p.offset = static_cast<std::uint32_t>(lookup_.size());
  // The table cell (x, y) is the point (x, y) 2^(30 - k): the descent by its bits, stopped at depth k.
  const auto above_k = [this, k](NodeId id) { return depth_[id] < k && first_child_[id] != kNoNode; };
  const auto child = [this](NodeId id, int c) { return first_child_[id] + NodeId(c); };
  const int shift = kMaxTreeDepth - k;
  for (std::uint32_t y = 0; y < side; ++y)
    for (std::uint32_t x = 0; x < side; ++x) lookup_.push_back(descend_square(p.root, 0, x << shift, y << shift, above_k, child));
}

Forest Forest::adaptive(int patch_count, int max_depth, int min_depth) {
  check_depth(max_depth, "max_depth");
  if (patch_count < 0) throw std::invalid_argument("negative patch count");
  return adaptive(std::vector<Cell>(std::size_t(patch_count), Cell::square), max_depth,
                  std::vector<int>(std::size_t(patch_count), min_depth));
}

Forest Forest::adaptive(const std::vector<Cell>& roots, int max_depth, const std::vector<int>& start_depth) {
  check_depth(max_depth, "max_depth");
  check_roots(roots);
  if (start_depth.size() != roots.size()) throw std::invalid_argument("one start depth per patch is needed");
  const int patch_count = static_cast<int>(roots.size());
  Forest f;
  f.max_depth_ = max_depth;
  for (int p = 0; p < patch_count; ++p) {
    const NodeId root = f.add_root(p, roots[std::size_t(p)]);
    if (max_depth > 0) f.add_children(root, Role::preview, 0);
  }
  // Start below the root where asked: current nodes above their patch's start depth are split, level
  // by level, before photon 0 (the same order on every rank, so ids agree).
  const int deepest = start_depth.empty() ? 0 : *std::max_element(start_depth.begin(), start_depth.end());
  for (int level = 0; level < std::min(deepest, max_depth); ++level)
    for (NodeId id : f.current_nodes())
      if (f.depth_[id] < start_depth[std::size_t(f.patch_[id])]) f.split(id, 0);
  return f;
}

Forest Forest::uniform(const std::vector<Cell>& roots, int depth) {
  check_depth(depth, "grid depth");
  check_roots(roots);
  const int patch_count = static_cast<int>(roots.size());
  Forest f;
  f.max_depth_ = depth;
  for (int p = 0; p < patch_count; ++p) {
    const NodeId root = f.add_root(p, roots[std::size_t(p)]);
    // Breadth first: the ids of a patch's nodes are ordered by depth.
    for (NodeId id = root; id < static_cast<NodeId>(f.size()); ++id) {
      if (f.depth_[id] == depth) continue;
      f.role_[id] = Role::interior;
      f.add_children(id, Role::current, 0);
    }
  }
  return f;
}

void Forest::split(NodeId id, std::uint64_t photon_now) {
  if (id < 0 || std::size_t(id) >= size())
    throw std::logic_error("split: node " + std::to_string(id) + " does not exist");
  if (role_[id] != Role::current)
    throw std::logic_error("split: node " + std::to_string(id) + " is not current");
  if (!has_children(id))
    throw std::logic_error("split: current node " + std::to_string(id) +
                           " has no previews (it is at the depth limit)");
  role_[id] = Role::interior;
  const NodeId first = first_child_[id];
  for (NodeId child = first; child < first + 4; ++child) {
    role_[child] = Role::current;
    if (depth_[child] < max_depth_) add_children(child, Role::preview, photon_now);
  }
}

std::size_t Forest::split_cost(NodeId id) const {
  if (role_[id] != Role::current || !has_children(id)) return 0;
  return depth_[id] + 1 < max_depth_ ? 16 : 0;
}

std::vector<NodeId> Forest::current_nodes() const {
  std::vector<NodeId> out;
  for (std::size_t i = 0; i < size(); ++i)
    if (role_[i] == Role::current) out.push_back(static_cast<NodeId>(i));
  return out;
}

std::size_t Forest::current_count() const {
  return std::size_t(std::count(role_.begin(), role_.end(), Role::current));
}

std::vector<std::uint64_t> Forest::nodes_per_depth() const {
  std::vector<std::uint64_t> out(std::size_t(max_depth_) + 1, 0);
  for (std::uint8_t d : depth_) ++out[d];
  return out;
}

// ---- validation -------------------------------------------------------------------------------

namespace {

[[noreturn]] void corrupt(NodeId id, const std::string& what) {
  throw std::runtime_error("corrupt quad-tree: node " + std::to_string(id) + ": " + what);
}

bool valid_role(Role r) { return r == Role::interior || r == Role::current || r == Role::preview; }

bool valid_cell(Cell c) { return c == Cell::square || c == Cell::triangle || c == Cell::triangle_flipped; }

// The cell lies inside its patch: the square's indices below 2^depth; a triangle cell's bounding square on
// or below the root triangle's diagonal (ix + iy <= 2^depth - 1, flipped: - 2).
bool cell_in_range(const Node& n) {
  const std::uint64_t side = std::uint64_t(1) << n.depth, i = n.ix, j = n.iy;
  switch (n.cell) {
    case Cell::square: return i < side && j < side;
    case Cell::triangle: return i + j + 1 <= side;
    case Cell::triangle_flipped: return i + j + 2 <= side;
  }
  return false;
}

// One node on its own: fields in range.
void check_fields(const std::vector<Node>& nodes, NodeId id, int patch_count, int max_depth) {
  const Node& n = nodes[id];
  const auto count = static_cast<NodeId>(nodes.size());
  if (!valid_role(n.role)) corrupt(id, "invalid role " + std::to_string(int(n.role)));
  if (!valid_cell(n.cell)) corrupt(id, "invalid cell " + std::to_string(int(n.cell)));
  if (n.patch < 0 || n.patch >= patch_count)
    corrupt(id, "patch " + std::to_string(n.patch) + " out of range");
  if (n.depth > max_depth) corrupt(id, "depth " + std::to_string(n.depth) + " exceeds the limit");
  if (!cell_in_range(n)) corrupt(id, "cell index out of range for its depth");
  if (n.parent != kNoNode && (n.parent < 0 || n.parent >= count)) corrupt(id, "parent id out of range");
  if (n.has_children() && (n.first_child <= id || n.first_child > count - 4))
    corrupt(id, "first_child " + std::to_string(n.first_child) + " out of range");
}

// A node and its four children agree on geometry, start and roles (the hit sums are the statistics'
// to check, see NodeStatistics::check).
void check_children(const std::vector<Node>& nodes, NodeId id, int max_depth) {
  const Node& n = nodes[id];
  if (!n.has_children()) {
    if (n.role == Role::interior) corrupt(id, "interior node without children");
    if (n.role == Role::current && n.depth < max_depth)
      corrupt(id, "current node below the depth limit lacks previews");
    return;
  }
  if (n.role == Role::preview) corrupt(id, "preview node has children");
  for (int c = 0; c < 4; ++c) {
    const NodeId cid = n.first_child + c;
    const Node& ch = nodes[cid];
    const std::string which = "child " + std::to_string(c) + " (node " + std::to_string(cid) + ")";
    if (ch.parent != id) corrupt(id, which + " names parent " + std::to_string(ch.parent));
    const ChildCell want = child_cell(n.cell, n.ix, n.iy, c);
    if (ch.depth != n.depth + 1 || ch.patch != n.patch || ch.cell != want.cell || ch.ix != want.ix || ch.iy != want.iy)
      corrupt(id, which + " is not the matching quadrant");
    if (ch.start_photon != nodes[n.first_child].start_photon || ch.start_photon < n.start_photon)
      corrupt(id, which + " has an inconsistent start_photon");
    const bool ok_role = n.role == Role::current ? ch.role == Role::preview : ch.role != Role::preview;
    if (!ok_role)
      corrupt(id, which + " has the wrong role below " +
                      (n.role == Role::current ? "a current" : "an interior") + " node");
  }
}

}  // namespace

Forest Forest::from_nodes(const std::vector<Node>& nodes, int patch_count, int max_depth) {
  if (max_depth < 0 || max_depth > kMaxTreeDepth)
    throw std::runtime_error("corrupt quad-tree: bad max_depth");
  if (patch_count < 0) throw std::runtime_error("corrupt quad-tree: negative patch count");
  if (nodes.size() > std::size_t(INT32_MAX)) throw std::runtime_error("corrupt quad-tree: too many nodes");
  Forest f;
  f.max_depth_ = max_depth;
  f.roots_.assign(std::size_t(patch_count), kNoNode);
  const auto count = static_cast<NodeId>(nodes.size());
  for (NodeId id = 0; id < count; ++id) check_fields(nodes, id, patch_count, max_depth);
  for (NodeId id = 0; id < count; ++id) {
    const Node& n = nodes[id];
    if (n.parent == kNoNode) {
      if (n.depth != 0 || n.role == Role::preview) corrupt(id, "a root must be depth 0 and not a preview");
      if (n.cell == Cell::triangle_flipped) corrupt(id, "a root cannot be a flipped triangle");
      if (f.roots_[n.patch] != kNoNode) corrupt(id, "second root for patch " + std::to_string(n.patch));
      f.roots_[n.patch] = id;
    } else {
      // The parent must list this node among its four children.
      const Node& p = nodes[n.parent];
      if (!p.has_children() || id < p.first_child || id >= p.first_child + 4)
        corrupt(id, "not a child of its parent " + std::to_string(n.parent));
    }
    check_children(nodes, id, max_depth);
  }
  for (int p = 0; p < patch_count; ++p)
    if (f.roots_[p] == kNoNode)
      throw std::runtime_error("corrupt quad-tree: patch " + std::to_string(p) + " has no root");
  // With the structure above the current layer tiles each patch; check the area anyway, exactly, in
  // units of the smallest cell (4^max_depth per patch fits in 64 bits).
  std::vector<std::uint64_t> area(std::size_t(patch_count), 0);
  for (const Node& n : nodes)
    if (n.role == Role::current) area[n.patch] += std::uint64_t(1) << (2 * (max_depth - n.depth));
  for (int p = 0; p < patch_count; ++p)
    if (area[p] != std::uint64_t(1) << (2 * max_depth))
      throw std::runtime_error("corrupt quad-tree: current nodes do not tile patch " + std::to_string(p));
  for (const Node& n : nodes) f.push(n);
  f.lookup_patch_.resize(std::size_t(patch_count));
  for (int p = 0; p < patch_count; ++p) {
    f.lookup_patch_[std::size_t(p)].root = f.roots_[std::size_t(p)];
    f.lookup_patch_[std::size_t(p)].cell = f.cell_[std::size_t(f.roots_[std::size_t(p)])];
  }
  for (const Node& n : nodes) {
    LookupPatch& lp = f.lookup_patch_[std::size_t(n.patch)];
    ++lp.nodes;
    lp.deepest = std::max(lp.deepest, n.depth);
  }
  for (int p = 0; p < patch_count; ++p) {
    const LookupPatch& lp = f.lookup_patch_[std::size_t(p)];
    f.rebuild_lookup(p, lp.cell == Cell::square ? wanted_lookup_depth(lp.nodes, lp.deepest, kLookupDepth) : 0);
  }
  return f;
}

}  // namespace hmcrad
