// The T-vertex-free triangulation (paper section 5): a conforming tiling of the patch square for
// random forests with large depth differences, continuous interpolation, exact lookups, and agreement
// with a literal implementation of the paper's per-leaf ring rule.
#include "hmcrad/triangulate.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>
#include <stdexcept>
#include <vector>

#include "hmcrad/quadtree.hpp"

namespace hmcrad {
namespace {

// ---------------------------------------------------------------------------------------------------
// Forests

Rgb random_rgb(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  return {u(rng), u(rng), u(rng)};
}

std::vector<Leaf> split_leaf(std::vector<Leaf> leaves, std::size_t i) {
  const Leaf l = leaves[i];
  leaves.erase(leaves.begin() + std::ptrdiff_t(i));
  for (std::uint32_t c = 0; c < 4; ++c)
    leaves.push_back({std::uint8_t(l.depth + 1), 2 * l.ix + (c & 1u), 2 * l.iy + (c >> 1), l.value});
  return leaves;
}

void randomise_values(std::vector<Leaf>& leaves, std::mt19937_64& rng) {
  for (Leaf& l : leaves) l.value = random_rgb(rng);
}

// Random split sequence from the root: split a random leaf `splits` times (depth capped).
std::vector<Leaf> random_forest(std::uint64_t seed, int splits, int max_depth) {
  std::mt19937_64 rng(seed);
  std::vector<Leaf> leaves{{0, 0, 0, {}}};
  for (int k = 0; k < splits; ++k) {
    const std::size_t i = std::uniform_int_distribution<std::size_t>(0, leaves.size() - 1)(rng);
    if (leaves[i].depth < max_depth) leaves = split_leaf(std::move(leaves), i);
  }
  randomise_values(leaves, rng);
  return leaves;
}

double lo_s(const Leaf& l) { return std::ldexp(double(l.ix), -l.depth); }
double lo_t(const Leaf& l) { return std::ldexp(double(l.iy), -l.depth); }
double side(const Leaf& l) { return std::ldexp(1.0, -l.depth); }

// Shallow everywhere (depth 1-2), with a few points each driven down to depth 7-8, so neighbours
// differ by up to 6 levels.
std::vector<Leaf> spike_forest(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Leaf> leaves = split_leaf({{0, 0, 0, {}}}, 0);
  for (std::size_t i = 0; i < 4; ++i)
    if (u(rng) < 0.5) leaves = split_leaf(std::move(leaves), i);  // may pick a child: still depth <= 2
  const int spikes = 1 + int(rng() % 3);
  for (int k = 0; k < spikes; ++k) {
    // Near a corner of the patch or of a depth-1 quadrant, so the spike hugs a shallow leaf's edge.
    const double cs = 0.5 * double(rng() % 3), ct = 0.5 * double(rng() % 3);
    const double ps = std::clamp(cs + (u(rng) - 0.5) * 0.02, 0.0, 1.0);
    const double pt = std::clamp(ct + (u(rng) - 0.5) * 0.02, 0.0, 1.0);
    const int depth = 7 + int(rng() % 2);
    for (;;) {
      std::size_t i = 0;
      while (!(ps >= lo_s(leaves[i]) && ps <= lo_s(leaves[i]) + side(leaves[i]) && pt >= lo_t(leaves[i]) &&
               pt <= lo_t(leaves[i]) + side(leaves[i])))
        ++i;
      if (leaves[i].depth >= depth) break;
      leaves = split_leaf(std::move(leaves), i);
    }
  }
  randomise_values(leaves, rng);
  return leaves;
}

std::vector<Leaf> uniform_forest(int depth) {
  std::vector<Leaf> leaves;
  const std::uint32_t n = 1u << depth;
  for (std::uint32_t y = 0; y < n; ++y)
    for (std::uint32_t x = 0; x < n; ++x) leaves.push_back({std::uint8_t(depth), x, y, Rgb(x, y, x + y)});
  return leaves;
}

std::vector<std::vector<Leaf>> test_forests() {
  std::vector<std::vector<Leaf>> forests{uniform_forest(0), uniform_forest(1), uniform_forest(3)};
  for (std::uint64_t seed = 1; seed <= 12; ++seed) forests.push_back(random_forest(seed, 40, 6));
  for (std::uint64_t seed = 100; seed <= 111; ++seed) forests.push_back(spike_forest(seed));
  return forests;
}

// ---------------------------------------------------------------------------------------------------
// Exact geometry: every vertex coordinate is k / 2^(d+1) with d <= 8, so scaling by 2^10 gives exact
// integers and integer orientations are exact.

constexpr double kScale = 1024.0;
struct IPoint {
  std::int64_t x, y;
  auto operator<=>(const IPoint&) const = default;
};

IPoint exact(const TriVertex& v) {
  const double x = v.s * kScale, y = v.t * kScale;
  EXPECT_EQ(x, std::floor(x));
  EXPECT_EQ(y, std::floor(y));
  return {std::int64_t(x), std::int64_t(y)};
}

std::int64_t orient(IPoint a, IPoint b, IPoint c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

std::array<IPoint, 3> corners(const PatchTriangulation& tri, const Triangle& t) {
  return {exact(tri.vertices()[t.v[0]]), exact(tri.vertices()[t.v[1]]), exact(tri.vertices()[t.v[2]])};
}

// Interiors of two CCW triangles are disjoint iff some edge line of one has the other on its closed
// outer side (separating axis theorem for convex polygons).
bool interiors_disjoint(const std::array<IPoint, 3>& a, const std::array<IPoint, 3>& b) {
  auto separates = [](const std::array<IPoint, 3>& p, const std::array<IPoint, 3>& q) {
    for (int e = 0; e < 3; ++e) {
      bool all_out = true;
      for (const IPoint& v : q) all_out = all_out && orient(p[e], p[(e + 1) % 3], v) <= 0;
      if (all_out) return true;
    }
    return false;
  };
  return separates(a, b) || separates(b, a);
}

int max_neighbour_depth_gap(const PatchTriangulation& tri) {
  const auto n = std::uint32_t(tri.leaves().size());
  int gap = 0;
  for (const Triangle& t : tri.triangles())
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = t.v[e], b = t.v[(e + 1) % 3];
      if (a < n && b < n) gap = std::max(gap, std::abs(int(tri.leaves()[a].depth) - int(tri.leaves()[b].depth)));
    }
  return gap;
}

// ---------------------------------------------------------------------------------------------------
// Structural checks

void check_cover(const PatchTriangulation& tri) {
  const std::int64_t square = std::int64_t(kScale) * std::int64_t(kScale);
  std::int64_t twice_area = 0;
  double area = 0;
  for (const Triangle& t : tri.triangles()) {
    const auto p = corners(tri, t);
    const std::int64_t o = orient(p[0], p[1], p[2]);
    ASSERT_GT(o, 0) << "degenerate or clockwise triangle";
    twice_area += o;
    const auto &a = tri.vertices()[t.v[0]], &b = tri.vertices()[t.v[1]], &c = tri.vertices()[t.v[2]];
    area += 0.5 * ((b.s - a.s) * (c.t - a.t) - (b.t - a.t) * (c.s - a.s));
  }
  EXPECT_EQ(twice_area, 2 * square);
  EXPECT_NEAR(area, 1.0, 1e-12);
}

void check_no_overlap(const PatchTriangulation& tri) {
  struct Box {
    std::int64_t x0, x1, y0, y1;
    std::size_t id;
  };
  std::vector<Box> boxes;
  for (std::size_t i = 0; i < tri.triangles().size(); ++i) {
    const auto p = corners(tri, tri.triangles()[i]);
    boxes.push_back({std::min({p[0].x, p[1].x, p[2].x}), std::max({p[0].x, p[1].x, p[2].x}),
                     std::min({p[0].y, p[1].y, p[2].y}), std::max({p[0].y, p[1].y, p[2].y}), i});
  }
  std::sort(boxes.begin(), boxes.end(), [](const Box& a, const Box& b) { return a.x0 < b.x0; });
  std::size_t pairs = 0;
  for (std::size_t i = 0; i < boxes.size(); ++i)
    for (std::size_t j = i + 1; j < boxes.size() && boxes[j].x0 < boxes[i].x1; ++j) {
      if (boxes[j].y0 >= boxes[i].y1 || boxes[i].y0 >= boxes[j].y1) continue;
      ++pairs;
      ASSERT_TRUE(interiors_disjoint(corners(tri, tri.triangles()[boxes[i].id]),
                                     corners(tri, tri.triangles()[boxes[j].id])))
          << "triangles " << boxes[i].id << " and " << boxes[j].id << " overlap";
    }
  if (tri.triangles().size() > 4) {
    EXPECT_GT(pairs, 0u);
  }  // the check did look at neighbours
}

void check_edges(const PatchTriangulation& tri) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
  for (const Triangle& t : tri.triangles()) {
    for (int e = 0; e < 3; ++e) {
      const std::pair<std::uint32_t, std::uint32_t> edge{t.v[e], t.v[(e + 1) % 3]};
      ASSERT_EQ(++directed[edge], 1) << "edge used twice";
    }
  }
  const auto on_side = [](IPoint a, IPoint b) {
    const std::int64_t one = std::int64_t(kScale);
    return (a.x == 0 && b.x == 0) || (a.y == 0 && b.y == 0) || (a.x == one && b.x == one) ||
           (a.y == one && b.y == one);
  };
  for (const auto& [edge, count] : directed) {
    const bool twin = directed.count({edge.second, edge.first}) > 0;
    const IPoint a = exact(tri.vertices()[edge.first]), b = exact(tri.vertices()[edge.second]);
    EXPECT_EQ(twin, !on_side(a, b)) << "interior edges need a twin, boundary edges must have none";
  }
}

void check_no_t_vertex(const PatchTriangulation& tri) {
  std::vector<std::pair<IPoint, std::uint32_t>> points;
  for (std::uint32_t i = 0; i < tri.vertices().size(); ++i) points.emplace_back(exact(tri.vertices()[i]), i);
  std::sort(points.begin(), points.end());
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (const Triangle& t : tri.triangles())
    for (int e = 0; e < 3; ++e) edges.insert(std::minmax(t.v[e], t.v[(e + 1) % 3]));
  for (const auto& [i, j] : edges) {
    const IPoint a = exact(tri.vertices()[i]), b = exact(tri.vertices()[j]);
    const auto lo = std::lower_bound(points.begin(), points.end(), std::make_pair(IPoint{std::min(a.x, b.x), INT64_MIN}, 0u));
    for (auto it = lo; it != points.end() && it->first.x <= std::max(a.x, b.x); ++it) {
      const IPoint p = it->first;
      if (p == a || p == b || orient(a, b, p) != 0) continue;
      const bool inside = std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
                          p.y <= std::max(a.y, b.y);
      EXPECT_FALSE(inside) << "T-vertex " << it->second << " on edge " << i << "-" << j;
    }
  }
}

void check_vertices_and_fans(const PatchTriangulation& tri) {
  const auto n = std::uint32_t(tri.leaves().size());
  for (std::uint32_t i = 0; i < tri.vertices().size(); ++i) {
    const TriVertex& v = tri.vertices()[i];
    if (i < n) {
      const Leaf& l = tri.leaves()[i];
      EXPECT_EQ(v.kind, VertexKind::leaf_centre);
      EXPECT_EQ(v.leaf, i);
      EXPECT_EQ(v.s, lo_s(l) + 0.5 * side(l));
      EXPECT_EQ(v.t, lo_t(l) + 0.5 * side(l));
      EXPECT_EQ(v.value, l.value);
    } else {
      EXPECT_EQ(v.kind, VertexKind::boundary);
      EXPECT_TRUE(v.s == 0 || v.s == 1 || v.t == 0 || v.t == 1);
    }
  }
  // Fans partition the triangles; each triangle's owner is one of its vertices.
  std::uint32_t next = 0;
  for (std::uint32_t l = 0; l < n; ++l) {
    const auto range = tri.fan(l);
    EXPECT_EQ(range.begin, next);
    next = range.end;
    for (std::uint32_t t = range.begin; t < range.end; ++t) {
      const auto& v = tri.triangles()[t].v;
      EXPECT_EQ(tri.triangles()[t].owner, l);
      EXPECT_TRUE(v[0] == l || v[1] == l || v[2] == l);
    }
  }
  EXPECT_EQ(next, tri.triangles().size());
  // Stars are exactly the triangles incident to each centre.
  std::vector<std::set<std::uint32_t>> incident(n);
  for (std::uint32_t t = 0; t < tri.triangles().size(); ++t)
    for (std::uint32_t v : tri.triangles()[t].v)
      if (v < n) incident[v].insert(t);
  for (std::uint32_t l = 0; l < n; ++l) {
    const auto star = tri.star(l);
    EXPECT_EQ(std::set<std::uint32_t>(star.begin(), star.end()), incident[l]);
  }
}

TEST(Triangulate, ConformingTilingOfTheSquare) {
  for (const auto& leaves : test_forests()) {
    const PatchTriangulation tri(leaves);
    SCOPED_TRACE(testing::Message() << leaves.size() << " leaves");
    check_cover(tri);
    check_no_overlap(tri);
    check_edges(tri);
    check_no_t_vertex(tri);
    check_vertices_and_fans(tri);
    if (HasFatalFailure()) return;
  }
}

TEST(Triangulate, SpikeForestsReachDepthGapsOfSix) {
  int gap = 0;
  for (std::uint64_t seed = 100; seed <= 111; ++seed) gap = std::max(gap, max_neighbour_depth_gap(PatchTriangulation(spike_forest(seed))));
  EXPECT_GE(gap, 6);
}

// ---------------------------------------------------------------------------------------------------
// The paper's rule, implemented literally per leaf: the ring of adjacent leaf centres (edge and
// corner neighbours) and the leaf's corners on the patch boundary, in angular order, less the corner
// neighbours above-left and below-right; consecutive pairs make triangles with the centre. Each
// triangle is then emitted by each of its leaf vertices; as a set it must equal ours.

using PointTriangle = std::array<IPoint, 3>;  // rotated so the smallest point comes first: CCW kept

PointTriangle canonical(PointTriangle t) {
  std::rotate(t.begin(), std::min_element(t.begin(), t.end()), t.end());
  return t;
}

std::set<PointTriangle> paper_rings(const std::vector<Leaf>& leaves) {
  std::set<PointTriangle> out;
  auto centre = [](const Leaf& l) {
    return IPoint{std::int64_t((lo_s(l) + 0.5 * side(l)) * kScale), std::int64_t((lo_t(l) + 0.5 * side(l)) * kScale)};
  };
  for (const Leaf& me : leaves) {
    const double x0 = lo_s(me), x1 = x0 + side(me), y0 = lo_t(me), y1 = y0 + side(me);
    const IPoint c = centre(me);
    std::vector<IPoint> ring;
    for (const Leaf& o : leaves) {
      if (&o == &me) continue;
      const double ox0 = lo_s(o), ox1 = ox0 + side(o), oy0 = lo_t(o), oy1 = oy0 + side(o);
      const double wx = std::min(x1, ox1) - std::max(x0, ox0), wy = std::min(y1, oy1) - std::max(y0, oy0);
      if (wx < 0 || wy < 0) continue;  // not touching
      if (wx == 0 && wy == 0) {        // a corner (diagonal) neighbour
        const bool above_left = ox1 == x0 && oy0 == y1, below_right = ox0 == x1 && oy1 == y0;
        if (above_left || below_right) continue;
      }
      ring.push_back(centre(o));
    }
    for (double px : {x0, x1})
      for (double py : {y0, y1})
        if (px == 0 || px == 1 || py == 0 || py == 1) ring.push_back({std::int64_t(px * kScale), std::int64_t(py * kScale)});
    std::sort(ring.begin(), ring.end(), [&](IPoint a, IPoint b) {
      return std::atan2(double(a.y - c.y), double(a.x - c.x)) < std::atan2(double(b.y - c.y), double(b.x - c.x));
    });
    if (ring.size() < 2) continue;
    for (std::size_t k = 0; k < ring.size(); ++k) out.insert(canonical({c, ring[k], ring[(k + 1) % ring.size()]}));
  }
  return out;
}

TEST(Triangulate, SameTrianglesAsThePapersRingRule) {
  for (const auto& leaves : test_forests()) {
    if (leaves.size() == 1) continue;  // one leaf: the paper's ring is its four corners, as ours
    const PatchTriangulation tri(leaves);
    std::set<PointTriangle> ours;
    for (const Triangle& t : tri.triangles()) ours.insert(canonical(corners(tri, t)));
    EXPECT_EQ(ours.size(), tri.triangles().size());
    EXPECT_EQ(paper_rings(leaves), ours) << leaves.size() << " leaves, depth gap "
                                         << max_neighbour_depth_gap(tri);
  }
}

TEST(Triangulate, UniformGridSplitsEveryCellSouthWestToNorthEast) {
  const auto leaves = uniform_forest(2);  // leaf index = 4 * y + x
  const PatchTriangulation tri(leaves);
  std::set<std::pair<std::uint32_t, std::uint32_t>> edges;
  for (const Triangle& t : tri.triangles())
    for (int e = 0; e < 3; ++e) edges.insert(std::minmax(t.v[e], t.v[(e + 1) % 3]));
  for (std::uint32_t y = 0; y + 1 < 4; ++y)
    for (std::uint32_t x = 0; x + 1 < 4; ++x) {
      EXPECT_TRUE(edges.count({4 * y + x, 4 * (y + 1) + x + 1})) << "SW-NE diagonal kept";
      EXPECT_FALSE(edges.count({4 * y + x + 1, 4 * (y + 1) + x})) << "NW-SE diagonal culled";
    }
  // 9 cells x 2 inside, 16 boundary edges, 12 corners between boundary leaves.
  EXPECT_EQ(tri.triangles().size(), 18u + 16u + 12u);
  EXPECT_EQ(tri.vertices().size(), 16u + 16u);
}

// ---------------------------------------------------------------------------------------------------
// Values and lookup

// The leaf whose open square holds (s, t), by brute force.
std::size_t containing_leaf(const std::vector<Leaf>& leaves, double s, double t) {
  for (std::size_t i = 0; i < leaves.size(); ++i)
    if (s > lo_s(leaves[i]) && s < lo_s(leaves[i]) + side(leaves[i]) && t > lo_t(leaves[i]) &&
        t < lo_t(leaves[i]) + side(leaves[i]))
      return i;
  return leaves.size();
}

TEST(Triangulate, ConstantAndCentreValuesAreTheLeafValues) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const auto& leaves : test_forests()) {
    const PatchTriangulation tri(leaves);
    for (int k = 0; k < 500; ++k) {
      const double s = u(rng), t = u(rng);
      const std::size_t i = containing_leaf(leaves, s, t);
      if (i == leaves.size()) continue;  // on an edge
      EXPECT_EQ(tri.locate_leaf(s, t), i);
      EXPECT_EQ(tri.constant(s, t), leaves[i].value);
    }
    for (const Leaf& l : leaves) {
      const double s = lo_s(l) + 0.5 * side(l), t = lo_t(l) + 0.5 * side(l);
      EXPECT_EQ(tri.interpolate(s, t), l.value);  // exactly
    }
  }
}

