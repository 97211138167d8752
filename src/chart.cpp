// Charts from triangles: weld by position, group by shared edges (same material, coplanar, consistently
// wound), and keep a group as one element only when its outline is a parallelogram or a triangle.
#include "hmcrad/chart.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <span>
#include <unordered_map>

namespace hmcrad {

namespace {

// Disjoint sets over faces (union by size, path halving).
class Groups {
 public:
  explicit Groups(std::size_t n) : parent_(n), size_(n, 1) { std::iota(parent_.begin(), parent_.end(), 0); }
  std::size_t find(std::size_t i) {
    while (parent_[i] != i) i = parent_[i] = parent_[parent_[i]];
    return i;
  }
  void unite(std::size_t a, std::size_t b) {
    a = find(a), b = find(b);
    if (a == b) return;
    if (size_[a] < size_[b]) std::swap(a, b);
    parent_[b] = a;
    size_[a] += size_[b];
  }

 private:
  std::vector<std::size_t> parent_, size_;
};

bool position_less(const Vec3& a, const Vec3& b) { return a.x != b.x ? a.x < b.x : a.y != b.y ? a.y < b.y : a.z < b.z; }

struct Welded {
  std::vector<Vec3> points;
  std::vector<std::array<std::uint32_t, 3>> faces;
};

// Vertex ids by exact position: sort the corners, equal neighbours share an id (sorting measured about
// 10x faster than a hash map on the 300,000 corners of the office; an open-addressing table of the
// positions' bits, with only the 62,000 distinct positions sorted, measured 1.6x slower than this: its
// probes miss the cache).
Welded weld(const std::vector<MeshTriangle>& triangles) {
  Welded w;
  std::vector<std::pair<Vec3, std::uint32_t>> corners;  // position, corner number (3 f + k)
  corners.reserve(triangles.size() * 3);
  for (std::size_t f = 0; f < triangles.size(); ++f)
    for (const Vec3* p : {&triangles[f].a, &triangles[f].b, &triangles[f].c})
      corners.push_back({*p, static_cast<std::uint32_t>(corners.size())});
  std::sort(corners.begin(), corners.end(), [](const auto& l, const auto& r) { return position_less(l.first, r.first); });
  w.faces.resize(triangles.size());
  for (std::size_t i = 0; i < corners.size(); ++i) {
    if (i == 0 || !(corners[i].first == corners[i - 1].first)) w.points.push_back(corners[i].first);
    const std::uint32_t c = corners[i].second;
    w.faces[c / 3][c % 3] = static_cast<std::uint32_t>(w.points.size() - 1);
  }
  return w;
}

std::uint64_t edge_key(std::uint32_t a, std::uint32_t b) { return (std::uint64_t(a) << 32) | b; }

// The outline of a group as one closed loop of corners (collinear boundary points dropped), counter-
// clockwise about the faces' normal; empty when the boundary is not a single simple loop (a hole, two
// pieces touching at a vertex).
std::vector<Vec3> outline(const Welded& w, std::span<const std::uint32_t> faces, const Vec3& normal) {
  std::unordered_map<std::uint64_t, int> directed;
  for (std::uint32_t f : faces)
    for (int k = 0; k < 3; ++k) ++directed[edge_key(w.faces[f][k], w.faces[f][(k + 1) % 3])];
  std::unordered_map<std::uint32_t, std::uint32_t> next;
  std::size_t boundary = 0;
  for (const auto& [key, count] : directed) {
    const auto a = static_cast<std::uint32_t>(key >> 32), b = static_cast<std::uint32_t>(key);
    if (directed.count(edge_key(b, a))) continue;  // interior edge
    if (count != 1 || !next.emplace(a, b).second) return {};
    ++boundary;
  }
  if (boundary < 3) return {};
  std::vector<std::uint32_t> loop{next.begin()->first};
  for (;;) {
    const auto it = next.find(loop.back());
    if (it == next.end()) return {};
    if (it->second == loop.front()) break;
    loop.push_back(it->second);
    if (loop.size() > boundary) return {};
  }
  if (loop.size() != boundary) return {};  // more than one loop
  std::vector<Vec3> corners;
  const std::size_t n = loop.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 prev = w.points[loop[(i + n - 1) % n]], here = w.points[loop[i]], after = w.points[loop[(i + 1) % n]];
    const Vec3 a = here - prev, b = after - here;
    const double turn = dot(cross(a, b), normal);
    if (std::abs(turn) <= kChartAngle * length(a) * length(b) && dot(a, b) > 0) continue;  // straight on
    corners.push_back(here);
  }
  return corners;
}

double face_area(const Welded& w, std::size_t f) {
  const auto& v = w.faces[f];
  return 0.5 * length(cross(w.points[v[1]] - w.points[v[0]], w.points[v[2]] - w.points[v[0]]));
}

// The same outline gives the same shape whatever the tessellation: start at the lexicographically
// smallest corner, edge_u to the next corner, edge_v to the previous (so cross(edge_u, edge_v) is the
// faces' normal).
Shape canonical(const std::vector<Vec3>& corners, ShapeKind kind) {
  const std::size_t n = corners.size();
  const std::size_t k = std::min_element(corners.begin(), corners.end(), position_less) - corners.begin();
  const Vec3 o = corners[k];
  return {o, corners[(k + 1) % n] - o, corners[(k + n - 1) % n] - o, kind};
}

// One element for the group if its outline is a parallelogram or a triangle that the faces tile
// exactly (their areas sum to its area: no overlap, no fold).
bool merge(const Welded& w, std::span<const std::uint32_t> faces, const Vec3& normal, Shape& out) {
  const std::vector<Vec3> c = outline(w, faces, normal);
  if (c.size() != 3 && c.size() != 4) return false;
  if (c.size() == 4) {
    const Vec3 d = (c[1] - c[0]) - (c[2] - c[3]);  // opposite sides equal and parallel
    if (length(d) > kChartAngle * (length(c[1] - c[0]) + length(c[2] - c[1]))) return false;
  }
  const Shape s = canonical(c, c.size() == 3 ? ShapeKind::triangle : ShapeKind::parallelogram);
  double area = 0;
  for (std::uint32_t f : faces) area += face_area(w, f);
  if (std::abs(area - s.area()) > 1e-9 * s.area() || dot(s.normal(), normal) < 1 - kChartAngle) return false;
  out = s;
  return true;
}

// The uses in the order of their keys, by two counting passes (the larger vertex, then stably the
// smaller): the order among uses of one edge does not matter to the joins below.
template <class Use>
void sort_by_key(std::vector<Use>& uses, std::size_t points) {
  std::vector<Use> other(uses.size());
  for (const int shift : {0, 32}) {
    std::vector<std::uint32_t> start(points + 1, 0);
    for (const Use& u : uses) ++start[((u.key >> shift) & 0xffffffffu) + 1];
    for (std::size_t v = 1; v <= points; ++v) start[v] += start[v - 1];
    for (const Use& u : uses) other[start[(u.key >> shift) & 0xffffffffu]++] = u;
    uses.swap(other);
  }
}

}  // namespace

