#pragma once
// A node's irradiance as a polynomial of degree <= 3 over its cell, fitted to the moments its subtree
// holds (docs/criteria.md, "Higher-order fits from the subtree"). No new tallies: every node d of the
// subtree holds W, m1 and m2 (statistics.hpp) of the photons that hit it since its start; minus what its
// children hold (mapped into d's basis, child_basis_map) that is the photons of [start_d, start of the
// children) over d's cell: three linear functionals of the irradiance over d, from photons no other
// node's residual counts. A weighted least-squares fit of a polynomial to all of them is unbiased
// wherever the irradiance is such a polynomial, and uses every photon the node's area received.
//
// Square cells only: a triangle node gets no fit (usable false) and the caller keeps its linear one.
#include <array>
#include <cstdint>

#include "hmcrad/quadtree.hpp"
#include "hmcrad/vec3.hpp"

namespace hmcrad {

struct Scene;
struct NodeStatistics;

inline constexpr int kMaxFitDegree = 3;
inline constexpr int kMaxFitTerms = (kMaxFitDegree + 1) * (kMaxFitDegree + 2) / 2;  // 10

// E(s, t) = sum_i coef[i] u^p_i v^r_i, (u, v) the node's cell mapped to [-1, 1]^2, monomials p + r <=
// degree in the order fit_terms lists them. The value's variance at a point is rho x phi^T cov phi: the
// weights assume each residual's variance is proportional to its photons x area (the node's own w^2
// density, rho, pooled over its cell), so the fit is a fixed linear combination of the tallies.
struct PolynomialFit {
  int degree = -1;
  int terms = 0;
  bool usable = false;
  std::array<Rgb, kMaxFitTerms> coef{};
  std::array<double, kMaxFitTerms * kMaxFitTerms> cov{};
  Rgb rho;
  double s0 = 0, t0 = 0, size = 1;

  Rgb value(double s, double t) const;
  Rgb variance(double s, double t) const;
  // dE/ds and dE/dt at (s, t), per unit patch s, t.
  void gradient(double s, double t, Rgb& ds, Rgb& dt) const;
};

// The exponents (p, r) of term i, for i < terms of `degree`.
std::array<int, 2> fit_term(int i);
constexpr int fit_terms(int degree) { return (degree + 1) * (degree + 2) / 2; }

// The fit of `degree` for node `id` from its subtree's residual moments at `photons` photons. usable is
// false for a triangle cell, a node with fewer than kMinFitHits x terms hits, or when the residuals do not
// determine the polynomial (fewer than two functionals a term, or a Gram matrix too near singular).
inline constexpr std::uint64_t kMinFitHits = 8;
PolynomialFit fit_polynomial(const Forest& forest, const NodeStatistics& statistics, NodeId id,
                             const Scene& scene, std::uint64_t photons, double watts_per_weight, int degree);

}  // namespace hmcrad