// A fitted field that dips below zero (leaf values of both signs, steep slopes pushing boundary vertices
// further down): before clamping some interpolated values are negative (so the check below can fail);
// after, none is, and wherever every vertex of the point's triangle was already >= 0 the value is
// unchanged.
TEST(Triangulate, ClampNonnegativeRaisesOnlyNegativeValues) {
  for (const auto& base : test_forests()) {
    std::vector<Leaf> leaves = base;
    for (std::size_t i = 0; i < leaves.size(); ++i) {
      const double v = i % 3 == 0 ? -0.5 : 1.0 + double(i % 5);
      leaves[i].value = Rgb(v, v, v);
      leaves[i].fitted = true;
      leaves[i].ds = Rgb(-8, -8, -8);
      leaves[i].dt = Rgb(3, 3, 3);
    }
    const PatchTriangulation raw(leaves);
    PatchTriangulation tri(leaves);
    tri.clamp_nonnegative();
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    int negative_before = 0;
    for (int k = 0; k < 500; ++k) {
      const double s = u(rng), t = u(rng);
      const Rgb before = raw.interpolate(s, t), after = tri.interpolate(s, t);
      negative_before += before[0] < 0;
      EXPECT_GE(after[0], 0.0);
      EXPECT_GE(tri.constant(s, t)[0], 0.0);
      const auto& v = raw.triangles()[raw.locate(s, t).triangle].v;
      bool all_nonnegative = true;
      for (int j = 0; j < 3; ++j) all_nonnegative = all_nonnegative && raw.vertices()[v[j]].value[0] >= 0;
      if (all_nonnegative) EXPECT_EQ(after[0], before[0]);
    }
    EXPECT_GT(negative_before, 0);
  }
}

