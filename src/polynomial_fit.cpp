#include "hmcrad/polynomial_fit.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "hmcrad/basis.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/statistics.hpp"

namespace hmcrad {

std::array<int, 2> fit_term(int i) {
  int degree = 0;
  while (fit_terms(degree) <= i) ++degree;
  const int k = i - (degree > 0 ? fit_terms(degree - 1) : 0);
  return {degree - k, k};
}

namespace {

// P_0..P_degree at x (Bonnet's recurrence; degree >= 1), and their derivatives if asked.
void legendre(double x, int degree, double* p, double* dp = nullptr) {
  p[0] = 1, p[1] = x;
  for (int k = 1; k < degree; ++k) p[k + 1] = ((2 * k + 1) * x * p[k] - k * p[k - 1]) / (k + 1);
  if (!dp) return;
  dp[0] = 0, dp[1] = 1;
  for (int k = 1; k < degree; ++k) dp[k + 1] = dp[k - 1] + (2 * k + 1) * p[k];
}

// The basis functions' values and derivatives in the fit's own (u, v).
void basis(const PolynomialFit& f, double s, double t, double* phi, double* du = nullptr, double* dv = nullptr) {
  const double u = 2 * (s - f.s0) / f.size - 1, v = 2 * (t - f.t0) / f.size - 1;
  double pu[kMaxFitDegree + 1], pv[kMaxFitDegree + 1], dpu[kMaxFitDegree + 1], dpv[kMaxFitDegree + 1];
  legendre(u, f.degree, pu, du ? dpu : nullptr), legendre(v, f.degree, pv, dv ? dpv : nullptr);
  for (int i = 0; i < f.terms; ++i) {
    const auto [p, r] = fit_term(i);
    phi[i] = pu[p] * pv[r];
    if (du) du[i] = dpu[p] * pv[r];
    if (dv) dv[i] = pu[p] * dpv[r];
  }
}

// Means over [x0, x1] of P_k (k = 0..degree) and of P_k times the cell's centred linear basis function
// over its <phi^2> (12 (x - c) / h for phi = a - 1/2, a = (x - x0) / h): the 1-D factors of the
// functionals a square cell's residual measures. Gauss-Legendre with (degree + 3) / 2 points is exact
// to degree + 1 (P_k times x - c), and has none of the cancellation that differences of antiderivatives
// have on a small cell.
struct Axis {
  double mean[kMaxFitDegree + 1] = {}, moment[kMaxFitDegree + 1] = {};
};
struct GaussLegendre {
  int n;
  double x[6], w[6];
};
constexpr GaussLegendre kGauss[4] = {
    {3, {-0.7745966692414834, 0.0, 0.7745966692414834}, {0.5555555555555556, 0.8888888888888888, 0.5555555555555556}},
    {4,
     {-0.8611363115940526, -0.3399810435848563, 0.3399810435848563, 0.8611363115940526},
     {0.3478548451374538, 0.6521451548625461, 0.6521451548625461, 0.3478548451374538}},
    {5,
     {-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831, 0.9061798459386640},
     {0.2369268850561891, 0.4786286704993665, 0.5688888888888889, 0.4786286704993665, 0.2369268850561891}},
    {6,
     {-0.9324695142031521, -0.6612093864662645, -0.2386191860831969, 0.2386191860831969, 0.6612093864662645,
      0.9324695142031521},
     {0.1713244923791704, 0.3607615730481386, 0.4679139345726910, 0.4679139345726910, 0.3607615730481386,
      0.1713244923791704}},
};
static_assert(kMaxFitDegree <= 9, "kGauss's largest rule (6 points) is exact to degree 11 = 9 + 2");
Axis axis(double x0, double x1, int degree) {
  const GaussLegendre& rule = kGauss[std::clamp((degree + 3) / 2, 3, 6) - 3];
  Axis a;
  const double h = x1 - x0, c = 0.5 * (x0 + x1);
  for (int q = 0; q < rule.n; ++q) {
    double p[kMaxFitDegree + 1];
    legendre(c + 0.5 * h * rule.x[q], degree, p);
    for (int k = 0; k <= degree; ++k) {
      a.mean[k] += 0.5 * rule.w[q] * p[k];
      a.moment[k] += 3 * rule.w[q] * rule.x[q] * p[k];  // 12 x (w / 2) x (xi / 2)
    }
  }
  return a;
}

// Cholesky factor L (row-major n x n, lower) of the symmetric g; returns how many leading pivots pass
// (each above 1e-12 of g's largest diagonal entry): the leading m x m block of L factors the leading
// block of g, so every fit of fewer terms shares it.
int cholesky(const double* g, int n, double* l) {
  double largest = 0;
  for (int i = 0; i < n; ++i) largest = std::max(largest, g[i * n + i]);
  for (int j = 0; j < n; ++j) {
    double d = g[j * n + j];
    for (int k = 0; k < j; ++k) d -= l[j * n + k] * l[j * n + k];
    if (!(d > 1e-12 * largest)) return j;
    l[j * n + j] = std::sqrt(d);
    for (int i = j + 1; i < n; ++i) {
      double x = g[i * n + j];
      for (int k = 0; k < j; ++k) x -= l[i * n + k] * l[j * n + k];
      l[i * n + j] = x / l[j * n + j];
    }
  }
  return n;
}

// The residual functionals of node id's subtree, in id's basis: the weighted Gram matrix g (n x n, full),
// right-hand side b of n terms and weighted sum of squares yy; returns how many functionals there are.
int accumulate(const Forest& forest, const NodeStatistics& statistics, NodeId id, double area,
               std::uint64_t photons, double watts_per_weight, const PolynomialFit& fit, int degree, double* g,
               Rgb* b, Rgb& yy) {
  const int n = fit_terms(degree);
  int functionals = 0;
  std::array<std::array<int, 2>, kMaxFitTerms> term;
  for (int i = 0; i < n; ++i) term[i] = fit_term(i);
  // (node, depth below id), kept between fits: a fit per node, each walking its subtree to kFitDepth.
  thread_local std::vector<std::pair<NodeId, int>> stack;
  stack.assign(1, {id, 0});
  while (!stack.empty()) {
    const auto [d, below] = stack.back();
    stack.pop_back();
    const Node dn = forest.node(d);
    Rgb w = statistics.weight[d], m[kBasis] = {statistics.moment1[d], statistics.moment2[d]};
    std::uint64_t end = photons;
    if (dn.has_children() && below < kFitDepth) {
      for (int c = 0; c < 4; ++c) {
        const NodeId child = dn.first_child + c;
        stack.emplace_back(child, below + 1);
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
    const Axis au = axis(ds0, ds0 + h, degree), av = axis(dt0, dt0 + h, degree);
    // Functional 0: the mean; 1, 2: the coefficients of phi1 = a - 1/2 (along u), phi2 = b - 1/2 (along v).
    for (int f = 0; f < 3; ++f) {
      double row[kMaxFitTerms];
      for (int i = 0; i < n; ++i)
        row[i] = (f == 1 ? au.moment[term[i][0]] : au.mean[term[i][0]]) *
                 (f == 2 ? av.moment[term[i][1]] : av.mean[term[i][1]]);
      const Rgb y = f == 0 ? w * k : m[f - 1] * (k * 12);
      const double weight = span * a / (f == 0 ? 1.0 : 12.0);
      yy += y * y * weight;
      for (int i = 0; i < n; ++i) {
        const double wr = weight * row[i];
        b[i] += y * wr;
        for (int j = i; j < n; ++j) g[i * n + j] += wr * row[j];  // the upper triangle; mirrored below
      }
      ++functionals;
    }
  }
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < i; ++j) g[i * n + j] = g[j * n + i];
  return functionals;
}

// The degree in [lo, hi] of least C_p risk: with z = L^-1 b (whitened: each z_i has variance rho under
// the fit's own weights), the fit of m leading terms has sum_{i<m} z_i^2 as its squared length, and
// -sum_{i<m} z_i^2 / rho + kDegreePenalty m estimates its risk up to a constant, summed over the
// channels with light. A degree above lo is a candidate only where it fits: its residual chi^2,
// (yy - sum_{i<m} z_i^2) / rho, at most kMaxRaisedChi2 times its degrees of freedom.
int choose_degree(const double* l, int n, const Rgb* b, const Rgb& yy, int functionals, const Rgb& rho, int lo,
                  int hi) {
  Rgb z[kMaxFitTerms];
  for (int i = 0; i < n; ++i) {
    Rgb x = b[i];
    for (int k = 0; k < i; ++k) x = x - z[k] * l[i * n + k];
    z[i] = x * (1.0 / l[i * n + i]);
  }
  int best = lo;
  double best_risk = 0, length = 0;
  Rgb sq;
  for (int d = lo; d <= hi; ++d) {
    for (int i = d > lo ? fit_terms(d - 1) : 0; i < fit_terms(d); ++i) {
      sq += z[i] * z[i];
      for (int ch = 0; ch < kChannels; ++ch)
        if (rho[ch] > 0) length += z[i][ch] * z[i][ch] / rho[ch] - kDegreePenalty;
    }
    double chi2 = 0, dof = 0;
    for (int ch = 0; ch < kChannels; ++ch)
      if (rho[ch] > 0) chi2 += (yy[ch] - sq[ch]) / rho[ch], dof += functionals - fit_terms(d);
    if (d > lo && !(chi2 <= kMaxRaisedChi2 * dof)) continue;
    if (d == lo || -length < best_risk) best = d, best_risk = -length;
  }
  return best;
}

}  // namespace

Rgb PolynomialFit::value(double s, double t) const {
  Rgb v, var;
  estimate(s, t, v, var);
  return v;
}

Rgb PolynomialFit::variance(double s, double t) const {
  Rgb v, var;
  estimate(s, t, v, var);
  return var;
}

namespace {

// coef . a and its variance rho |L^-1 a|^2, for a the basis at a point or a combination of points.
void apply(const PolynomialFit& f, const double* a, Rgb& value, Rgb& variance) {
  value = Rgb{};
  double q = 0;
  const double* row = f.inverse_factor.data();
  for (int i = 0; i < f.terms; ++i) {
    value += f.coef[i] * a[i];
    double x = 0;
    for (int k = 0; k <= i; ++k) x += row[k] * a[k];
    row += i + 1;
    q += x * x;
  }
  variance = f.rho * q;
}

}  // namespace

void PolynomialFit::estimate(double s, double t, Rgb& value, Rgb& variance) const {
  double phi[kMaxFitTerms];
  basis(*this, s, t, phi);
  apply(*this, phi, value, variance);
}

void PolynomialFit::combination(const WeightedPoint* points, int count, Rgb& value, Rgb& variance) const {
  double a[kMaxFitTerms] = {};
  for (int j = 0; j < count; ++j) {
    double phi[kMaxFitTerms];
    basis(*this, points[j].s, points[j].t, phi);
    for (int i = 0; i < terms; ++i) a[i] += points[j].weight * phi[i];
  }
  apply(*this, a, value, variance);
}

void PolynomialFit::gradient(double s, double t, Rgb& ds, Rgb& dt) const {
  double phi[kMaxFitTerms], du[kMaxFitTerms], dv[kMaxFitTerms];
  basis(*this, s, t, phi, du, dv);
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
                             const Scene& scene, std::uint64_t photons, double watts_per_weight, int min_degree,
                             int max_degree) {
  return fit_polynomial(forest, statistics, id, scene.patches[forest.node(id).patch].shape.area(), photons,
                        watts_per_weight, min_degree, max_degree);
}

PolynomialFit fit_polynomial(const Forest& forest, const NodeStatistics& statistics, NodeId id, double area,
                             std::uint64_t photons, double watts_per_weight, int min_degree, int max_degree) {
  PolynomialFit fit;
  const Node node = forest.node(id);
  fit.degree = min_degree;
  fit.terms = fit_terms(min_degree);
  fit.s0 = node.s0(), fit.t0 = node.t0(), fit.size = node.size();
  const std::uint64_t hits = statistics.hits[id];
  int top = std::min(max_degree, kMaxFitDegree);
  while (top > min_degree && hits < kMinRaisedFitHits * std::uint64_t(fit_terms(top))) --top;
  if (node.is_triangle() || photons <= node.start_photon || hits < kMinFitHits * std::uint64_t(fit.terms))
    return fit;
  const int n = fit_terms(top);
  // Only the n x n used: zeroing the whole of a degree-9 matrix for every cubic cost more than its fit.
  double g[kMaxFitTerms * kMaxFitTerms], l[kMaxFitTerms * kMaxFitTerms];
  std::fill(g, g + n * n, 0.0), std::fill(l, l + n * n, 0.0);
  Rgb b[kMaxFitTerms], yy;
  const int functionals = accumulate(forest, statistics, id, area, photons, watts_per_weight, fit, top, g, b, yy);
  const int pivots = cholesky(g, n, l);
  while (top >= min_degree && (fit_terms(top) > pivots || functionals < 2 * fit_terms(top))) --top;
  if (top < min_degree) return fit;
  const double n_photons = double(photons - node.start_photon);
  const double to_irradiance = watts_per_weight / area;
  fit.rho = statistics.weight_sq[id] * (to_irradiance * to_irradiance / (n_photons * node.area_fraction()));
  fit.degree = choose_degree(l, n, b, yy, functionals, fit.rho, min_degree, top);
  const int m = fit.terms = fit_terms(fit.degree);
  // L_m^-1 (the leading block of L's inverse), column by column; coef = G_m^-1 b = L_m^-T (L_m^-1 b).
  double li[kMaxFitTerms * kMaxFitTerms];
  std::fill(li, li + m * m, 0.0);
  for (int c = 0; c < m; ++c)
    for (int i = c; i < m; ++i) {
      double x = i == c ? 1.0 : 0.0;
      for (int k = c; k < i; ++k) x -= l[i * n + k] * li[k * m + c];
      li[i * m + c] = x / l[i * n + i];
    }
  fit.inverse_factor.resize(std::size_t(m) * (m + 1) / 2);
  for (int i = 0, at = 0; i < m; ++i)
    for (int k = 0; k <= i; ++k) fit.inverse_factor[at++] = li[i * m + k];
  Rgb z[kMaxFitTerms];
  for (int i = 0; i < m; ++i) {
    Rgb x;
    for (int k = 0; k <= i; ++k) x += b[k] * li[i * m + k];
    z[i] = x;
  }
  fit.coef.assign(m, Rgb{});
  for (int i = 0; i < m; ++i) {
    Rgb c;
    for (int k = i; k < m; ++k) c += z[k] * li[k * m + i];
    fit.coef[i] = c;
  }
  fit.usable = true;
  return fit;
}

}  // namespace hmcrad
