// Subdivision criteria: when a current node is due for a test, and whether its previews differ from it
// (paper sections 3 and 4; docs/criteria.md derives the thresholds and the false-split bounds).
#include "hmcrad/refine.hpp"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <sstream>
#include <utility>

#include "hmcrad/errors.hpp"
#include "hmcrad/polynomial_fit.hpp"

namespace hmcrad {

namespace {

// The curvature test (curvature_differs): the grandparent's cubic judges the node, a second
// difference beyond kCurvatureK k of its standard deviations and kCurvatureBias of the light.
constexpr int kCurvatureLevels = 2;
constexpr double kCurvatureK = 1.0;
constexpr double kCurvatureBias = 0.004;

// Settings built in code (not read from a file) get the same checks as those read from one.
void check_setting(std::string_view name, const SettingValue& value) {
  const Setting& def = *find_setting(name);
  if (const std::string why = def.check(value); !why.empty()) throw InputError(std::string(name) + ": " + why);
}

}  // namespace

std::vector<Stage> paper_stages() {
  return {{300, 0.33}, {600, 0.22}, {1200, 0.16}, {2400, 0.11}, {4800, 0.06}};
}

std::vector<Stage> single_stage() { return {{4800, 0.06}}; }

std::vector<Stage> chebyshev_stages(double confidence, const std::vector<std::uint64_t>& hits) {
  check_setting("confidence", confidence);
  std::vector<Stage> stages;
  for (std::uint64_t n : hits) {
    if (n == 0) throw InputError("stage hit counts must be positive");
    // sigma of a child's relative share |X/p - 1| for p = 1/4 is sqrt((1-p)/(p n)) = sqrt(3/n).
    stages.push_back({n, std::sqrt(3.0 / double(n)) / std::sqrt(confidence)});
  }
  return stages;
}

void RefineReport::merge(const RefineReport& o) {
  tests += o.tests;
  splits += o.splits;
  refused_depth += o.refused_depth;
  refused_nodes += o.refused_nodes;
}

// ---- parsing ----------------------------------------------------------------------------------

namespace {

constexpr const char* kAccepted =
    "count, multichannel, variance, each optionally with +multistage (e.g. multichannel+multistage), "
    "or multistage alone (= count+multistage); variance also with +linear (linear elements) or +curvature "
    "(the curvature test)";

constexpr std::pair<const char*, Measure> kMeasures[] = {
    {"count", Measure::count}, {"multichannel", Measure::multichannel}, {"variance", Measure::variance}};

[[noreturn]] void bad_method(const std::string& method, const std::string& why) {
  throw InputError("subdivision method '" + method + "': " + why + "; accepted: " + kAccepted);
}

// Step stages: a leaf whose light steps inside it, dimly lit (a lamp's outline on the ceiling: 100-600
// hits at depth 7 on scene1 and scene2 at 10^7 photons), reaches the table's first stage late or never.
// Its previews already differ at a fraction of those hits: a black preview beside lit ones stands
// sqrt(n) standard deviations from the rest, 8.7 at 75 hits; the ceiling's, behind the lamp's edge,
// get ~10% of the hits and stood 4.8-6.4 at 140. So the previews are tested at these hits too, at 1.5 k,
// where a uniformly lit node's contrast (a child with at most 5 of 75 hits) has a chance ~2e-4 a test
// (docs/criteria.md, "Steps inside a leaf").
constexpr std::uint64_t kStepHits[] = {75, 150};
constexpr double kStepK = 1.5;  // times k

void add_step_stages(Criterion& criterion) {
  std::vector<Stage> stages;
  for (std::uint64_t n : kStepHits)
    if (n < criterion.stages.front().hits)  // the share threshold these k make, as a count table would
      stages.push_back({n, std::sqrt(3.0 / double(n)) * kStepK * criterion.k});
  criterion.step_stages = stages.size();
  criterion.step_k = kStepK * criterion.k;
  criterion.stages.insert(criterion.stages.begin(), stages.begin(), stages.end());
}

}  // namespace

Criterion parse_criterion(const std::string& method, const RunSettings& settings) {
  bool multistage = false;
  bool have_measure = false;
  bool curvature = false;
  Criterion criterion;
  std::stringstream parts(method);
  std::string part;
  // getline drops a trailing empty part, so check for it (and for no part at all) here.
  if (method.empty() || method.back() == '+') bad_method(method, "empty part");
  while (std::getline(parts, part, '+')) {
    if (part == "multistage") {
      if (multistage) bad_method(method, "multistage named twice");
      multistage = true;
      continue;
    }
    if (part == "linear") {
      if (criterion.linear) bad_method(method, "linear named twice");
      criterion.linear = true;
      continue;
    }
    if (part == "curvature") {
      if (curvature) bad_method(method, "curvature named twice");
      curvature = true;
      continue;
    }
    const auto known = std::find_if(std::begin(kMeasures), std::end(kMeasures),
                                    [&](const auto& entry) { return part == entry.first; });
    if (known == std::end(kMeasures)) bad_method(method, "unknown part '" + part + "'");
    if (have_measure) bad_method(method, "more than one measure");
    criterion.measure = known->second;
    have_measure = true;
  }

  if (criterion.linear && criterion.measure != Measure::variance)
    bad_method(method, "+linear needs the variance measure (variance+linear, variance+multistage+linear)");
  if (curvature && criterion.measure != Measure::variance)
    bad_method(method, "+curvature needs the variance measure (variance+curvature, variance+multistage+curvature)");
  if (curvature && criterion.linear)
    bad_method(method, "+curvature does not combine with +linear (linear elements test previews against their own fit)");
  const std::vector<Stage> table = settings.stages.empty() ? paper_stages() : settings.stages;
  check_setting("stages", table);
  // Without multistage only the table's last (most demanding) stage is used: Tobler et al.'s rule.
  criterion.stages = multistage ? table : std::vector<Stage>{table.back()};
  if (criterion.measure == Measure::variance) check_setting("confidence", settings.confidence);
  criterion.k = 1.0 / std::sqrt(settings.confidence);
  // Stricter than the test inside the node: four edges and three channels are compared at each stage,
  // and neighbours of unequal size carry unequal curvature bias at their shared edge (docs/criteria.md,
  // "Edges between leaves": measured, k gave scene2 20% more leaves for no gain).
  if (criterion.measure == Measure::variance && !criterion.linear) criterion.neighbour_k = std::sqrt(2.0) * criterion.k;
  if (multistage && criterion.measure == Measure::variance && !criterion.linear) add_step_stages(criterion);
  // Opt-in: on scene1 and scene2 it adds 55-70% leaves for no measurable gain (docs/criteria.md, "Curvature").
  if (curvature) {
    criterion.curvature_k = kCurvatureK * criterion.k;
    criterion.curvature_bias = kCurvatureBias;
  }
  criterion.retest = settings.retest_after_last_stage;
  return criterion;
}

// ---- the tests --------------------------------------------------------------------------------

namespace {

// A preview child covers a quarter of its parent: the share it should get where nothing changes.
constexpr double kChildShare = 0.25;

bool count_differs(const NodeStatistics& st, NodeId id, NodeId first, double threshold) {
  const std::uint64_t since = st.hits[id] - st.preview_base[id];  // == the children's hits, summed
  if (since == 0) return false;
  for (int c = 0; c < 4; ++c) {
    const double share = double(st.hits[first + c]) / double(since);
    if (std::abs(share / kChildShare - 1.0) > threshold) return true;
  }
  return false;
}

// The same test per channel on received weight. The node's own weight includes what it received
// before the previews existed, so the children's sum is the reference.
bool multichannel_differs(const NodeStatistics& st, NodeId first, double threshold) {
  for (int ch = 0; ch < kChannels; ++ch) {
    double total = 0;
    for (int c = 0; c < 4; ++c) total += st.weight[first + c][ch];
    if (!(total > 0.0)) continue;  // nothing seen in this channel: no evidence either way
    for (int c = 0; c < 4; ++c) {
      const double share = st.weight[first + c][ch] / total;
      if (std::abs(share / kChildShare - 1.0) > threshold) return true;
    }
  }
  return false;
}

// D_i = 4 W_i - sum_j W_j is zero in expectation where the node is uniform; its variance is estimated
// from the children's sums of squares, treating them as independent over the N photons traced since
// they were created (docs/criteria.md: this slightly underestimates Var D_i, by the chance that a
// photon lands in the node).
bool variance_differs(const Forest& forest, const NodeStatistics& st, NodeId first, double k,
                      std::uint64_t photon_now) {
  const std::uint64_t start = forest.start_photon(first);
  if (photon_now <= start) return false;
  const double photons = double(photon_now - start);
  for (int ch = 0; ch < kChannels; ++ch) {
    double w[4], v[4], total = 0, total_v = 0;
    for (int c = 0; c < 4; ++c) {
      w[c] = st.weight[first + c][ch];
      v[c] = std::max(0.0, st.weight_sq[first + c][ch] - w[c] * w[c] / photons);
      total += w[c];
      total_v += v[c];
    }
    for (int c = 0; c < 4; ++c) {
      const double d = 4.0 * w[c] - total;
      const double var_d = 8.0 * v[c] + total_v;  // 9 V_i + sum_{j != i} V_j
      if (std::abs(d) > k * std::sqrt(var_d)) return true;
    }
  }
  return false;
}

// ---- linear elements --------------------------------------------------------------------------
//
// A statistic R = sum_j (a_j W_j + sum_l b_jl m_jl) of the four previews' weights W_j and moments m_jl
// (each in the preview's own basis) is a sum over hits of w g(x), g = a_j + sum_l b_jl phi_l on preview j.
// Treating hits as independent and spread evenly over each preview (as variance_differs does),
// Var R ~ sum_j V_j <g^2>_j, and by the basis' orthogonality <g^2>_j = a_j^2 + sum_l b_jl^2 <phi_l^2>.
struct PreviewStatistic {
  double a[4] = {};
  double b[4][kBasis] = {};
  double value(const double* w, const double (*m)[kBasis]) const {
    double r = 0;
    for (int j = 0; j < 4; ++j) r += a[j] * w[j] + b[j][0] * m[j][0] + b[j][1] * m[j][1];
    return r;
  }
  double variance(const double* v, const BasisValues& norm) const {
    double r = 0;
    for (int j = 0; j < 4; ++j) r += v[j] * (a[j] * a[j] + b[j][0] * b[j][0] * norm[0] + b[j][1] * b[j][1] * norm[1]);
    return r;
  }
};

// The residuals of the previews from the node's linear fit, the fit made from the previews' own sums
// (M_k = sum_j offset_jk W_j + scale_jkl m_jl, child_basis_map): each preview's weight (4 statistics,
// which catch a twist or a kink) and each preview's two moments (8, which catch curvature: a quadratic
// leaves the quarters' weights on the fit's line but tilts the quarters' own slopes against it).
// Under the fit, preview i receives W/4 + (1/4) sum_k M_k o_ik / <phi_k^2> (o_ik = phi_k at its centroid)
// and moment m_il = (1/4) sum_k M_k scale_ikl <phi_l^2> / <phi_k^2>.
std::vector<PreviewStatistic> linear_residuals(Cell cell) {
  const bool triangle = cell != Cell::square;
  const BasisValues norm = basis_norm(triangle);
  ChildBasisMap map[4];
  for (int j = 0; j < 4; ++j) map[j] = child_basis_map(cell, j);
  // M_k as a statistic.
  PreviewStatistic moment[kBasis];
  for (int k = 0; k < kBasis; ++k)
    for (int j = 0; j < 4; ++j) {
      moment[k].a[j] = map[j].offset[k];
      for (int l = 0; l < kBasis; ++l) moment[k].b[j][l] = map[j].scale[k][l];
    }
  const auto add = [](PreviewStatistic& r, const PreviewStatistic& x, double k) {
    for (int j = 0; j < 4; ++j) {
      r.a[j] += k * x.a[j];
      for (int l = 0; l < kBasis; ++l) r.b[j][l] += k * x.b[j][l];
    }
  };
  std::vector<PreviewStatistic> out;
  for (int i = 0; i < 4; ++i) {
    PreviewStatistic r;
    for (int j = 0; j < 4; ++j) r.a[j] = (i == j ? 1.0 : 0.0) - 0.25;
    for (int k = 0; k < kBasis; ++k) add(r, moment[k], -0.25 * map[i].offset[k] / norm[k]);
    out.push_back(r);
    for (int l = 0; l < kBasis; ++l) {
      PreviewStatistic q;
      q.b[i][l] = 1;
      for (int k = 0; k < kBasis; ++k) add(q, moment[k], -0.25 * map[i].scale[k][l] * norm[l] / norm[k]);
      out.push_back(q);
    }
  }
  return out;
}

const std::vector<PreviewStatistic>& residuals_of(Cell cell) {
  static const std::vector<PreviewStatistic> table[3] = {linear_residuals(Cell::square), linear_residuals(Cell::triangle),
                                                         linear_residuals(Cell::triangle_flipped)};
  return table[int(cell)];
}

// Split when the predicted gain exceeds the noise it costs (the rule raise_order uses, one level up).
// D = the previews' own linear fits minus the node's; integral D^2 = (4 K^2 / A) sum_i (R_i^2 + sum_l
// r_il^2 / <phi_l^2>) over the 12 residuals, whose noise is E_noise = the same sum of their variances:
// the noise the previews' 12 coefficients add over the node's 3. Unbiased, integral D^2 - E_noise
// estimates the squared error the node's fit leaves (the bias a split removes), so splitting pays when
// integral D^2 - E_noise > E_noise. Summed over channels; `k` is not used.
bool linear_differs(const Forest& forest, const NodeStatistics& st, NodeId id, NodeId first,
                    std::uint64_t photon_now) {
  const std::uint64_t start = forest.start_photon(first);
  if (photon_now <= start) return false;
  const double photons = double(photon_now - start);
  const BasisValues norm = basis_norm(forest.cell(id) != Cell::square);
  const std::vector<PreviewStatistic>& residuals = residuals_of(forest.cell(id));
  double energy = 0, noise = 0;
  for (int ch = 0; ch < kChannels; ++ch) {
    double w[4], v[4], m[4][kBasis];
    for (int c = 0; c < 4; ++c) {
      w[c] = st.weight[first + c][ch];
      v[c] = std::max(0.0, st.weight_sq[first + c][ch] - w[c] * w[c] / photons);
      m[c][0] = st.moment1[first + c][ch];
      m[c][1] = st.moment2[first + c][ch];
    }
    // residuals_of lists, per preview, its weight residual then its two moment residuals.
    for (std::size_t r = 0; r < residuals.size(); ++r) {
      const double scale = r % 3 == 0 ? 1.0 : 1.0 / norm[r % 3 - 1];
      const double x = residuals[r].value(w, m);
      energy += scale * x * x;
      noise += scale * residuals[r].variance(v, norm);
    }
  }
  return energy > 2 * noise && energy > 0;
}

// ---- the curvature test ----------------------------------------------------------------------
//
// The display interpolates linearly between leaf centres a leaf's size h apart, so where the light
// curves it is biased midway by about h^2 E'' / 8 = (E(c - h/2) + E(c + h/2) - 2 E(c)) / 2 along each
// axis. At a smooth peak (under a lamp) the gradient is zero and the previews, whose quarters differ by
// that curvature alone (well under their noise at any stage), show nothing; the node's grandparent
// (4 h wide, ~16 times the hits) sees it. Its cubic from the subtree (polynomial_fit.hpp) gives the
// second difference and its variance: split where it is beyond k_c of its standard deviations and
// its bias is more than kCurvatureBias of the light there (docs/criteria.md, "Curvature").
bool curvature_differs(const Forest& forest, const NodeStatistics& st, NodeId id, double k, double min_bias,
                       std::uint64_t photon_now) {
  const Node n = forest.node(id);
  if (n.is_triangle() || n.depth < kCurvatureLevels) return false;
  NodeId a = id;
  for (int i = 0; i < kCurvatureLevels; ++i) a = forest.parent(a);
  // Patch area 1: the test compares ratios only.
  const PolynomialFit fit = fit_polynomial(forest, st, a, 1.0, photon_now, 1.0, kLevelFitDegree, kLevelFitDegree);
  if (!fit.usable) return false;
  double s, t, s1, t1;
  n.patch_point(0.5, 0.5, s, t);
  n.patch_point(1.0, 1.0, s1, t1);
  const double hs = s1 - s, ht = t1 - t;  // half the node's size
  const Rgb centre = fit.value(s, t);
  const PolynomialFit::WeightedPoint along[2][3] = {{{s - hs, t, 0.5}, {s + hs, t, 0.5}, {s, t, -1}},
                                                    {{s, t - ht, 0.5}, {s, t + ht, 0.5}, {s, t, -1}}};
  for (const auto& points : along) {
    Rgb bias, variance;
    fit.combination(points, 3, bias, variance);
    for (int ch = 0; ch < kChannels; ++ch)
      if (centre[ch] > 0 && std::abs(bias[ch]) > min_bias * centre[ch] &&
          std::abs(bias[ch]) > k * std::sqrt(variance[ch]))
        return true;
  }
  return false;
}

// ---- the neighbour test -----------------------------------------------------------------------
//
// A sharp edge that lies on or near the boundary between two leaves shows in neither leaf's previews
// (each side is smooth inside), yet the display interpolates between the two leaves' centres across
// it. It shows as a jump between the two leaves' own linear fits where they meet: docs/criteria.md,
// "Edges between leaves".

// A node's own linear fit (its W and moments since its start) at a patch point, per channel, in weight
// per photon and unit of patch-area fraction, with its variance K^2 sum w^2 (1 + sum_k phi_k^2 /
// <phi_k^2>) (the display's, without removing W^2 / N, which only lowers it).
struct BoundaryFit {
  double value[kChannels] = {}, variance[kChannels] = {};
  double scale = 0;       // K = 1 / (photons since the node's start x its area fraction)
  double spread = 0;      // sum_k phi_k^2 / <phi_k^2> at the point
  double hit_weight = 0;  // sum w^2 / sum w over the channels: what a hit typically carries
  std::uint64_t hits = 0;
};

BoundaryFit boundary_fit(const Forest& forest, const NodeStatistics& st, NodeId id, double s, double t,
                         std::uint64_t photon_now) {
  BoundaryFit out;
  const Node n = forest.node(id);
  if (photon_now <= n.start_photon) return out;
  out.scale = 1.0 / (double(photon_now - n.start_photon) * n.area_fraction());
  double a, b;
  n.local(s, t, a, b);
  const bool triangle = n.is_triangle();
  const BasisValues phi = linear_basis(triangle, a, b), norm = basis_norm(triangle);
  out.spread = phi[0] * phi[0] / norm[0] + phi[1] * phi[1] / norm[1];
  double weight = 0, weight_sq = 0;
  for (int ch = 0; ch < kChannels; ++ch) {
    const double w = st.weight[id][ch], w2 = st.weight_sq[id][ch];
    const double m[kBasis] = {st.moment1[id][ch], st.moment2[id][ch]};
    out.value[ch] = out.scale * (w + phi[0] * m[0] / norm[0] + phi[1] * m[1] / norm[1]);
    out.variance[ch] = out.scale * out.scale * w2 * (1 + out.spread);
    weight += w, weight_sq += w2;
  }
  out.hit_weight = weight > 0 ? weight_sq / weight : 0;
  out.hits = st.hits[id];
  return out;
}

// Below this many hits a node's own sum of squares is too rough to judge by (the display's few-hits
// rule, "The multi-level estimator"): its variance is taken as that of the hits it would have if the
// other side's fit were the light there, so a dark neighbour of a lit node is a difference.
constexpr std::uint64_t kFewHits = 16;

// The midpoints of a cell's edges, and points just outside them, in the cell's own coordinates.
struct EdgeProbe {
  double mid[2], out[2];
};
constexpr double kOutside = 1e-3;
constexpr EdgeProbe kSquareEdges[4] = {{{0, 0.5}, {-kOutside, 0.5}},
                                       {{1, 0.5}, {1 + kOutside, 0.5}},
                                       {{0.5, 0}, {0.5, -kOutside}},
                                       {{0.5, 1}, {0.5, 1 + kOutside}}};
constexpr EdgeProbe kTriangleEdges[3] = {{{0.5, 0}, {0.5, -kOutside}},
                                         {{0, 0.5}, {-kOutside, 0.5}},
                                         {{0.5, 0.5}, {0.5 + kOutside, 0.5 + kOutside}}};

// The current node across each edge of `id` (on the same patch): does its own fit at the edge's
// midpoint differ from id's by more than k standard deviations of the difference, in any channel?
bool neighbour_differs(const Forest& forest, const NodeStatistics& st, NodeId id, double k,
                       std::uint64_t photon_now) {
  if (st.hits[id] < kFewHits) return false;
  const Node n = forest.node(id);
  const Node patch = forest.node(forest.root(n.patch));
  const bool triangle = n.is_triangle();
  const EdgeProbe* edges = triangle ? kTriangleEdges : kSquareEdges;
  const int count = triangle ? 3 : 4;
  for (int e = 0; e < count; ++e) {
    double s, t, s_out, t_out;
    n.patch_point(edges[e].mid[0], edges[e].mid[1], s, t);
    n.patch_point(edges[e].out[0], edges[e].out[1], s_out, t_out);
    if (!patch.contains(s_out, t_out)) continue;  // the patch's own boundary
    // The leaf across the edge, or where it is finer its ancestor of the node's own size: every node
    // keeps counting the hits in its area, so that cell's fit holds as many hits as the node's, where
    // a small leaf's fit, extrapolated to the big one's edge midpoint, would be too noisy to tell.
    NodeId other = forest.locate(n.patch, s_out, t_out);
    if (forest.role(other) == Role::preview) other = forest.parent(other);
    while (forest.depth(other) > n.depth) other = forest.parent(other);
    if (other == id) continue;
    const BoundaryFit own = boundary_fit(forest, st, id, s, t, photon_now);
    const BoundaryFit nb = boundary_fit(forest, st, other, s, t, photon_now);
    if (!(nb.scale > 0)) continue;
    for (int ch = 0; ch < kChannels; ++ch) {
      double v_nb = nb.variance[ch];
      if (nb.hits < kFewHits)
        v_nb = std::max(v_nb, nb.scale * own.hit_weight * std::max(own.value[ch], 0.0) * (1 + nb.spread));
      if (std::abs(own.value[ch] - nb.value[ch]) > k * std::sqrt(own.variance[ch] + v_nb)) return true;
    }
  }
  return false;
}

}  // namespace

bool has_linear_elements(const std::string& method) {
  std::stringstream parts(method);
  std::string part;
  while (std::getline(parts, part, '+'))
    if (part == "linear") return true;
  return false;
}

bool raise_order(const Forest& forest, const NodeStatistics& st, NodeId id, double photons) {
  if (!(photons > 0)) return false;
  const BasisValues norm = basis_norm(forest.cell(id) != Cell::square);
  double gain = 0;
  for (int ch = 0; ch < kChannels; ++ch) {
    // Var m_k ~ sum w^2 <phi_k^2> (the moments' own means are second order): unlike W's variance, no
    // W^2 / N term to remove, which would understate the noise where a node receives a large share.
    const double v = st.weight_sq[id][ch];
    const double m[kBasis] = {st.moment1[id][ch], st.moment2[id][ch]};
    for (int k = 0; k < kBasis; ++k) gain += m[k] * m[k] / norm[k] - 2 * v;
  }
  return gain > 0;
}

namespace {

// Which stage (if any) a node is due at. Returns the stage index to test, or -1, and the value of
// next_stage to store after the test. Within the table the highest stage reached is tested, so an
// epoch that crosses several stages makes one test. Beyond the table next_stage = size + m - 1 records
// that the last stage was tested at m times its hits; with retest the node is due again at (m+1) times.
struct Due {
  int stage = -1;
  std::uint32_t next = 0;
};

Due due_stage(const NodeStatistics& st, NodeId id, const std::vector<Stage>& stages, bool retest) {
  const auto size = static_cast<std::uint32_t>(stages.size());
  const std::uint64_t since = st.hits[id] - st.preview_base[id];
  const std::uint32_t next_stage = st.next_stage[id];
  const std::uint64_t last_hits = stages.back().hits;
  const auto after_last = [&](std::uint64_t multiple) {
    return size + static_cast<std::uint32_t>(multiple) - 1;
  };
  Due due;
  if (next_stage < size) {
    for (std::uint32_t j = next_stage; j < size; ++j)
      if (stages[j].hits <= since) due.stage = int(j);
    if (due.stage < 0) return due;
    due.next = due.stage + 1 < int(size) ? std::uint32_t(due.stage + 1) : after_last(since / last_hits);
    return due;
  }
  if (!retest) return due;
  const std::uint64_t multiple_due = std::uint64_t(next_stage - size) + 2;
  if (since < multiple_due * last_hits) return due;
  due.stage = int(size) - 1;
  due.next = after_last(since / last_hits);
  return due;
}

}  // namespace

bool differs(const Forest& forest, const NodeStatistics& statistics, NodeId id, const Criterion& criterion,
             const Stage& stage, std::uint64_t photon_now) {
  if (!forest.has_children(id) || forest.role(id) != Role::current) return false;
  const NodeId first = forest.first_child(id);
  switch (criterion.measure) {
    case Measure::count:
      return count_differs(statistics, id, first, stage.threshold);
    case Measure::multichannel:
      return multichannel_differs(statistics, first, stage.threshold);
    case Measure::variance:
      if (criterion.linear) return linear_differs(forest, statistics, id, first, photon_now);
      return variance_differs(forest, statistics, first, criterion.k, photon_now) ||
             (criterion.neighbour_k > 0 && neighbour_differs(forest, statistics, id, criterion.neighbour_k, photon_now)) ||
             (criterion.curvature_k > 0 &&
              curvature_differs(forest, statistics, id, criterion.curvature_k, criterion.curvature_bias, photon_now));
  }
  return false;
}

std::vector<NodeId> touched_current(const Forest& forest, const std::vector<NodeId>& touched) {
  std::vector<NodeId> out;
  out.reserve(touched.size());
  // A current node's previews are four consecutive ids, so in the ascending list its repeats are
  // mostly adjacent: dropping those first leaves the sort about a quarter of the ids.
  for (NodeId id : touched) {
    NodeId c = kNoNode;
    if (forest.role(id) == Role::current) c = id;
    else if (const NodeId p = forest.parent(id); p != kNoNode && forest.role(p) == Role::current) c = p;
    if (c != kNoNode && (out.empty() || out.back() != c)) out.push_back(c);
  }
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
  return out;
}

std::vector<NodeId> decide_splits(const Forest& forest, NodeStatistics& statistics, const Criterion& criterion,
                                  std::uint64_t photon_now, std::uint64_t max_nodes, RefineReport& report) {
  std::vector<NodeId> all(forest.size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<NodeId>(i);
  return decide_splits(forest, statistics, criterion, photon_now, max_nodes, report, all);
}

std::vector<NodeId> decide_splits(const Forest& forest, NodeStatistics& statistics, const Criterion& criterion,
                                  std::uint64_t photon_now, std::uint64_t max_nodes, RefineReport& report,
                                  const std::vector<NodeId>& candidates) {
  std::vector<NodeId> out;
  if (criterion.stages.empty()) return out;
  std::uint64_t pending = 0;  // nodes the splits chosen so far will create
  for (NodeId id : candidates) {
    if (forest.role(id) != Role::current) continue;
    const Due due = due_stage(statistics, id, criterion.stages, criterion.retest);
    if (due.stage < 0) continue;
    statistics.next_stage[id] = due.next;
    // At the depth limit there are no previews to test against: count the stage as refused.
    if (!forest.has_children(id)) {
      ++report.refused_depth;
      continue;
    }
    ++report.tests;
    const bool step = std::size_t(due.stage) < criterion.step_stages;
    if (step ? !variance_differs(forest, statistics, forest.first_child(id), criterion.step_k, photon_now)
             : !differs(forest, statistics, id, criterion, criterion.stages[std::size_t(due.stage)], photon_now))
      continue;
    const std::uint64_t cost = forest.split_cost(id);
    if (forest.size() + pending + cost > max_nodes) {
      ++report.refused_nodes;
      continue;
    }
    pending += cost;
    ++report.splits;
    out.push_back(id);
  }
  return out;
}

std::vector<int> start_depths(const std::vector<double>& patch_areas, int min_depth) {
  double largest = 0;
  for (double a : patch_areas) largest = std::max(largest, a);
  std::vector<int> out;
  out.reserve(patch_areas.size());
  for (double a : patch_areas) {
    // Cells of area a / 4^d against largest / 4^min_depth: d = min_depth - log4(largest / a), rounded.
    const double levels = a > 0 && largest > 0 ? std::log(largest / a) / std::log(4.0) : 0.0;
    out.push_back(std::clamp(static_cast<int>(std::lround(min_depth - levels)), 0, std::max(0, min_depth)));
  }
  return out;
}

}  // namespace hmcrad
