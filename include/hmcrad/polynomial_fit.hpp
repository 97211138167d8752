#pragma once
// A node's irradiance as a polynomial over its cell, fitted to the moments its subtree holds
// (docs/criteria.md, "Higher-order fits from the subtree"). No new tallies: every node d of the subtree
// holds W, m1 and m2 (statistics.hpp) of the photons that hit it since its start; minus what its
// children hold (mapped into d's basis, child_basis_map) that is the photons of [start_d, start of the
// children) over d's cell: three linear functionals of the irradiance over d, from photons no other
// node's residual counts. A weighted least-squares fit of a polynomial to all of them is unbiased
// wherever the irradiance is such a polynomial, and uses every photon the node's area received.
//
// The degree is fixed, or chosen per node within a range by Mallows' C_p (an unbiased estimate of the
// fit's risk from its known variances): each block of terms of the next degree is kept where the
// squared length it adds to the fit, in the fit's own standard deviations, exceeds kDegreePenalty a
// term.
//
// Square cells only: a triangle node gets no fit (usable false) and the caller keeps its linear one.
#include <array>
#include <cstdint>
#include <vector>

#include "hmcrad/quadtree.hpp"
#include "hmcrad/vec3.hpp"

namespace hmcrad {

struct Scene;
struct NodeStatistics;

constexpr int fit_terms(int degree) { return (degree + 1) * (degree + 2) / 2; }
inline constexpr int kMaxFitDegree = 9;
inline constexpr int kMaxFitTerms = fit_terms(kMaxFitDegree);  // 55

// E(s, t) = sum_i coef[i] P_p_i(u) P_r_i(v), (u, v) the node's cell mapped to [-1, 1]^2, P_k the
// Legendre polynomials (orthogonal over the cell, so the Gram matrices stay well conditioned at degree
// 7), p + r <= degree in the order fit_term lists them. The value's variance at a point is
// rho x |L^-1 phi|^2 (G = L L^T the weighted Gram matrix, so G^-1 = L^-T L^-1): the weights assume each
// residual's variance is proportional to its photons x area (the node's own w^2 density, rho, pooled over
// its cell), so the fit is a fixed linear combination of the tallies once its degree is chosen.
struct PolynomialFit {
  int degree = -1;
  int terms = 0;
  bool usable = false;
  std::vector<Rgb> coef;                  // terms
  std::vector<double> inverse_factor;     // L^-1, lower triangular, row by row: terms (terms + 1) / 2
  Rgb rho;
  double s0 = 0, t0 = 0, size = 1;

  Rgb value(double s, double t) const;
  Rgb variance(double s, double t) const;
  // Both at once (one evaluation of the basis).
  void estimate(double s, double t, Rgb& value, Rgb& variance) const;
  // A linear combination sum_j weight_j E(s_j, t_j) and its variance (a second difference, say).
  struct WeightedPoint {
    double s, t, weight;
  };
  void combination(const WeightedPoint* points, int count, Rgb& value, Rgb& variance) const;
  // dE/ds and dE/dt at (s, t), per unit patch s, t.
  void gradient(double s, double t, Rgb& ds, Rgb& dt) const;
};

// The degrees (p, r) of term i: degree by degree, 1; u, v; u^2, uv, v^2; ...
std::array<int, 2> fit_term(int i);

// C_p's price of a term, in the fit's variances: a block of terms of the next degree is kept where the
// fit's squared length grows by more than this a term (2 is Mallows' unbiased risk; 4 and 8 measured no
// better: docs/criteria.md).
inline constexpr double kDegreePenalty = 2.0;
// A degree above the lowest is a candidate only where it fits the residuals to within their noise: its
// chi^2 (the weighted residual sum of squares over rho) at most this times its degrees of freedom (the
// functionals less the terms). Smooth light's fits measure 0.97-1.09; a node holding a caustic's or a
// shadow's edge misfits at every degree, and there a raised degree only bends towards the edge.
inline constexpr double kMaxRaisedChi2 = 1.1;

// The fit for node `id` from its subtree's residual moments at `photons` photons, of the degree in
// [min_degree, max_degree] that C_p prefers (fixed where they are equal). usable is false for a triangle
// cell, a node with fewer than kMinFitHits x terms hits at min_degree, or when the residuals do not
// determine the polynomial of min_degree (fewer than two functionals a term, or a Gram matrix too near
// singular); a higher degree is a candidate only where the same holds for it, the node has
// kMinRaisedFitHits hits a term, and its residual chi^2 is within kMaxRaisedChi2.
inline constexpr std::uint64_t kMinFitHits = 8;
// How deep below the node its subtree's residuals are taken: a node kFitDepth below contributes its own
// tallies (all its photons since its start: three functionals of its cell, unbiased as any residual)
// in place of its subtree's, so a fit costs at most ~4^kFitDepth functionals whatever the subtree's
// size. Cells 1/16 of the node's side resolve a degree-9 polynomial (768 functionals for 55 terms); what finer cells add is noise
// weighting, not information about the polynomial (docs/criteria.md gives the measurements).
inline constexpr int kFitDepth = 4;
// A degree above min_degree is a candidate only where the node has this many hits a term (a fit's noise
// ~sqrt(terms / hits) is then below 1.4%): smaller nodes' raised fits near scene1's caustic passed
// Lepski's test while bending towards its edge (3000 measured worse there), and the fits' cost (a
// node's subtree walk at terms^2 a functional) stays on the few nodes with most hits
// (docs/criteria.md, "Higher-order fits from the subtree").
inline constexpr std::uint64_t kMinRaisedFitHits = 5000;
// The degrees of the levels' fits the display uses (solution.hpp; the curvature test, refine.cpp, takes
// the first): each node's C_p choice between kLevelFitDegree (a cubic: measured against 2 and the linear
// fits alone) and kLevelFitMaxDegree where its hits allow (docs/criteria.md, "Higher-order fits from the
// subtree").
inline constexpr int kLevelFitDegree = 3;
inline constexpr int kLevelFitMaxDegree = 9;
PolynomialFit fit_polynomial(const Forest& forest, const NodeStatistics& statistics, NodeId id,
                             const Scene& scene, std::uint64_t photons, double watts_per_weight, int min_degree,
                             int max_degree);
// The same with the patch's area given (it only scales the fit: 1 where only ratios matter).
PolynomialFit fit_polynomial(const Forest& forest, const NodeStatistics& statistics, NodeId id, double area,
                             std::uint64_t photons, double watts_per_weight, int min_degree, int max_degree);
inline PolynomialFit fit_polynomial(const Forest& forest, const NodeStatistics& statistics, NodeId id,
                                    const Scene& scene, std::uint64_t photons, double watts_per_weight, int degree) {
  return fit_polynomial(forest, statistics, id, scene, photons, watts_per_weight, degree, degree);
}

}  // namespace hmcrad
