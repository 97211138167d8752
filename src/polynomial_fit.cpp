#include "hmcrad/polynomial_fit.hpp"

#include <cmath>
#include <vector>

#include "hmcrad/basis.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/statistics.hpp"

namespace hmcrad {

std::array<int, 2> fit_term(int i) {
  // Degree by degree: 1; u, v; u^2, uv, v^2; u^3, u^2 v, u v^2, v^3.
  int degree = 0;
  while (fit_terms(degree) <= i) ++degree;
  const int k = i - (degree > 0 ? fit_terms(degree - 1) : 0);
  return {degree - k, k};
}

namespace {

// The monomials' values and derivatives in the fit's own (u, v).
void monomials(const PolynomialFit& f, double s, double t, double* phi, double* du = nullptr,
               double* dv = nullptr) {
  const double u = 2 * (s - f.s0) / f.size - 1, v = 2 * (t - f.t0) / f.size - 1;
  for (int i = 0; i < f.terms; ++i) {
    const auto [p, r] = fit_term(i);
    phi[i] = std::pow(u, p) * std::pow(v, r);
    if (du) du[i] = p > 0 ? p * std::pow(u, p - 1) * std::pow(v, r) : 0;
    if (dv) dv[i] = r > 0 ? r * std::pow(u, p) * std::pow(v, r - 1) : 0;
  }
}

// Means over [x0, x1] of x^p (p = 0..kMaxFitDegree) and of x^p times the cell's centred linear basis
// function over its <phi^2> (12 (x - c) / h for phi = a - 1/2, a = (x - x0) / h): the 1-D factors of
// the functionals a square cell's residual measures.
struct Axis {
  double mean[kMaxFitDegree + 1], moment[kMaxFitDegree + 1];
};
Axis axis(double x0, double x1) {
  Axis a;
  const double h = x1 - x0, c = 0.5 * (x0 + x1);
  double m[kMaxFitDegree + 2];
  for (int p = 0; p <= kMaxFitDegree + 1; ++p) m[p] = (std::pow(x1, p + 1) - std::pow(x0, p + 1)) / ((p + 1) * h);
  for (int p = 0; p <= kMaxFitDegree; ++p) {
    a.mean[p] = m[p];
    a.moment[p] = 12 * (m[p + 1] - c * m[p]) / h;
  }
  return a;
}

// Cholesky inverse of the symmetric n x n matrix g in place; false if a pivot falls below 1e-12 of
// the largest diagonal entry (the residuals do not determine the polynomial).
bool invert_spd(double* g, int n) {
  double largest = 0;
  for (int i = 0; i < n; ++i) largest = std::max(largest, g[i * n + i]);
  std::vector<double> l(std::size_t(n) * n, 0.0);
  for (int j = 0; j < n; ++j) {
    double d = g[j * n + j];
    for (int k = 0; k < j; ++k) d -= l[j * n + k] * l[j * n + k];
    if (!(d > 1e-12 * largest)) return false;
    l[j * n + j] = std::sqrt(d);
    for (int i = j + 1; i < n; ++i) {
      double x = g[i * n + j];
      for (int k = 0; k < j; ++k) x -= l[i * n + k] * l[j * n + k];
      l[i * n + j] = x / l[j * n + j];
    }
  }
  // inverse = L^-T L^-1, column by column of L^-1.
  std::vector<double> li(std::size_t(n) * n, 0.0);
  for (int c = 0; c < n; ++c) {
    for (int i = c; i < n; ++i) {
      double x = i == c ? 1.0 : 0.0;
      for (int k = c; k < i; ++k) x -= l[i * n + k] * li[k * n + c];
      li[i * n + c] = x / l[i * n + i];
    }
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      double x = 0;
      for (int k = std::max(i, j); k < n; ++k) x += li[k * n + i] * li[k * n + j];
      g[i * n + j] = x;
    }
  return true;
}

}  // namespace

Rgb PolynomialFit::value(double s, double t) const {
  double phi[kMaxFitTerms];
  monomials(*this, s, t, phi);
  Rgb out;
  for (int i = 0; i < terms; ++i) out += coef[i] * phi[i];
  return out;
}

Rgb PolynomialFit::variance(double s, double t) const {
  double phi[kMaxFitTerms];
  monomials(*this, s, t, phi);
  double q = 0;
  for (int i = 0; i < terms; ++i)
    for (int j = 0; j < terms; ++j) q += phi[i] * cov[i * terms + j] * phi[j];
  return rho * q;
}

void PolynomialFit::gradient(double s, double t, Rgb& ds, Rgb& dt) const {
  double phi[kMaxFitTerms], du[kMaxFitTerms], dv[kMaxFitTerms];
  monomials(*this, s, t, phi, du, dv);
  ds = dt = Rgb{};
  for (int i = 0; i < terms; ++i) ds += coef[i] * (2 * du[i] / size), dt += coef[i] * (2 * dv[i] / size);
}

// Each residual (node d, photons n over its cell, area fraction a of the patch) gives y_0 = K W (the
// cell's mean irradiance) and y_k = K m_k / <phi_k^2> (its linear coefficients), K = watts_per_weight /
// (n a patch_area). With a w^2 density rho per photon and unit area fraction, Var y_0 = (wpw / area)^2
// rho / (n a) and Var y_k = 12 Var y_0: the fit's weights are n a and n a / 12, and its covariance is
// (wpw / area)^2 rho G^-1, G the weighted Gram matrix. Residuals of the same photons over disjoint cells,
// and of disjoint photon ranges, are independent (up to the multinomial's small negative correlation).
PolynomialFit fit_polynomial(const Forest& forest, const NodeStatistics& statistics, NodeId id,
                             const Scene& scene, std::uint64_t photons, double watts_per_weight, int degree) {
  PolynomialFit fit;
  const Node node = forest.node(id);
  fit.degree = degree;
  fit.terms = fit_terms(degree);
  fit.s0 = node.s0(), fit.t0 = node.t0(), fit.size = node.size();
  const int n = fit.terms;
  if (node.is_triangle() || photons <= node.start_photon || statistics.hits[id] < kMinFitHits * std::uint64_t(n))
    return fit;
  const double area = scene.patches[node.patch].shape.area();
  double g[kMaxFitTerms * kMaxFitTerms] = {};
  Rgb b[kMaxFitTerms];
  int functionals = 0;
  std::vector<NodeId> stack{id};
  while (!stack.empty()) {
    const NodeId d = stack.back();
    stack.pop_back();
    const Node dn = forest.node(d);
    Rgb w = statistics.weight[d], m[kBasis] = {statistics.moment1[d], statistics.moment2[d]};
    std::uint64_t end = photons;
    if (dn.has_children()) {
      for (int c = 0; c < 4; ++c) {
        const NodeId child = dn.first_child + c;
        stack.push_back(child);
        end = std::min(end, forest.start_photon(child));
        const ChildBasisMap map = child_basis_map(dn.cell, c);
        const Rgb cw = statistics.weight[child], cm[kBasis] = {statistics.moment1[child], statistics.moment2[child]};
        w = w - cw;
        for (int k = 0; k < kBasis; ++k) m[k] = m[k] - (cw * map.offset[k] + cm[0] * map.scale[k][0] + cm[1] * map.scale[k][1]);
      }
    }
    if (end <= dn.start_photon) continue;  // no photons of its own: its children hold them all
    const double span = double(end - dn.start_photon), a = dn.area_fraction();
    const double k = watts_per_weight / (span * a * area);
    const double ds0 = 2 * (dn.s0() - fit.s0) / fit.size - 1, dt0 = 2 * (dn.t0() - fit.t0) / fit.size - 1;
    const double h = 2 * dn.size() / fit.size;
    const Axis au = axis(ds0, ds0 + h), av = axis(dt0, dt0 + h);
    // Functional 0: the mean; 1, 2: the coefficients of phi1 = a - 1/2 (along u), phi2 = b - 1/2 (along v).
    for (int f = 0; f < 3; ++f) {
      double row[kMaxFitTerms];
      for (int i = 0; i < n; ++i) {
        const auto [p, r] = fit_term(i);
        row[i] = (f == 1 ? au.moment[p] : au.mean[p]) * (f == 2 ? av.moment[r] : av.mean[r]);
      }
      const Rgb y = f == 0 ? w * k : m[f - 1] * (k * 12);
      const double weight = span * a / (f == 0 ? 1.0 : 12.0);
      for (int i = 0; i < n; ++i) {
        b[i] += y * (weight * row[i]);
        for (int j = 0; j < n; ++j) g[i * n + j] += weight * row[i] * row[j];
      }
      ++functionals;
    }
  }
  if (functionals < 2 * n || !invert_spd(g, n)) return fit;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) fit.cov[i * n + j] = g[i * n + j];
    Rgb c;
    for (int j = 0; j < n; ++j) c += b[j] * g[i * n + j];
    fit.coef[i] = c;
  }
  const double n_photons = double(photons - node.start_photon);
  const double to_irradiance = watts_per_weight / area;
  fit.rho = statistics.weight_sq[id] * (to_irradiance * to_irradiance / (n_photons * node.area_fraction()));
  fit.usable = true;
  return fit;
}

}  // namespace hmcrad