std::vector<Chart> build_charts(const std::vector<MeshTriangle>& triangles) {
  const Welded w = weld(triangles);
  const std::size_t n = w.faces.size();
  std::vector<Vec3> normal(n);
  Vec3 lo = w.points.empty() ? Vec3() : w.points[0], hi = lo;
  for (const Vec3& p : w.points) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  const double tolerance = kChartPlaneDistance * length(hi - lo);
  for (std::size_t f = 0; f < n; ++f) {
    const auto& v = w.faces[f];
    normal[f] = normalize(cross(w.points[v[1]] - w.points[v[0]], w.points[v[2]] - w.points[v[0]]));
  }

  // Join faces across edges that exactly two faces share in opposite directions (a consistently wound
  // manifold edge), when material and plane agree. Each face's edges are sorted by their undirected
  // key (smaller vertex << 32 | larger), so an edge's uses are neighbours: a manifold edge is a run of
  // exactly two, one each way. Which faces end up joined does not depend on the order of the joins.
  struct Use {
    std::uint64_t key;
    std::uint32_t face;
    bool forward;  // the face runs along it from the smaller vertex to the larger
  };
  std::vector<Use> uses;
  uses.reserve(n * 3);
  for (std::size_t f = 0; f < n; ++f)
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t a = w.faces[f][k], b = w.faces[f][(k + 1) % 3];
      if (a != b) uses.push_back({edge_key(std::min(a, b), std::max(a, b)), static_cast<std::uint32_t>(f), a < b});
    }
  sort_by_key(uses, w.points.size());
  const double cos_angle = std::cos(kChartAngle);
  Groups groups(n);
  for (std::size_t i = 0; i + 1 < uses.size(); ++i) {
    if (uses[i].key != uses[i + 1].key) continue;
    const bool pair = (i + 2 == uses.size() || uses[i + 2].key != uses[i].key) && uses[i].forward != uses[i + 1].forward;
    const std::size_t f = uses[i].forward ? uses[i].face : uses[i + 1].face;
    const std::size_t g = uses[i].forward ? uses[i + 1].face : uses[i].face;
    const auto a = static_cast<std::uint32_t>(uses[i].key >> 32);
    while (i + 1 < uses.size() && uses[i + 1].key == uses[i].key) ++i;  // past the edge's uses
    if (!pair) continue;  // manifold, consistently wound edges only
    const Vec3 centroid = (w.points[w.faces[g][0]] + w.points[w.faces[g][1]] + w.points[w.faces[g][2]]) / 3;
    if (triangles[f].material == triangles[g].material && dot(normal[f], normal[g]) >= cos_angle &&
        std::abs(dot(normal[f], centroid - w.points[a])) <= tolerance)
      groups.unite(f, g);
  }

  // The groups in the order of their first face, each with its faces in order (a counting sort).
  constexpr std::uint32_t kNone = ~std::uint32_t(0);
  std::vector<std::uint32_t> slot(n, kNone), group_of(n), start{0};  // group root -> group; face -> group
  for (std::size_t f = 0; f < n; ++f) {
    std::uint32_t& s = slot[groups.find(f)];
    if (s == kNone) s = static_cast<std::uint32_t>(start.size() - 1), start.push_back(0);
    group_of[f] = s;
    ++start[s + 1];
  }
  for (std::size_t s = 1; s < start.size(); ++s) start[s] += start[s - 1];
  std::vector<std::uint32_t> order(n), fill(start.begin(), start.end() - 1);
  for (std::size_t f = 0; f < n; ++f) order[fill[group_of[f]]++] = static_cast<std::uint32_t>(f);

  std::vector<Chart> charts;
  for (std::size_t s = 0; s + 1 < start.size(); ++s) {
    const std::span<const std::uint32_t> faces(order.data() + start[s], start[s + 1] - start[s]);
    const int material = triangles[faces[0]].material;
    if (faces.size() > 1) {
      // Adjacent pairs can drift along a gently curving surface: the whole group must be flat.
      const Vec3 n0 = normal[faces[0]], p0 = w.points[w.faces[faces[0]][0]];
      bool flat = true;
      for (std::size_t f : faces)
        for (std::uint32_t v : w.faces[f]) flat = flat && std::abs(dot(n0, w.points[v] - p0)) <= tolerance;
      Shape merged;
      if (flat && merge(w, faces, n0, merged)) {
        charts.push_back({merged, material, faces.size()});
        continue;
      }
    }
    for (std::size_t f : faces) {
      const MeshTriangle& t = triangles[f];
      charts.push_back({Shape{t.a, t.b - t.a, t.c - t.a, ShapeKind::triangle}, material, 1});
    }
  }
  return charts;
}

}  // namespace hmcrad
