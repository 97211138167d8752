#pragma once
// T-vertex-free triangulation of one patch's current leaves, for smooth (piecewise-linear) display of a
// piecewise-constant answer (paper section 5, Figures 8 and 9).
//
// Vertices are the leaf centres plus every leaf corner on the patch boundary. Interior triangles join
// the centres of leaves that meet at a leaf corner: three leaves meeting at a T-junction give one
// triangle, four leaves meeting at a cross give two, split along the south-west/north-east diagonal (the
// paper's rule: a leaf never links to its diagonal neighbours above-left or below-right). The strip
// between the outer centres and the boundary is covered by triangles joining a boundary leaf's centre to
// its boundary edge, and to the boundary corner it shares with its neighbour along the boundary. The
// triangles tile [0,1]^2 exactly once for any depth differences; docs/triangulation.md has the argument.
//
// Lookup is O(depth) to find the leaf (an implicit quad-tree over the leaves) plus O(log fan) to find
// the triangle (a binary search over the leaf's triangles, sorted by angle around its centre).
//
// A triangle patch's leaves (cells Cell::triangle / triangle_flipped, docs/triangle-elements.md) are
// triangulated differently: each leaf is a fan from its centroid to its boundary polygon, which holds
// its three corners and every other leaf's corner lying on its edges, so neighbours share every vertex
// of a shared edge and there are no T-vertices. Centroids carry the leaf's value; a corner carries the
// least-squares linear fit of the centroid values of the leaves touching it, clamped to their range
// (so linear functions are reproduced wherever a corner is surrounded by leaves), or their
// inverse-size blend where the fit is undetermined (docs/triangulation.md, "Triangle patches").
//
// Leaves may carry a linear fit (Leaf::fitted, a gradient about the centre: linear elements,
// docs/criteria.md). Then the vertices' values come from the neighbouring fits: a centre carries its
// leaf's fit there (its mean), a boundary vertex or a triangle corner the inverse-size blend of the fits
// of the leaves around it, each evaluated at the vertex (so a corner is valued by its neighbours' fits,
// not by a plane through their centres, and the boundary strip is no longer held at the outer leaves'
// means). The surface is the same piecewise-linear interpolant of those values; a linear field is
// reproduced exactly. (Blending the vertices' whole linear functions inside each triangle, a partition
// of unity, measured worse on adaptive meshes: a big leaf's slope noise, carried far; docs/criteria.md.)
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "hmcrad/quadtree.hpp"
#include "hmcrad/vec3.hpp"

namespace hmcrad {

// One current leaf of a patch's quad-tree: s in [ix, ix+1] / 2^depth, t in [iy, iy+1] / 2^depth (or,
// for a triangle cell, the part of that square Node::cell names), with its constant value (radiosity
// or irradiance; the triangulation does not care which).
struct Leaf {
  std::uint8_t depth = 0;
  std::uint32_t ix = 0, iy = 0;
  Rgb value;  // the mean; with a fit, its value at the centre (centroid)
  Cell cell = Cell::square;
  bool fitted = false;  // a linear element: value + ds (s - centre s) + dt (t - centre t)
  Rgb ds, dt;           // per unit s and t of the patch
};

inline constexpr int kMaxLeafDepth = 31;  // as Node: bounds use 1u << depth

// leaf_centre: a leaf's centre (centroid for triangles). boundary: a quad leaf corner on the patch
// boundary. corner: a triangle leaf's corner (anywhere on the patch).
enum class VertexKind : std::uint8_t { leaf_centre = 0, boundary = 1, corner = 2 };

struct TriVertex {
  double s = 0, t = 0;
  Rgb value;
  Rgb ds, dt;  // the vertex's linear function about (s, t) (zero unless leaves are fitted); blends use it
  VertexKind kind = VertexKind::leaf_centre;
  // leaf_centre: the leaf it is the centre of. boundary: the deepest leaf having it as a corner (ties:
  // lowest index); its value is a blend of the one or two leaves cornering it (see boundary_value).
  std::uint32_t leaf = 0;
};

struct Triangle {
  std::array<std::uint32_t, 3> v{};  // vertex indices, counter-clockwise in (s, t)
  std::uint32_t owner = 0;           // the leaf whose fan holds it (deepest leaf vertex; ties: lowest index)
};

// Where a point falls: its leaf, the triangle used for interpolation and the barycentric weights of
// that triangle's vertices (v[0], v[1], v[2]), which sum to 1.
struct TriangleLocation {
  std::uint32_t leaf = 0;
  std::uint32_t triangle = 0;
  std::array<double, 3> bary{};
};

class PatchTriangulation {
 public:
  struct Range {
    std::uint32_t begin = 0, end = 0;  // [begin, end) into triangles()
  };

