// The child-to-parent map of the linear basis, worked out once per (parent cell, child) from the cells'
// own coordinate maps (Node::local, Node::patch_point), so it follows child_cell wherever that goes.
#include "hmcrad/basis.hpp"

namespace hmcrad {

namespace {

ChildBasisMap compute_map(Cell cell, int c) {
  const Node parent{.depth = 1, .cell = cell};
  const ChildCell cc = child_cell(cell, 0, 0, c);
  const Node child{.depth = 2, .cell = cc.cell, .ix = cc.ix, .iy = cc.iy};
  const bool triangle = cell != Cell::square;
  // The parent's basis at the child's own point (a, b).
  const auto parent_basis = [&](double a, double b) {
    double s, t, pa, pb;
    child.patch_point(a, b, s, t);
    parent.local(s, t, pa, pb);
    return linear_basis(triangle, pa, pb);
  };
  // phi^C = g0 + G (a, b) and phi^P = h0 + H (a, b) on the child; then phi^P = h0 - H G^-1 g0 + H G^-1 phi^C.
  const BasisValues g0 = linear_basis(triangle, 0, 0), gu = linear_basis(triangle, 1, 0), gv = linear_basis(triangle, 0, 1);
  const BasisValues h0 = parent_basis(0, 0), hu = parent_basis(1, 0), hv = parent_basis(0, 1);
  const double G[2][2] = {{gu[0] - g0[0], gv[0] - g0[0]}, {gu[1] - g0[1], gv[1] - g0[1]}};
  const double H[2][2] = {{hu[0] - h0[0], hv[0] - h0[0]}, {hu[1] - h0[1], hv[1] - h0[1]}};
  const double det = G[0][0] * G[1][1] - G[0][1] * G[1][0];
  const double inv[2][2] = {{G[1][1] / det, -G[0][1] / det}, {-G[1][0] / det, G[0][0] / det}};
  ChildBasisMap m;
  for (int k = 0; k < kBasis; ++k) {
    for (int j = 0; j < kBasis; ++j) m.scale[k][j] = H[k][0] * inv[0][j] + H[k][1] * inv[1][j];
    m.offset[k] = h0[k] - (m.scale[k][0] * g0[0] + m.scale[k][1] * g0[1]);
  }
  return m;
}

struct MapTable {
  ChildBasisMap maps[3][4];
  MapTable() {
    for (Cell cell : {Cell::square, Cell::triangle, Cell::triangle_flipped})
      for (int c = 0; c < 4; ++c) maps[int(cell)][c] = compute_map(cell, c);
  }
};

}  // namespace

ChildBasisMap child_basis_map(Cell parent, int c) {
  static const MapTable table;
  return table.maps[int(parent)][c];
}

}  // namespace hmcrad