TEST(Triangulate, LocateFindsAContainingTriangleOfTheLeafsStar) {
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const auto& leaves : test_forests()) {
    const PatchTriangulation tri(leaves);
    std::vector<std::pair<double, double>> points{{0, 0}, {1, 0}, {1, 1}, {0, 1}, {0.5, 0.5}, {0.5, 0}, {1, 0.25}};
    for (int k = 0; k < 2000; ++k) points.emplace_back(u(rng), u(rng));
    for (const Leaf& l : leaves)  // leaf corners and edge midpoints: on wedge edges and T-junctions
      for (double fx : {0.0, 0.5, 1.0})
        for (double fy : {0.0, 0.5, 1.0}) points.emplace_back(lo_s(l) + fx * side(l), lo_t(l) + fy * side(l));
    for (const auto& [s, t] : points) {
      const TriangleLocation at = tri.locate(s, t);
      const auto star = tri.star(at.leaf);
      EXPECT_NE(std::find(star.begin(), star.end(), at.triangle), star.end());
      const auto& v = tri.triangles()[at.triangle].v;
      double ps = 0, pt = 0;
      for (int j = 0; j < 3; ++j) {
        EXPECT_GE(at.bary[j], -1e-12) << "at " << s << ", " << t;
        ps += at.bary[j] * tri.vertices()[v[j]].s;
        pt += at.bary[j] * tri.vertices()[v[j]].t;
      }
      EXPECT_NEAR(at.bary[0] + at.bary[1] + at.bary[2], 1.0, 1e-12);
      EXPECT_NEAR(ps, s, 1e-12);
      EXPECT_NEAR(pt, t, 1e-12);
    }
  }
}

