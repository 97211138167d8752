#pragma once
// The linear basis each node's moments are tallied in: two functions of the node's own coordinates
// (a, b) (Node::local), orthogonal to 1 and to each other over the cell (uniform measure), so that a
// leaf's L2 projection of irradiance onto {1, phi1, phi2} has independent coefficients
// c_k = (integral of E phi_k) / (integral of phi_k^2) (docs/criteria.md, "Linear elements").
//
//  square cell (a, b in [0,1]^2):          phi1 = a - 1/2,   phi2 = b - 1/2;          <phi^2> = 1/12, 1/12
//  triangle cell (a, b >= 0, a + b <= 1):  phi1 = a - 1/3,   phi2 = b + a/2 - 1/2;    <phi^2> = 1/18, 1/24
//
// Both vanish at the cell's centroid, so the constant coefficient is the cell mean. The triangle pair
// is the Gram-Schmidt orthogonalisation of (a, b) against 1: <(a-1/3)(b-1/3)> = -1/36 is removed by
// adding (a-1/3)/2 to b-1/3. Both triangle orientations use the same formulas in their own (a, b).
#include <array>

#include "hmcrad/quadtree.hpp"

namespace hmcrad {

inline constexpr int kBasis = 2;  // linear functions beside the constant
using BasisValues = std::array<double, kBasis>;

inline BasisValues linear_basis(bool triangle, double a, double b) {
  if (!triangle) return {a - 0.5, b - 0.5};
  return {a - 1.0 / 3, b + 0.5 * a - 0.5};
}

// <phi_k^2>: the mean of phi_k^2 over the cell.
inline BasisValues basis_norm(bool triangle) {
  if (!triangle) return {1.0 / 12, 1.0 / 12};
  return {1.0 / 18, 1.0 / 24};
}

// The cell's centroid in its own (a, b), where both basis functions vanish.
inline std::array<double, 2> basis_centre(bool triangle) {
  return triangle ? std::array<double, 2>{1.0 / 3, 1.0 / 3} : std::array<double, 2>{0.5, 0.5};
}

// The parent's basis in terms of child c's: phi^P_k(x) = offset[k] + sum_j scale[k][j] phi^C_j(x) for
// every x in the child (both sides are affine in x). A child's moments m^C with weight W therefore add
// offset[k] W + sum_j scale[k][j] m^C_j to its parent's moment k. Depends only on the parent's cell and c.
struct ChildBasisMap {
  BasisValues offset{};
  std::array<BasisValues, kBasis> scale{};
};
ChildBasisMap child_basis_map(Cell parent, int c);

}  // namespace hmcrad