  // Throws std::invalid_argument unless the leaves tile [0,1]^2, or all are triangle cells tiling the
  // triangle s, t >= 0, s + t <= 1 (no gaps, no overlaps, depth at most kMaxLeafDepth, or
  // kMaxTreeDepth for triangles, indices in range).
  explicit PatchTriangulation(std::vector<Leaf> leaves);
  bool is_triangle() const { return triangle_; }

  const std::vector<Leaf>& leaves() const { return leaves_; }
  // Vertex i < leaves().size() is the centre of leaf i; boundary vertices follow.
  const std::vector<TriVertex>& vertices() const { return vertices_; }
  // Grouped by owner: fan(l) is leaf l's contiguous range. Every triangle is in exactly one fan.
  const std::vector<Triangle>& triangles() const { return triangles_; }
  Range fan(std::uint32_t leaf) const { return {fan_begin_[leaf], fan_begin_[leaf + 1]}; }
  // Every triangle incident to leaf l's centre, counter-clockwise around it. These are exactly the
  // triangles that overlap leaf l, and they cover it.
  std::span<const std::uint32_t> star(std::uint32_t leaf) const {
    return {star_tris_.data() + star_begin_[leaf], star_tris_.data() + star_begin_[leaf + 1]};
  }

  // The leaf containing (s, t), clamped to [0,1]^2; on a shared edge the leaf on the high side.
  std::uint32_t locate_leaf(double s, double t) const;
  TriangleLocation locate(double s, double t) const;

  Rgb interpolate(double s, double t) const;  // piecewise linear, continuous over the patch
  // Raises every negative leaf and vertex value to 0 (an irradiance is never negative, and a fit's
  // extrapolation into a dark corner can be): both representations are then >= 0 everywhere, and no
  // value moves away from a non-negative truth.
  void clamp_nonnegative();
  Rgb constant(double s, double t) const { return leaves_[locate_leaf(s, t)].value; }

 private:
  // A slot of the lookup tree: >= 0 an inner node (index into tree_), kEmpty, or ~leaf for a leaf.
  using Slot = std::int32_t;

  void build_tree();
  void build_triangles();
  void build_triangle_tree();
  void build_triangle_fans();
  void fit_corner_values(const std::vector<std::vector<std::uint32_t>>& touching);
  void build_stars();
  std::uint32_t locate_fixed(std::uint64_t x, std::uint64_t y) const;
  TriangleLocation best_in_star(std::uint32_t leaf, double s, double t, std::size_t first,
                                std::size_t count) const;

  std::vector<Leaf> leaves_;
  std::vector<TriVertex> vertices_;
  std::vector<Triangle> triangles_;
  std::vector<std::uint32_t> fan_begin_;  // size leaves + 1

  std::vector<std::uint32_t> star_begin_;  // size leaves + 1, into star_tris_ / star_angle_
  std::vector<std::uint32_t> star_tris_;
  std::vector<double> star_angle_;  // angle at which each star triangle's wedge starts, ascending

  Slot root_ = 0;
  std::vector<std::array<Slot, 4>> tree_;  // children c = (s-high ? 1 : 0) + (t-high ? 2 : 0), as Node
  int max_depth_ = 0;
  bool triangle_ = false;  // triangle leaves: fans per leaf, star(l) == fan(l)
};

// The current nodes of `patch` in `forest`, in the order patch_leaves (and so a triangulation) lists them.
std::vector<NodeId> patch_leaf_nodes(const Forest& forest, int patch);
// The current leaves of `patch` in `forest`, each valued node_value[id] (indexed by NodeId).
std::vector<Leaf> patch_leaves(const Forest& forest, int patch, const std::vector<Rgb>& node_value);
// The same with linear fits: node_ds, node_dt the gradients per unit patch s, t about each node's centre.
std::vector<Leaf> patch_leaves(const Forest& forest, int patch, const std::vector<Rgb>& node_value,
                               const std::vector<Rgb>& node_ds, const std::vector<Rgb>& node_dt);

}  // namespace hmcrad