// Largest gradient (per channel) of the piecewise-linear interpolant: its Lipschitz constant.
double max_gradient(const PatchTriangulation& tri) {
  double g = 0;
  for (const Triangle& t : tri.triangles()) {
    const auto &a = tri.vertices()[t.v[0]], &b = tri.vertices()[t.v[1]], &c = tri.vertices()[t.v[2]];
    const double det = (b.s - a.s) * (c.t - a.t) - (b.t - a.t) * (c.s - a.s);
    for (int ch = 0; ch < kChannels; ++ch) {
      const double db = b.value[ch] - a.value[ch], dc = c.value[ch] - a.value[ch];
      const double gs = (db * (c.t - a.t) - dc * (b.t - a.t)) / det;
      const double gt = (dc * (b.s - a.s) - db * (c.s - a.s)) / det;
      g = std::max(g, std::hypot(gs, gt));
    }
  }
  return g;
}

TEST(Triangulate, InterpolationIsContinuousAcrossLeafEdges) {
  for (const auto& leaves : test_forests()) {
    const PatchTriangulation tri(leaves);
    const double lipschitz = max_gradient(tri);
    double constant_jump = 0;
    for (const Leaf& l : leaves) {
      const double x0 = lo_s(l), y0 = lo_t(l), w = side(l);
      for (double h : {1e-6, 1e-9}) {
        for (int k = 1; k < 16; ++k) {
          const double f = k / 16.0 + 1.0 / 64.0;  // off the dyadic points where vertices sit
          // Across the left and bottom edges (each interior leaf edge is some leaf's left or bottom).
          const std::array<std::array<double, 4>, 2> crossings{{{x0 - h, y0 + f * w, x0 + h, y0 + f * w},
                                                                {x0 + f * w, y0 - h, x0 + f * w, y0 + h}}};
          for (const auto& c : crossings) {
            if (c[0] < 0 || c[1] < 0) continue;  // that edge is on the patch boundary
            const Rgb a = tri.interpolate(c[0], c[1]), b = tri.interpolate(c[2], c[3]);
            for (int ch = 0; ch < kChannels; ++ch) {
              EXPECT_LE(std::abs(a[ch] - b[ch]), 2 * h * lipschitz * (1 + 1e-6) + 1e-13);
            }
            const Rgb jump = tri.constant(c[0], c[1]) - tri.constant(c[2], c[3]);
            for (int ch = 0; ch < kChannels; ++ch) constant_jump = std::max(constant_jump, std::abs(jump[ch]));
          }
        }
      }
    }
    if (leaves.size() > 1) {
    EXPECT_GT(constant_jump, 0.01);
  }  // the probes do straddle real jumps
  }
}

