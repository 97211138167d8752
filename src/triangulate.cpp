#include "hmcrad/triangulate.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "hmcrad/quadtree.hpp"

namespace hmcrad {

namespace {

constexpr std::int32_t kEmpty = INT32_MIN;
// Points are located on a 2^32 grid: exact for every leaf depth up to kMaxLeafDepth.
constexpr int kFixedBits = 32;
constexpr std::uint64_t kFixedOne = std::uint64_t(1) << kFixedBits;

double clamp01(double v) { return v >= 0 ? (v <= 1 ? v : 1.0) : 0.0; }  // NaN -> 0

std::uint64_t to_fixed(double v) {
  const auto x = static_cast<std::uint64_t>(clamp01(v) * double(kFixedOne));
  return std::min(x, kFixedOne - 1);  // s = 1 belongs to the last cell
}

// Which quadrant around a corner point P a leaf occupies, counter-clockwise from east; a leaf's corner
// (x0,y0) has the leaf to its north-east, and so on round the leaf.
enum Quadrant : int { kNE = 0, kNW = 1, kSW = 2, kSE = 3 };

// A leaf corner at integer coordinates (x, y) on the 2^max_depth grid, packed as x << 32 | y so that
// sorting groups all leaves meeting at a point.
struct CornerEntry {
  std::uint64_t key;
  std::uint32_t leaf;
  int quadrant;
};

std::uint64_t pack(std::uint64_t x, std::uint64_t y) { return (x << 32) | y; }
std::uint64_t key_x(std::uint64_t key) { return key >> 32; }
std::uint64_t key_y(std::uint64_t key) { return key & 0xffffffffu; }

double orient(double ax, double ay, double bx, double by, double cx, double cy) {
  return (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
}

[[noreturn]] void bad_leaf(std::size_t i, const std::string& why) {
  throw std::invalid_argument("triangulation: leaf " + std::to_string(i) + ": " + why);
}

}  // namespace

PatchTriangulation::PatchTriangulation(std::vector<Leaf> leaves) : leaves_(std::move(leaves)) {
  if (leaves_.empty()) throw std::invalid_argument("triangulation: need between 1 and 2^31 - 1 leaves");
  triangle_ = leaves_[0].cell != Cell::square;
  for (std::size_t i = 0; i < leaves_.size(); ++i)
    if ((leaves_[i].cell != Cell::square) != triangle_) bad_leaf(i, "squares and triangles in one patch");
  if (triangle_) {
    build_triangle_tree();
    build_triangle_fans();
  } else {
    build_tree();
    build_triangles();
  }
  build_stars();
}

// The lookup index: an explicit quad-tree whose inner nodes are the ancestors of the leaves. Inserting
// every leaf's root path and then requiring every inner node to have four children proves the leaves
// tile the square, which the triangulation relies on.
void PatchTriangulation::build_tree() {
  if (leaves_.empty() || leaves_.size() >= std::size_t(INT32_MAX))
    throw std::invalid_argument("triangulation: need between 1 and 2^31 - 1 leaves");
  tree_.clear();
  root_ = kEmpty;
  max_depth_ = 0;
  for (std::size_t i = 0; i < leaves_.size(); ++i) {
    const Leaf& leaf = leaves_[i];
    if (leaf.depth > kMaxLeafDepth) bad_leaf(i, "depth " + std::to_string(leaf.depth) + " too deep");
    const std::uint64_t cells = std::uint64_t(1) << leaf.depth;
    if (leaf.ix >= cells || leaf.iy >= cells) bad_leaf(i, "index outside the patch");
    max_depth_ = std::max(max_depth_, int(leaf.depth));

    // Slots are addressed by (node, child) because push_back may move tree_.
    std::int32_t node = -1;  // -1: the root slot
    int child = 0;
    auto slot = [&]() -> Slot& { return node < 0 ? root_ : tree_[node][child]; };
    for (int level = 0; level < leaf.depth; ++level) {
      if (slot() == kEmpty) {
        tree_.push_back({kEmpty, kEmpty, kEmpty, kEmpty});
        slot() = Slot(tree_.size() - 1);
      }
      if (slot() < 0) bad_leaf(i, "overlaps another leaf");
      node = slot();
      const int shift = leaf.depth - 1 - level;
      child = int((leaf.ix >> shift) & 1u) + 2 * int((leaf.iy >> shift) & 1u);
    }
    if (slot() != kEmpty) bad_leaf(i, "overlaps another leaf");
    slot() = ~Slot(i);
  }
  for (const auto& children : tree_)
    for (Slot c : children)
      if (c == kEmpty) throw std::invalid_argument("triangulation: the leaves leave a gap in the patch");
}

std::uint32_t PatchTriangulation::locate_fixed(std::uint64_t x, std::uint64_t y) const {
  Slot slot = root_;
  for (int bit = kFixedBits - 1; slot >= 0; --bit)
    slot = tree_[slot][int((x >> bit) & 1u) + 2 * int((y >> bit) & 1u)];
  return std::uint32_t(~slot);
}

std::uint32_t PatchTriangulation::locate_leaf(double s, double t) const {
  if (!triangle_) return locate_fixed(to_fixed(s), to_fixed(t));
  // The forest's triangle descent (descend() in quadtree.hpp), over this patch's lookup tree.
  const Slot leaf = descend(
      root_, Cell::triangle, s, t, [](Slot slot) { return slot >= 0; },
      [this](Slot slot, int c) { return tree_[std::size_t(slot)][std::size_t(c)]; });
  return std::uint32_t(~leaf);
}

namespace {

// Adds w times vertex `from`'s linear function, re-centred at `to`'s point, to `to`'s.
void blend_fit(TriVertex& to, const TriVertex& from, double w) {
  to.value += (from.value + from.ds * (to.s - from.s) + from.dt * (to.t - from.t)) * w;
  to.ds += from.ds * w;
  to.dt += from.dt * w;
}
void scale_fit(TriVertex& v, double k) {
  v.value = v.value * k;
  v.ds = v.ds * k;
  v.dt = v.dt * k;
}

}  // namespace

// Triangles come from the points where leaf corners meet (the faces of the dual of the leaf
// subdivision) plus the boundary strip; see the header and docs/triangulation.md.
void PatchTriangulation::build_triangles() {
  const auto n = std::uint32_t(leaves_.size());
  const std::uint64_t grid = std::uint64_t(1) << max_depth_;
  vertices_.clear();
  triangles_.clear();
  for (std::uint32_t i = 0; i < n; ++i) {
    const Leaf& l = leaves_[i];
    const double size = std::ldexp(1.0, -int(l.depth));
    vertices_.push_back({(l.ix + 0.5) * size, (l.iy + 0.5) * size, l.value, l.ds, l.dt, VertexKind::leaf_centre, i});
  }

  std::vector<CornerEntry> corners;
  corners.reserve(4 * std::size_t(n));
  for (std::uint32_t i = 0; i < n; ++i) {
    const Leaf& l = leaves_[i];
    const int up = max_depth_ - l.depth;
    const std::uint64_t x0 = std::uint64_t(l.ix) << up, x1 = std::uint64_t(l.ix + 1ull) << up;
    const std::uint64_t y0 = std::uint64_t(l.iy) << up, y1 = std::uint64_t(l.iy + 1ull) << up;
    corners.push_back({pack(x0, y0), i, kNE});
    corners.push_back({pack(x1, y0), i, kNW});
    corners.push_back({pack(x1, y1), i, kSW});
    corners.push_back({pack(x0, y1), i, kSE});
  }
  std::sort(corners.begin(), corners.end(), [](const CornerEntry& a, const CornerEntry& b) {
    return a.key != b.key ? a.key < b.key : a.quadrant < b.quadrant;
  });

  // The leaf whose fan holds a triangle: its deepest leaf-centre vertex, ties to the lowest index.
  auto emit = [&](std::uint32_t a, std::uint32_t b, std::uint32_t c) {
    std::uint32_t owner = UINT32_MAX;
    for (std::uint32_t v : {a, b, c}) {
      if (v >= n) continue;
      if (owner == UINT32_MAX || leaves_[v].depth > leaves_[owner].depth ||
          (leaves_[v].depth == leaves_[owner].depth && v < owner))
        owner = v;
    }
    triangles_.push_back({{a, b, c}, owner});
  };

  std::vector<std::pair<std::uint64_t, std::uint32_t>> boundary_ids;  // key -> vertex, ascending key
  for (std::size_t g = 0; g < corners.size();) {
    std::size_t end = g;
    std::uint32_t at[4] = {UINT32_MAX, UINT32_MAX, UINT32_MAX, UINT32_MAX};  // leaf per quadrant
    for (; end < corners.size() && corners[end].key == corners[g].key; ++end)
      at[corners[end].quadrant] = corners[end].leaf;
    const std::size_t count = end - g;
    const std::uint64_t key = corners[g].key, x = key_x(key), y = key_y(key);
    g = end;

    // Of two leaves in neighbouring quadrants, `first` is the one counter-clockwise before the other.
    int first = -1;
    if (count == 2)
      for (int q = 0; q < 4; ++q)
        if (at[q] != UINT32_MAX && at[(q + 1) % 4] != UINT32_MAX) first = q;

    const bool on_boundary = x == 0 || y == 0 || x == grid || y == grid;
    if (on_boundary) {
      // Boundary vertex valued by the leaves cornering it, weighted by 1 / size: for two leaves this
      // is exactly the interpolant where their centres' edge crosses the edge they share.
      // With fits, each leaf's fit at the vertex and the fits' gradients are blended alike.
      TriVertex v{double(x) / double(grid), double(y) / double(grid)};
      v.kind = VertexKind::boundary;
      double weight = 0;
      std::uint32_t deepest = UINT32_MAX;
      for (std::uint32_t leaf : at) {
        if (leaf == UINT32_MAX) continue;
        const double w = std::ldexp(1.0, leaves_[leaf].depth);
        blend_fit(v, vertices_[leaf], w);
        weight += w;
        if (deepest == UINT32_MAX || leaves_[leaf].depth > leaves_[deepest].depth) deepest = leaf;
      }
      scale_fit(v, 1 / weight);
      v.leaf = deepest;
      const auto id = std::uint32_t(vertices_.size());
      vertices_.push_back(v);
      boundary_ids.emplace_back(key, id);
      if (count == 2) emit(id, at[first], at[(first + 1) % 4]);  // the corner between two boundary leaves
      // count == 1 is a patch corner: its leaf's two boundary-edge triangles meet there, nothing to add.
      continue;
    }
    if (count == 4) {
      // A cross: split along SW-NE, so no leaf links to its above-left or below-right diagonal (paper).
      emit(at[kSW], at[kNE], at[kNW]);
      emit(at[kSW], at[kSE], at[kNE]);
    } else if (count == 2 && first >= 0) {
      // A T-junction: two small leaves on one side, the big leaf whose edge passes through on the other.
      // The big leaf occupies the two remaining quadrants; look up the cell just inside the first.
      const int q = (first + 2) % 4;
      const int up = kFixedBits - max_depth_;
      const std::uint64_t fx = (x << up) - (q == kNW || q == kSW ? 1 : 0);
      const std::uint64_t fy = (y << up) - (q == kSW || q == kSE ? 1 : 0);
      emit(at[first], at[(first + 1) % 4], locate_fixed(fx, fy));
    } else {
      // Impossible once build_tree has proved the leaves tile the square.
      throw std::logic_error("triangulation: inconsistent leaf corners");
    }
  }

  // Each leaf edge on the boundary, with the leaf's centre (counter-clockwise round the leaf).
  auto boundary_vertex = [&](std::uint64_t x, std::uint64_t y) {
    const auto it = std::lower_bound(boundary_ids.begin(), boundary_ids.end(),
                                     std::make_pair(pack(x, y), std::uint32_t(0)));
    return it->second;
  };
  for (std::uint32_t i = 0; i < n; ++i) {
    const Leaf& l = leaves_[i];
    const int up = max_depth_ - l.depth;
    const std::uint64_t x0 = std::uint64_t(l.ix) << up, x1 = std::uint64_t(l.ix + 1ull) << up;
    const std::uint64_t y0 = std::uint64_t(l.iy) << up, y1 = std::uint64_t(l.iy + 1ull) << up;
    if (y0 == 0) emit(boundary_vertex(x0, y0), boundary_vertex(x1, y0), i);
    if (x1 == grid) emit(boundary_vertex(x1, y0), boundary_vertex(x1, y1), i);
    if (y1 == grid) emit(boundary_vertex(x1, y1), boundary_vertex(x0, y1), i);
    if (x0 == 0) emit(boundary_vertex(x0, y1), boundary_vertex(x0, y0), i);
  }

  std::stable_sort(triangles_.begin(), triangles_.end(),
                   [](const Triangle& a, const Triangle& b) { return a.owner < b.owner; });
  fan_begin_.assign(n + 1, 0);
  for (const Triangle& tri : triangles_) ++fan_begin_[tri.owner + 1];
  for (std::uint32_t i = 0; i < n; ++i) fan_begin_[i + 1] += fan_begin_[i];
}

// Per leaf, its incident triangles sorted by the angle (round its centre) at which each one's wedge
// starts, so a point's triangle is found by binary search on its angle.
void PatchTriangulation::build_stars() {
  const auto n = std::uint32_t(leaves_.size());
  star_begin_.assign(n + 1, 0);
  for (const Triangle& tri : triangles_)
    for (std::uint32_t v : tri.v)
      if (v < n) ++star_begin_[v + 1];
  for (std::uint32_t i = 0; i < n; ++i) star_begin_[i + 1] += star_begin_[i];

  std::vector<std::pair<double, std::uint32_t>> entries(star_begin_[n]);
  std::vector<std::uint32_t> fill(star_begin_.begin(), star_begin_.end() - 1);
  for (std::uint32_t t = 0; t < triangles_.size(); ++t) {
    const Triangle& tri = triangles_[t];
    for (int k = 0; k < 3; ++k) {
      if (tri.v[k] >= n) continue;
      const TriVertex& c = vertices_[tri.v[k]];
      const TriVertex& next = vertices_[tri.v[(k + 1) % 3]];
      entries[fill[tri.v[k]]++] = {std::atan2(next.t - c.t, next.s - c.s), t};
    }
  }
  for (std::uint32_t i = 0; i < n; ++i)
    std::sort(entries.begin() + star_begin_[i], entries.begin() + star_begin_[i + 1]);
  star_tris_.resize(entries.size());
  star_angle_.resize(entries.size());
  for (std::size_t k = 0; k < entries.size(); ++k) {
    star_angle_[k] = entries[k].first;
    star_tris_[k] = entries[k].second;
  }
}

// Of star entries [first, first + count) (cyclically), the triangle in which (s, t) is most inside.
TriangleLocation PatchTriangulation::best_in_star(std::uint32_t leaf, double s, double t, std::size_t first,
                                                  std::size_t count) const {
  const std::size_t b = star_begin_[leaf], size = star_begin_[leaf + 1] - b;
  TriangleLocation best{leaf, 0, {}};
  double best_min = -INFINITY;
  for (std::size_t k = 0; k < count; ++k) {
    const std::uint32_t tri = star_tris_[b + (first - b + k) % size];
    const auto& v = triangles_[tri].v;
    const TriVertex &p0 = vertices_[v[0]], &p1 = vertices_[v[1]], &p2 = vertices_[v[2]];
    // Each weight is a ratio of orientations computed in the same form as the area, so a vertex
    // gets weight exactly 1 and the others exactly 0 there.
    const double area = orient(p0.s, p0.t, p1.s, p1.t, p2.s, p2.t);
    const double w1 = orient(p0.s, p0.t, s, t, p2.s, p2.t) / area;
    const double w2 = orient(p0.s, p0.t, p1.s, p1.t, s, t) / area;
    const double w0 = orient(s, t, p1.s, p1.t, p2.s, p2.t) / area;
    const double lowest = std::min({w0, w1, w2});
    if (lowest > best_min) {
      best_min = lowest;
      best = {leaf, tri, {w0, w1, w2}};
    }
  }
  return best;
}

TriangleLocation PatchTriangulation::locate(double s, double t) const {
  s = clamp01(s);
  t = clamp01(t);
  const std::uint32_t leaf = locate_leaf(s, t);
  const std::size_t b = star_begin_[leaf], e = star_begin_[leaf + 1];
  if (triangle_) {
    // A fan is the leaf's own few triangles (three plus one per hanging corner): try them all, with
    // the point moved onto the patch as the forest's descent does.
    t = std::min(t, 1.0 - s);
    return best_in_star(leaf, s, t, b, e - b);
  }
  const TriVertex& c = vertices_[leaf];
  // The wedge starting last at or before the point's angle; a wedge starting before -pi wraps round.
  const double angle = std::atan2(t - c.t, s - c.s);
  std::size_t k = std::size_t(std::upper_bound(star_angle_.begin() + b, star_angle_.begin() + e, angle) -
                              star_angle_.begin());
  k = k == b ? e - 1 : k - 1;
  // Rounding in atan2 can misplace a point on a wedge's edge by one: try both neighbours too.
  const std::size_t size = e - b;
  const std::size_t before = b + (k - b + size - 1) % size;
  TriangleLocation best = best_in_star(leaf, s, t, before, std::min<std::size_t>(3, size));
  // The star covers the leaf, so this only triggers if rounding defeats the search: scan it all.
  if (std::min({best.bary[0], best.bary[1], best.bary[2]}) < -1e-9) best = best_in_star(leaf, s, t, b, size);
  return best;
}

Rgb PatchTriangulation::interpolate(double s, double t) const {
  const TriangleLocation at = locate(s, t);
  const auto& v = triangles_[at.triangle].v;
  return vertices_[v[0]].value * at.bary[0] + vertices_[v[1]].value * at.bary[1] +
         vertices_[v[2]].value * at.bary[2];
}

void PatchTriangulation::clamp_nonnegative() {
  for (Leaf& l : leaves_) l.value = nonnegative(l.value);
  for (TriVertex& v : vertices_) v.value = nonnegative(v.value);
}

// ---- triangle patches ----------------------------------------------------------------------------

namespace {

// The child index c of a triangle cell within its parent, and the parent's cell (the inverse of
// child_cell): a triangle child at an odd-odd square is its flipped parent's middle (3), any other at
// its triangle parent's corner (ix & 1) + 2 (iy & 1); a flipped child at an even-even square is its
// triangle parent's middle, any other at its flipped parent's corner (1 - ix & 1) + 2 (1 - iy & 1).
int triangle_child_index(Cell cell, std::uint32_t ix, std::uint32_t iy) {
  const int hs = int(ix & 1u), ht = int(iy & 1u);
  if (cell == Cell::triangle) return hs && ht ? 3 : hs + 2 * ht;
  return !hs && !ht ? 3 : (1 - hs) + 2 * (1 - ht);
}
Cell triangle_parent_cell(Cell cell, std::uint32_t ix, std::uint32_t iy) {
  const bool odd = (ix & 1u) && (iy & 1u), even = !(ix & 1u) && !(iy & 1u);
  if (cell == Cell::triangle) return odd ? Cell::triangle_flipped : Cell::triangle;
  return even ? Cell::triangle : Cell::triangle_flipped;
}

// A leaf's corners on the 2^max_depth grid, in (origin, edge_u corner, edge_v corner) order, which is
// counter-clockwise in (s, t) for both orientations.
std::array<std::array<std::uint64_t, 2>, 3> triangle_corners(const Leaf& l, int max_depth) {
  const int shift = max_depth - l.depth;
  const std::uint64_t x = std::uint64_t(l.ix) << shift, y = std::uint64_t(l.iy) << shift,
                      n = std::uint64_t(1) << shift;
  if (l.cell == Cell::triangle) return {{{x, y}, {x + n, y}, {x, y + n}}};
  return {{{x + n, y + n}, {x, y + n}, {x + n, y}}};
}

bool triangle_in_patch(const Leaf& l) {
  const std::uint64_t side = std::uint64_t(1) << l.depth, i = l.ix, j = l.iy;
  return l.cell == Cell::triangle ? i + j + 1 <= side : (l.cell == Cell::triangle_flipped && i + j + 2 <= side);
}

}  // namespace

// As build_tree, with each leaf's path from the root found bottom-up by triangle_child_index.
void PatchTriangulation::build_triangle_tree() {
  if (leaves_.size() >= std::size_t(INT32_MAX)) throw std::invalid_argument("triangulation: need between 1 and 2^31 - 1 leaves");
  tree_.clear();
  root_ = kEmpty;
  max_depth_ = 0;
  std::vector<int> path;
  for (std::size_t i = 0; i < leaves_.size(); ++i) {
    const Leaf& leaf = leaves_[i];
    if (leaf.depth > kMaxTreeDepth) bad_leaf(i, "depth " + std::to_string(leaf.depth) + " too deep");
    if (!triangle_in_patch(leaf)) bad_leaf(i, "index outside the triangle");
    max_depth_ = std::max(max_depth_, int(leaf.depth));
    path.clear();
    Cell cell = leaf.cell;
    std::uint32_t ix = leaf.ix, iy = leaf.iy;
    for (int d = leaf.depth; d > 0; --d) {
      path.push_back(triangle_child_index(cell, ix, iy));
      cell = triangle_parent_cell(cell, ix, iy);
      ix >>= 1, iy >>= 1;
    }
    if (cell != Cell::triangle) bad_leaf(i, "its root would be a flipped triangle");
    std::int32_t node = -1;
    int child = 0;
    auto slot = [&]() -> Slot& { return node < 0 ? root_ : tree_[node][child]; };
    for (auto c = path.rbegin(); c != path.rend(); ++c) {
      if (slot() == kEmpty) {
        tree_.push_back({kEmpty, kEmpty, kEmpty, kEmpty});
        slot() = Slot(tree_.size() - 1);
      }
      if (slot() < 0) bad_leaf(i, "overlaps another leaf");
      node = slot();
      child = *c;
    }
    if (slot() != kEmpty) bad_leaf(i, "overlaps another leaf");
    slot() = ~Slot(i);
  }
  for (const auto& children : tree_)
    for (Slot c : children)
      if (c == kEmpty) throw std::invalid_argument("triangulation: the leaves leave a gap in the patch");
}

// Fans: vertices are the centroids (vertex i = leaf i) and every distinct leaf corner. Leaf edges lie
// on three families of grid lines (t = const, s = const, s + t = const); the corners on each line are
// sorted along it, so the corners strictly inside a leaf edge are one binary search away.
void PatchTriangulation::build_triangle_fans() {
  const auto n = std::uint32_t(leaves_.size());
  const double unit = std::ldexp(1.0, -max_depth_);
  vertices_.clear();
  triangles_.clear();
  for (std::uint32_t i = 0; i < n; ++i) {
    const auto c = triangle_corners(leaves_[i], max_depth_);
    const double s = double(c[0][0] + c[1][0] + c[2][0]) * unit / 3, t = double(c[0][1] + c[1][1] + c[2][1]) * unit / 3;
    vertices_.push_back({s, t, leaves_[i].value, leaves_[i].ds, leaves_[i].dt, VertexKind::leaf_centre, i});
  }
  // Distinct corners, by packed position.
  std::vector<std::uint64_t> keys;
  keys.reserve(3 * std::size_t(n));
  for (const Leaf& l : leaves_)
    for (const auto& p : triangle_corners(l, max_depth_)) keys.push_back(pack(p[0], p[1]));
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  auto vertex_of = [&](std::uint64_t x, std::uint64_t y) {
    return n + std::uint32_t(std::lower_bound(keys.begin(), keys.end(), pack(x, y)) - keys.begin());
  };
  for (std::uint64_t k : keys)
    vertices_.push_back({double(key_x(k)) * unit, double(key_y(k)) * unit, Rgb{}, Rgb{}, Rgb{}, VertexKind::corner, 0});

  // Each family: (line, position along it, vertex), sorted.
  struct OnLine {
    std::uint64_t line, along;
    std::uint32_t vertex;
    bool operator<(const OnLine& o) const { return line != o.line ? line < o.line : along < o.along; }
  };
  std::vector<OnLine> rows, columns, diagonals;  // t = const (along s), s = const (along t), s + t = const (along s)
  for (std::uint32_t k = 0; k < keys.size(); ++k) {
    const std::uint64_t x = key_x(keys[k]), y = key_y(keys[k]);
    rows.push_back({y, x, n + k});
    columns.push_back({x, y, n + k});
    diagonals.push_back({x + y, x, n + k});
  }
  std::sort(rows.begin(), rows.end());
  std::sort(columns.begin(), columns.end());
  std::sort(diagonals.begin(), diagonals.end());
  // Corners strictly between a and b on a line, in order from a to b.
  auto between = [](const std::vector<OnLine>& family, std::uint64_t line, std::uint64_t a, std::uint64_t b,
                    std::vector<std::uint32_t>& out) {
    const std::uint64_t lo = std::min(a, b), hi = std::max(a, b);
    auto first = std::upper_bound(family.begin(), family.end(), OnLine{line, lo, 0});
    auto last = std::lower_bound(family.begin(), family.end(), OnLine{line, hi, 0});
    const std::size_t start = out.size();
    for (auto it = first; it < last; ++it) out.push_back(it->vertex);
    if (a > b) std::reverse(out.begin() + std::ptrdiff_t(start), out.end());
  };

  std::vector<std::vector<std::uint32_t>> touching(keys.size());  // corner -> leaves touching it
  fan_begin_.assign(n + 1, 0);
  std::vector<std::uint32_t> ring;
  for (std::uint32_t i = 0; i < n; ++i) {
    const auto c = triangle_corners(leaves_[i], max_depth_);
    ring.clear();
    for (int e = 0; e < 3; ++e) {
      const auto& a = c[std::size_t(e)];
      const auto& b = c[std::size_t((e + 1) % 3)];
      ring.push_back(vertex_of(a[0], a[1]));
      if (a[1] == b[1]) between(rows, a[1], a[0], b[0], ring);                     // t = const
      else if (a[0] == b[0]) between(columns, a[0], a[1], b[1], ring);             // s = const
      else between(diagonals, a[0] + a[1], a[0], b[0], ring);                      // s + t = const
    }
    for (std::size_t k = 0; k < ring.size(); ++k) {
      triangles_.push_back({{i, ring[k], ring[(k + 1) % ring.size()]}, i});
      touching[ring[k] - n].push_back(i);
    }
    fan_begin_[i + 1] = std::uint32_t(triangles_.size());
  }
  fit_corner_values(touching);
}

// A corner's value: the least-squares plane through the touching leaves' (centroid, value) pairs,
// evaluated at the corner and clamped to their range per channel; with fewer than three touching
// leaves or collinear centroids, their blend weighted by inverse size (as quad boundary vertices).
void PatchTriangulation::fit_corner_values(const std::vector<std::vector<std::uint32_t>>& touching) {
  const auto n = std::uint32_t(leaves_.size());
  for (std::size_t k = 0; k < touching.size(); ++k) {
    TriVertex& v = vertices_[n + k];
    const std::vector<std::uint32_t>& around = touching[k];
    // Coordinates relative to the corner, in units of the smallest touching leaf, for conditioning.
    double smallest = 1;
    std::uint32_t deepest = around[0];
    for (std::uint32_t l : around) {
      smallest = std::min(smallest, std::ldexp(1.0, -leaves_[l].depth));
      if (leaves_[l].depth > leaves_[deepest].depth) deepest = l;
    }
    v.leaf = deepest;
    if (std::all_of(around.begin(), around.end(), [&](std::uint32_t l) { return leaves_[l].fitted; })) {
      // Linear elements: the touching leaves' own fits, blended by inverse size as on quad boundaries.
      double weight = 0;
      for (std::uint32_t l : around) {
        const double w = std::ldexp(1.0, leaves_[l].depth);
        blend_fit(v, vertices_[l], w);
        weight += w;
      }
      scale_fit(v, 1 / weight);
      continue;
    }
    double m[3][3] = {};
    for (std::uint32_t l : around) {
      const double row[3] = {1, (vertices_[l].s - v.s) / smallest, (vertices_[l].t - v.t) / smallest};
      for (int a = 0; a < 3; ++a)
        for (int b = 0; b < 3; ++b) m[a][b] += row[a] * row[b];
    }
    // The value at the corner is the first unknown of the 3x3 normal equations: by Cramer's rule
    // with the cofactors of the first column.
    const double c0 = m[1][1] * m[2][2] - m[1][2] * m[2][1];
    const double c1 = m[0][1] * m[2][2] - m[0][2] * m[2][1];
    const double c2 = m[0][1] * m[1][2] - m[0][2] * m[1][1];
    const double det = m[0][0] * c0 - m[1][0] * c1 + m[2][0] * c2;
    const bool fit = around.size() >= 3 && det > 1e-9 * double(around.size() * around.size());
    Rgb lo = leaves_[around[0]].value, hi = lo, value, blend;
    double weight = 0;
    for (std::uint32_t l : around) {
      const Rgb& x = leaves_[l].value;
      for (int ch = 0; ch < kChannels; ++ch) lo[ch] = std::min(lo[ch], x[ch]), hi[ch] = std::max(hi[ch], x[ch]);
      const double w = std::ldexp(1.0, leaves_[l].depth);
      blend += x * w;
      weight += w;
      if (fit) {
        const double row1 = (vertices_[l].s - v.s) / smallest, row2 = (vertices_[l].t - v.t) / smallest;
        // (adj(M) b)_0 / det with b = sum row * value: the cofactor row of the first unknown.
        const double coefficient = (c0 - row1 * c1 + row2 * c2) / det;
        value += x * coefficient;
      }
    }
    if (!fit) value = blend / weight;
    for (int ch = 0; ch < kChannels; ++ch) value[ch] = std::clamp(value[ch], lo[ch], hi[ch]);
    v.value = value;
  }
}

std::vector<NodeId> patch_leaf_nodes(const Forest& forest, int patch) {
  std::vector<NodeId> ids;
  std::vector<NodeId> stack{forest.root(patch)};
  while (!stack.empty()) {  // depth first, children in order 0..3
    const NodeId id = stack.back();
    stack.pop_back();
    if (forest.role(id) == Role::current)
      ids.push_back(id);
    else if (forest.has_children(id))
      for (int c = 3; c >= 0; --c) stack.push_back(forest.first_child(id) + c);
  }
  return ids;
}

std::vector<Leaf> patch_leaves(const Forest& forest, int patch, const std::vector<Rgb>& node_value,
                               const std::vector<Rgb>& node_ds, const std::vector<Rgb>& node_dt) {
  std::vector<Leaf> leaves = patch_leaves(forest, patch, node_value);
  const std::vector<NodeId> ids = patch_leaf_nodes(forest, patch);
  for (std::size_t k = 0; k < ids.size(); ++k) {
    leaves[k].fitted = true;
    leaves[k].ds = node_ds.at(std::size_t(ids[k]));
    leaves[k].dt = node_dt.at(std::size_t(ids[k]));
  }
  return leaves;
}

std::vector<Leaf> patch_leaves(const Forest& forest, int patch, const std::vector<Rgb>& node_value) {
  std::vector<Leaf> leaves;
  for (const NodeId id : patch_leaf_nodes(forest, patch)) {
    const Node node = forest.node(id);
    leaves.push_back({node.depth, node.ix, node.iy, node_value.at(std::size_t(id)), node.cell});
  }
  return leaves;
}

}  // namespace hmcrad