TEST(Triangulate, ReproducesLinearFunctionsAwayFromTheBoundary) {
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const auto linear = [](double s, double t) { return Rgb(0.25 + 2 * s - 3 * t, -1 + 0.5 * s + 4 * t, 7 * s); };
  for (auto leaves : test_forests()) {
    for (Leaf& l : leaves) l.value = linear(lo_s(l) + 0.5 * side(l), lo_t(l) + 0.5 * side(l));
    const PatchTriangulation tri(leaves);
    const auto n = std::uint32_t(leaves.size());
    int tested = 0;
    for (const Triangle& t : tri.triangles()) {
      if (t.v[0] >= n || t.v[1] >= n || t.v[2] >= n) continue;  // touches a boundary vertex
      for (int k = 0; k < 4; ++k) {
        double a = u(rng), b = u(rng);
        if (a + b > 1) a = 1 - a, b = 1 - b;
        const auto &p = tri.vertices()[t.v[0]], &q = tri.vertices()[t.v[1]], &r = tri.vertices()[t.v[2]];
        const double s = p.s + a * (q.s - p.s) + b * (r.s - p.s), tt = p.t + a * (q.t - p.t) + b * (r.t - p.t);
        const Rgb got = tri.interpolate(s, tt), want = linear(s, tt);
        for (int ch = 0; ch < kChannels; ++ch) {
          EXPECT_NEAR(got[ch], want[ch], 1e-12);
        }
        ++tested;
      }
    }
    if (n >= 16) {
    EXPECT_GT(tested, 0);
  }
  }
}

TEST(Triangulate, BoundaryVerticesBlendTheirLeavesByInverseSize) {
  for (const auto& leaves : test_forests()) {
    const PatchTriangulation tri(leaves);
    for (std::size_t i = leaves.size(); i < tri.vertices().size(); ++i) {
      const TriVertex& v = tri.vertices()[i];
      Rgb sum;
      double weight = 0;
      int deepest = -1;
      for (const Leaf& l : leaves)
        for (double fx : {0.0, 1.0})
          for (double fy : {0.0, 1.0})
            if (lo_s(l) + fx * side(l) == v.s && lo_t(l) + fy * side(l) == v.t) {
              sum += l.value / side(l);
              weight += 1 / side(l);
              deepest = std::max(deepest, int(l.depth));
            }
      ASSERT_GT(weight, 0) << "boundary vertex is no leaf corner";
      for (int ch = 0; ch < kChannels; ++ch) {
        EXPECT_NEAR(v.value[ch], sum[ch] / weight, 1e-15);
      }
      EXPECT_EQ(int(leaves[v.leaf].depth), deepest);
    }
  }
}

TEST(Triangulate, InterpolantStaysWithinTheLeafValues) {
  std::mt19937_64 rng(10);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (const auto& leaves : test_forests()) {
    const PatchTriangulation tri(leaves);
    Rgb lo(INFINITY, INFINITY, INFINITY), hi(-INFINITY, -INFINITY, -INFINITY);
    for (const Leaf& l : leaves)
      for (int ch = 0; ch < kChannels; ++ch) lo[ch] = std::min(lo[ch], l.value[ch]), hi[ch] = std::max(hi[ch], l.value[ch]);
    for (int k = 0; k < 1000; ++k) {
      const Rgb v = tri.interpolate(u(rng), u(rng));
      for (int ch = 0; ch < kChannels; ++ch) {
        EXPECT_GE(v[ch], lo[ch] - 1e-12);
        EXPECT_LE(v[ch], hi[ch] + 1e-12);
      }
    }
  }
}

TEST(Triangulate, SingleLeafIsFourTrianglesAndConstant) {
  const PatchTriangulation tri({{0, 0, 0, Rgb(1, 2, 3)}});
  EXPECT_EQ(tri.triangles().size(), 4u);
  EXPECT_EQ(tri.vertices().size(), 5u);
  for (double s : {0.0, 0.3, 1.0})
    for (double t : {0.0, 0.7, 1.0}) {
      const Rgb v = tri.interpolate(s, t);
      for (int ch = 0; ch < kChannels; ++ch) {
        EXPECT_NEAR(v[ch], ch + 1.0, 1e-15);
      }
    }
  EXPECT_EQ(tri.interpolate(-5, 7), tri.interpolate(0, 1));  // clamped to the patch
}

TEST(Triangulate, RejectsLeavesThatDoNotTile) {
  EXPECT_THROW(PatchTriangulation({}), std::invalid_argument);
  auto leaves = uniform_forest(1);
  auto gap = leaves;
  gap.pop_back();
  EXPECT_THROW(PatchTriangulation{gap}, std::invalid_argument);
  auto overlap = leaves;
  overlap.push_back({0, 0, 0, {}});
  EXPECT_THROW(PatchTriangulation{overlap}, std::invalid_argument);
  auto nested = leaves;
  nested.push_back({2, 0, 0, {}});
  EXPECT_THROW(PatchTriangulation{nested}, std::invalid_argument);
  auto twice = leaves;
  twice.push_back(leaves[2]);
  EXPECT_THROW(PatchTriangulation{twice}, std::invalid_argument);
  EXPECT_THROW(PatchTriangulation({{1, 2, 0, {}}}), std::invalid_argument);
  EXPECT_THROW(PatchTriangulation({{32, 0, 0, {}}}), std::invalid_argument);
}

TEST(Triangulate, PatchLeavesReadsTheCurrentLayerOfAForest) {
  Forest forest = Forest::adaptive(2, 6);
  forest.split(forest.root(1), 0);
  const Node& root = forest.node(forest.root(1));
  forest.split(root.first_child + 3, 0);
  std::vector<Rgb> values(forest.size());
  for (std::size_t id = 0; id < values.size(); ++id) values[id] = Rgb(double(id), 0, 0);
  const auto leaves = patch_leaves(forest, 1, values);
  EXPECT_EQ(leaves.size(), 7u);
  for (const Leaf& l : leaves) {
    EXPECT_GE(l.depth, 1);
  }
  const PatchTriangulation tri(leaves);  // tiles the patch
  EXPECT_EQ(patch_leaves(forest, 0, values).size(), 1u);
}

}  // namespace
}  // namespace hmcrad
