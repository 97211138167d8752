// Linear moment tallies and the linear elements built on them (basis.hpp, statistics.hpp, solution.hpp,
// the +linear rules in refine.cpp): the tallied moments are the exact sums every ancestor's basis gives,
// the per-leaf fit is unbiased, the display reproduces a linear field, the raise-order and split rules
// tell a slope and a curvature from noise.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "forest_fixture.hpp"
#include "hmcrad/basis.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/polynomial_fit.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/solution.hpp"
#include "hmcrad/tally.hpp"
#include "hmcrad/triangulate.hpp"
#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

using fixtures::Tree;

Forest random_forest(std::uint32_t seed, int max_depth, int splits) {
  Forest f = Forest::adaptive({Cell::square, Cell::triangle}, max_depth, {0, 0});
  std::mt19937 rng(seed);
  for (int k = 0; k < splits; ++k) {
    std::vector<NodeId> splittable;
    for (NodeId id : f.current_nodes())
      if (f.has_children(id)) splittable.push_back(id);
    if (splittable.empty()) break;
    f.split(splittable[rng() % splittable.size()], 0);
  }
  return f;
}

// A point on patch 0 (square) or 1 (triangle), uniform in area.
void random_point(int patch, std::mt19937_64& rng, double& s, double& t) {
  std::uniform_real_distribution<double> u(0, 1);
  s = u(rng), t = u(rng);
  if (patch == 1 && s + t > 1) s = 1 - s, t = 1 - t;
}

// The tracer's inline rounding must give llround's integer for every value a moment can take, or
// tallies would differ from those of earlier builds: ties of both signs, their neighbours one ulp
// away, integers, and random values across the moments' range |x| <= 2^32.
TEST(FixedPoint, RoundHalfAwayEqualsLlround) {
  std::vector<double> ys = {0.0, -0.0, 0.5, -0.5, 1.5, -1.5, 2.5, -2.5, 0x1p32, -0x1p32, 0x1p51 + 0.5};
  for (double k = -1000; k <= 1000; k += 1) {
    for (double y : {k + 0.5, k - 0.5, k})
      for (double z : {y, std::nextafter(y, 1e300), std::nextafter(y, -1e300)}) ys.push_back(z);
  }
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0x1p32, 0x1p32);
  for (int i = 0; i < 1000000; ++i) ys.push_back(u(rng) * (i % 2 ? 1.0 : 0x1p-20));
  for (double y : ys) ASSERT_EQ(round_half_away(y), std::llround(y)) << std::hexfloat << y;
}

// The tracer's vector commit (tally_hit_avx2, used where the CPU has AVX2) must add the integers
// tally_hit adds, field for field, or results would depend on the CPU: weights and basis values whose
// scaled products are ties of both signs (w 2^32 = k + 1/2, phi = +-1, +-1/2), their neighbours one
// ulp away, 0, 1, and random hits; each hit into a fresh row and all into one running row (the
// signed fields wrap as two's complement).
TEST(FixedPoint, VectorTallyHitEqualsScalar) {
  if (!tally_hit_vector_available()) GTEST_SKIP() << "this CPU has no AVX2: tally_hit_avx2 is never used here";
  std::vector<double> ws = {0.0, 1.0, 0x1p-32, 0.5, 0.25, std::nextafter(1.0, 0.0)};
  for (double k = 0; k < 2000; k += 1) {
    const double tie = (k + 0.5) * 0x1p-32;
    for (double w : {tie, std::nextafter(tie, 1.0), std::nextafter(tie, 0.0), k * 0x1p-32}) ws.push_back(w);
  }
  std::vector<double> phis = {0.0, 1.0, -1.0, 0.5, -0.5, 0.25, -0.75, std::nextafter(1.0, 0.0), std::nextafter(-1.0, 0.0)};
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1), v(-1, 1);
  std::vector<std::pair<Hit, BasisValues>> hits;
  for (std::size_t i = 0; i < ws.size(); ++i) {
    const double phi0 = phis[i % phis.size()], phi1 = phis[(i / phis.size()) % phis.size()];
    hits.push_back({Hit{0, 0, 0, Rgb(ws[i], ws[(i + 1) % ws.size()], ws[(i + 7) % ws.size()])}, {phi0, phi1}});
  }
  for (int i = 0; i < 200000; ++i) {
    const double scale = i % 3 ? 1.0 : 0x1p-20;
    hits.push_back({Hit{0, 0, 0, Rgb(u(rng), u(rng) * scale, u(rng))}, {v(rng), v(rng) * scale}});
  }
  std::uint64_t sum_scalar[TallyFields::kCount] = {}, sum_vector[TallyFields::kCount] = {};
  for (const auto& [hit, basis] : hits) {
    std::uint64_t scalar[TallyFields::kCount] = {}, vector[TallyFields::kCount] = {};
    tally_hit(hit, basis, scalar);
    tally_hit_avx2(hit, basis, vector);
    for (int f = 0; f < TallyFields::kCount; ++f)
      ASSERT_EQ(vector[f], scalar[f]) << "field " << f << std::hexfloat << " w " << hit.weight[0] << " "
                                      << hit.weight[1] << " " << hit.weight[2] << " phi " << basis[0] << " " << basis[1];
    tally_hit(hit, basis, sum_scalar);
    tally_hit_avx2(hit, basis, sum_vector);
  }
  for (int f = 0; f < TallyFields::kCount; ++f) EXPECT_EQ(sum_vector[f], sum_scalar[f]) << "field " << f;
}

TEST(Basis, ChildMapsReproduceTheParentBasis) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  for (Cell cell : {Cell::square, Cell::triangle, Cell::triangle_flipped}) {
    const Node parent{.depth = 3, .cell = cell, .ix = 2, .iy = 5};
    const bool triangle = cell != Cell::square;
    for (int c = 0; c < 4; ++c) {
      const ChildCell cc = child_cell(cell, parent.ix, parent.iy, c);
      const Node child{.depth = 4, .cell = cc.cell, .ix = cc.ix, .iy = cc.iy};
      const ChildBasisMap map = child_basis_map(cell, c);
      for (int k = 0; k < 50; ++k) {
        double a = u(rng), b = u(rng), s, t, pa, pb;
        if (triangle && a + b > 1) a = 1 - a, b = 1 - b;
        child.patch_point(a, b, s, t);
        parent.local(s, t, pa, pb);
        const BasisValues pc = linear_basis(triangle, a, b), pp = linear_basis(triangle, pa, pb);
        for (int i = 0; i < kBasis; ++i)
          EXPECT_NEAR(pp[i], map.offset[i] + map.scale[i][0] * pc[0] + map.scale[i][1] * pc[1], 1e-14);
      }
    }
  }
}

TEST(Basis, IsOrthogonalWithTheStatedNorms) {
  // Midpoint sums over a fine grid of the cell: <phi_k> = 0, <phi1 phi2> = 0, <phi_k^2> = basis_norm.
  for (bool triangle : {false, true}) {
    const int m = 400;
    double n = 0, sum[2] = {}, cross = 0, sq[2] = {};
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        const double a = (i + 0.5) / m, b = (j + 0.5) / m;
        if (triangle && a + b > 1) continue;
        const BasisValues p = linear_basis(triangle, a, b);
        n += 1, sum[0] += p[0], sum[1] += p[1], cross += p[0] * p[1], sq[0] += p[0] * p[0], sq[1] += p[1] * p[1];
      }
    const BasisValues norm = basis_norm(triangle);
    EXPECT_NEAR(sum[0] / n, 0, 2e-3);
    EXPECT_NEAR(sum[1] / n, 0, 2e-3);
    EXPECT_NEAR(cross / n, 0, 2e-3);
    EXPECT_NEAR(sq[0] / n, norm[0], 2e-3);
    EXPECT_NEAR(sq[1] / n, norm[1], 2e-3);
  }
}

// Hits tallied at their deepest node by TallySink (the descent's own coordinates, fixed point) and
// added up the tree by NodeStatistics (child_basis_map) give every node the sums of w phi_k of its own
// basis at Node::local, computed here directly for each ancestor of each hit.
TEST(Moments, EveryAncestorHoldsTheDirectSumsOfItsBasis) {
  const Forest f = random_forest(3, 7, 150);
  EpochTally tally;
  tally.reset(f.size());
  TallySink sink(f, tally);
  std::vector<Rgb> direct1(f.size()), direct2(f.size());
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 20000; ++k) {
    const int patch = k % 2;
    double s, t;
    random_point(patch, rng, s, t);
    const Hit hit{patch, s, t, Rgb(u(rng), 0.5, 1.0)};
    sink.record(hit);
    for (NodeId id = f.locate(patch, s, t); id != kNoNode; id = f.parent(id)) {
      const Node n = f.node(id);
      double a, b;
      n.local(s, t, a, b);
      const BasisValues p = linear_basis(n.is_triangle(), a, b);
      direct1[id] += hit.weight * p[0];
      direct2[id] += hit.weight * p[1];
    }
  }
  NodeStatistics st;
  st.resize(f.size());
  st.add(f, tally);
  st.check(f);

  for (NodeId id = 0; id < NodeId(f.size()); ++id)
    for (int c = 0; c < kChannels; ++c) {
      ASSERT_NEAR(st.moment1[id][c], direct1[id][c], 1e-5 * std::ldexp(1.0, f.depth(id))) << "node " << id;
      ASSERT_NEAR(st.moment2[id][c], direct2[id][c], 1e-5 * std::ldexp(1.0, f.depth(id))) << "node " << id;
    }
  // And the comparison can fail: the moments are not all zero.
  double largest = 0;
  for (const Rgb& m : st.moment1) largest = std::max(largest, std::abs(m[0]));
  EXPECT_GT(largest, 10.0);
}

// An epoch's tally added in one pass up the forest (each node's epoch sum completed before its
// parent's) gives what adding each row to every ancestor in turn gives: hits exactly, weights and
// moments to rounding (1e-12 of their size; the pass sums weights in fixed point, the walk in doubles).
// Three epochs, so that what one epoch leaves in the pass's scratch would show in the next.
TEST(Moments, OnePassAddAgreesWithAddingEachRowUpTheTree) {
  const Forest f = random_forest(8, 7, 200);
  NodeStatistics pass, walk;
  pass.resize(f.size());
  walk.resize(f.size());
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  for (int epoch = 0; epoch < 3; ++epoch) {
    EpochTally tally;
    tally.reset(f.size());
    TallySink sink(f, tally);
    for (int k = 0; k < 3000 + 4000 * epoch; ++k) {
      const int patch = int(rng() % 2);
      double s, t;
      random_point(patch, rng, s, t);
      if (epoch == 1) s *= 0.2;  // a corner only: most rows untouched
      sink.record(Hit{patch, s, t, Rgb(u(rng), 0.5, 1.0)});
    }
    pass.add(f, tally, tally.touched());
    const EpochTally& rows = tally;
    for (NodeId id : tally.touched()) {
      const std::uint64_t* r = rows.row(id);
      Rgb w, w2, m1, m2;
      for (int c = 0; c < kChannels; ++c) {
        w[c] = from_fixed(r[TallyFields::kWeight + c]);
        w2[c] = from_fixed(r[TallyFields::kWeightSq + c]);
        m1[c] = from_fixed_signed(r[TallyFields::kMoment1 + c]);
        m2[c] = from_fixed_signed(r[TallyFields::kMoment2 + c]);
      }
      walk.add(f, id, r[TallyFields::kHits], w, w2, m1, m2);
    }
  }
  ASSERT_EQ(pass.hits, walk.hits);
  EXPECT_GT(pass.hits[0], 1000u);
  for (NodeId id = 0; id < NodeId(f.size()); ++id)
    for (int c = 0; c < kChannels; ++c) {
      const double scale = 1e-12 * std::max(1.0, double(walk.hits[id]));
      ASSERT_NEAR(pass.weight[id][c], walk.weight[id][c], scale) << "node " << id;
      ASSERT_NEAR(pass.weight_sq[id][c], walk.weight_sq[id][c], scale) << "node " << id;
      ASSERT_NEAR(pass.moment1[id][c], walk.moment1[id][c], scale) << "node " << id;
      ASSERT_NEAR(pass.moment2[id][c], walk.moment2[id][c], scale) << "node " << id;
    }
}

// Tallies made by parts (threads, ranks) and merged are bit-identical to one tally: signed moments too.
TEST(Moments, MergedTalliesAreExact) {
  const Forest f = random_forest(4, 6, 80);
  EpochTally whole, part[3];
  whole.reset(f.size());
  for (auto& p : part) p.reset(f.size());
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0, 1);
  TallySink all(f, whole);
  for (int k = 0; k < 30000; ++k) {
    const int patch = k % 2;
    double s, t;
    random_point(patch, rng, s, t);
    const Hit hit{patch, s, t, Rgb(u(rng), u(rng), 1.0)};
    all.record(hit);
    TallySink one(f, part[rng() % 3]);
    one.record(hit);
  }
  part[0].merge(part[1]);
  part[0].merge(part[2]);
  EXPECT_EQ(part[0].data(), whole.data());
}

// ---- the fit --------------------------------------------------------------------------------------

// Photons landing on a unit floor with density q (1 + alpha (s - 1/2) + beta (t - 1/2) + gamma ((s - 1/2)^2 - 1/12)),
// weight 1 in every channel: irradiance (watts_per_weight = 1, area 1) E = q * that per photon.
struct Field {
  double alpha = 0, beta = 0, gamma = 0, q = 0.8;
  double density(double s, double t) const {
    return 1 + alpha * (s - 0.5) + beta * (t - 0.5) + gamma * ((s - 0.5) * (s - 0.5) - 1.0 / 12);
  }
  double peak() const { return 1 + 0.5 * (std::abs(alpha) + std::abs(beta)) + std::abs(gamma) / 6; }
};

void shoot(const Field& field, const Forest& f, EpochTally& tally, std::uint64_t photons, std::mt19937_64& rng) {
  TallySink sink(f, tally);
  std::uniform_real_distribution<double> u(0, 1);
  for (std::uint64_t k = 0; k < photons; ++k) {
    if (u(rng) >= field.q) continue;
    for (;;) {  // rejection sampling of the density
      const double s = u(rng), t = u(rng);
      if (u(rng) * field.peak() <= field.density(s, t)) {
        sink.record(Hit{0, s, t, Rgb(1, 1, 1)});
        break;
      }
    }
  }
}

Scene unit_floor() {
  Scene scene;
  scene.patches.push_back({"floor", fixtures::axis_rect(1, 0.0, 0, 1, 0, 1, +1), Rgb(0.5, 0.5, 0.5)});
  return scene;
}

// On a 4 x 4 grid, 400,000 photons (~20,000 hits a leaf): each leaf's fitted gradient against the
// field's (q alpha, q beta). z = (estimate - truth) / SE, SE = mean / (size sqrt(n <phi^2>)) (the
// standard error of c_k = m_k / (W <phi^2>) with Var m_k ~ n <phi^2>, scaled to patch units). For an
// unbiased fit the 32 z-scores have mean 0 +- 1/sqrt(32) and RMS 1: accept |mean| < 4/sqrt(32) and RMS
// in [0.62, 1.40] (chi-square with 32 degrees of freedom, 0.1% in each tail).
TEST(LinearFit, IsUnbiasedWithinItsStandardError) {
  const Scene scene = unit_floor();
  const Field field{.alpha = 0.8, .beta = -0.6};
  Tree tree(Forest::uniform(1, 2));
  EpochTally tally;
  tally.reset(tree.f.size());
  std::mt19937_64 rng(17);
  const std::uint64_t photons = 400000;
  shoot(field, tree.f, tally, photons, rng);
  tree.st.add(tree.f, tally);
  double sum = 0, sum_sq = 0;
  int count = 0;
  for (NodeId id : tree.f.current_nodes()) {
    const NodeFit fit = fit_node(tree.f, tree.st, id, scene, photons, 1.0, true);
    ASSERT_TRUE(fit.linear) << "a slope of 9 standard errors must raise the order";
    const double n = double(tree.st.hits[id]), size = tree.f.node(id).size();
    const double se = fit.mean[0] / (size * std::sqrt(n / 12.0));
    for (const double z : {(fit.ds[0] - field.q * field.alpha) / se, (fit.dt[0] - field.q * field.beta) / se}) {
      sum += z, sum_sq += z * z, ++count;
    }
  }
  EXPECT_LT(std::abs(sum / count), 4 / std::sqrt(double(count)));
  const double rms = std::sqrt(sum_sq / count);
  EXPECT_GT(rms, 0.62);
  EXPECT_LT(rms, 1.40);
}

// Where the field is flat, the slopes are noise: the order is raised where the two coefficients' z^2
// sum exceeds 4 (m^2 / <phi^2> > 2 V each, on average), P = exp(-2) = 13.5% for a chi-square with 2 degrees
// of freedom. Of 64 leaves accept at most 30% (3.8 standard deviations of a binomial(64, 0.135) above).
TEST(LinearFit, FlatLightStaysConstant) {
  const Scene scene = unit_floor();
  Tree tree(Forest::uniform(1, 3));
  EpochTally tally;
  tally.reset(tree.f.size());
  std::mt19937_64 rng(23);
  const std::uint64_t photons = 400000;
  shoot(Field{}, tree.f, tally, photons, rng);
  tree.st.add(tree.f, tally);
  int raised = 0;
  for (NodeId id : tree.f.current_nodes()) raised += fit_node(tree.f, tree.st, id, scene, photons, 1.0, true).linear;
  EXPECT_LE(raised, 64 * 30 / 100);
  // Without +linear no leaf is ever fitted.
  for (NodeId id : tree.f.current_nodes()) EXPECT_FALSE(fit_node(tree.f, tree.st, id, scene, photons, 1.0, false).linear);
}

// ---- the display ----------------------------------------------------------------------------------

// Leaves of mixed depth carrying the exact fit of a linear field: the continuous surface is that field
// everywhere, on square and on triangle patches (constant leaves give a different surface, so the
// comparison can fail).
TEST(LinearDisplay, ReproducesALinearField) {
  const Forest f = random_forest(8, 6, 120);
  const auto field = [](int ch, double s, double t) { return 2.0 + ch + 1.5 * s - 0.75 * t; };
  std::vector<Rgb> value(f.size()), ds(f.size()), dt(f.size());
  for (NodeId id : f.current_nodes()) {
    const Node n = f.node(id);
    const auto centre = basis_centre(n.is_triangle());
    double s, t;
    n.patch_point(centre[0], centre[1], s, t);
    for (int ch = 0; ch < kChannels; ++ch) value[id][ch] = field(ch, s, t), ds[id][ch] = 1.5, dt[id][ch] = -0.75;
  }
  std::mt19937_64 rng(4);
  for (int patch : {0, 1}) {
    const PatchTriangulation fitted(patch_leaves(f, patch, value, ds, dt));
    const PatchTriangulation constant(patch_leaves(f, patch, value));
    double worst_fitted = 0, worst_constant = 0;
    for (int k = 0; k < 5000; ++k) {
      double s, t;
      random_point(patch, rng, s, t);
      for (int ch = 0; ch < kChannels; ++ch) {
        worst_fitted = std::max(worst_fitted, std::abs(fitted.interpolate(s, t)[ch] - field(ch, s, t)));
        worst_constant = std::max(worst_constant, std::abs(constant.interpolate(s, t)[ch] - field(ch, s, t)));
      }
    }
    EXPECT_LT(worst_fitted, 1e-12) << "patch " << patch;
    EXPECT_GT(worst_constant, 1e-3) << "patch " << patch;
  }
}

// ---- the split rule -------------------------------------------------------------------------------

Criterion linear_criterion() {
  Criterion c;
  c.measure = Measure::variance;
  c.linear = true;
  c.stages = {{4800, 0.06}};
  c.k = 1 / std::sqrt(0.1);
  return c;
}

// The fraction of 40 seeds in which a node whose previews saw `photons` of `field` splits.
double split_rate(const Field& field, const Criterion& criterion, std::uint64_t photons, std::uint64_t seed) {
  int splits = 0;
  const int trials = 40;
  for (int trial = 0; trial < trials; ++trial) {
    Tree tree(Forest::adaptive(1, 4));
    EpochTally tally;
    tally.reset(tree.f.size());
    std::mt19937_64 rng(seed + std::uint64_t(trial));
    shoot(field, tree.f, tally, photons, rng);
    tree.st.add(tree.f, tally);
    splits += differs(tree.f, tree.st, tree.root(0), criterion, criterion.stages[0], photons);
  }
  return double(splits) / trials;
}

// A linear field is what the node's own fit models: splitting gains nothing. Under the null the
// statistic sum of 12 squared residuals (9 independent) over their variance is about chi-square(9),
// and 2 E = 18 is its 96.5% point, so a split in 3.5% of seeds; accept up to 20% of 40 (3.5 standard
// deviations above). The constant-element variance test splits nearly always on the same slope (the
// rule differs); a curvature the fit cannot follow splits it nearly always.
TEST(LinearSplit, FollowsCurvatureNotSlope) {
  const Field slope{.alpha = 1.2, .beta = 0.8}, curved{.alpha = 1.2, .gamma = 6};
  const std::uint64_t photons = 60000;
  EXPECT_LE(split_rate(slope, linear_criterion(), photons, 100), 0.20);
  Criterion constant = linear_criterion();
  constant.linear = false;
  EXPECT_GE(split_rate(slope, constant, photons, 100), 0.9);
  EXPECT_GE(split_rate(curved, linear_criterion(), photons, 200), 0.9);
}

TEST(LinearSplit, ParsedAsAModifierOfTheVarianceMeasure) {
  const RunSettings settings;
  EXPECT_TRUE(parse_criterion("variance+multistage+linear", settings).linear);
  EXPECT_FALSE(parse_criterion("variance+multistage", settings).linear);
  EXPECT_THROW(parse_criterion("count+linear", settings), InputError);
  EXPECT_THROW(parse_criterion("variance+linear+linear", settings), InputError);
  EXPECT_TRUE(has_linear_elements("variance+multistage+linear"));
  EXPECT_FALSE(has_linear_elements("variance+multistage"));
}

// ---- the multi-level estimator (choose_level) -----------------------------------------------------

// Photons on the unit floor with density proportional to d(s, t) <= peak: a hit with probability q
// per photon, so E(s, t) = q d(s, t) / mean(d) (watts_per_weight = 1, area 1).
template <class D>
void shoot_density(D d, double peak, const Forest& f, EpochTally& tally, std::uint64_t photons,
                   std::mt19937_64& rng, double q = 0.8) {
  TallySink sink(f, tally);
  std::uniform_real_distribution<double> u(0, 1);
  for (std::uint64_t k = 0; k < photons; ++k) {
    if (u(rng) >= q) continue;
    for (;;) {
      const double s = u(rng), t = u(rng);
      if (u(rng) * peak <= d(s, t)) {
        sink.record(Hit{0, s, t, Rgb(1, 1, 1)});
        break;
      }
    }
  }
}

struct Chosen {
  NodeId leaf;
  double s, t;
  int depth;
  LevelEstimate estimate;
};
template <class D>
std::vector<Chosen> choose_on_grid(D d, double peak, int depth, std::uint64_t photons, std::uint64_t seed,
                                   int degree = 1, int max_degree = -1) {
  const Scene scene = unit_floor();
  Tree tree(Forest::uniform(1, depth));
  EpochTally tally;
  tally.reset(tree.f.size());
  std::mt19937_64 rng(seed);
  shoot_density(d, peak, tree.f, tally, photons, rng);
  tree.st.add(tree.f, tally);
  const LevelFitTable fits = fit_levels(tree.f, tree.st, scene, photons, 1.0, degree, max_degree);
  const LevelFits levels{tree.f, tree.st, scene, photons, 1.0, &fits};
  std::vector<Chosen> out;
  for (NodeId id : tree.f.current_nodes()) {
    const Node n = tree.f.node(id);
    Chosen c{id, n.s0() + 0.5 * n.size(), n.t0() + 0.5 * n.size(), 0, {}};
    c.estimate = choose_level(levels, id, c.s, c.t, &c.depth);
    out.push_back(c);
  }
  return out;
}

// Flat light, 1024 leaves of ~780 hits: the chosen values are unbiased and as noisy as their stated
// variance says. Selection by agreement within 3 standard deviations (kLepskiKappa) stops at the root
// for nearly every leaf (a false alarm needs a 3-sigma difference: P ~ 0.3% per comparison, 5 a leaf):
// require 90%. The z-scores (value - E) / sqrt(v) of the chosen estimates: RMS in [0.5, 1.5] (they are
// nearly all the same root estimate, so one z: |z| < 1.5 is 87%; the bound allows for the few fine ones),
// mean error within 4 of the chosen estimates' mean standard deviation. The same for the levels' linear
// fits alone (degree 1) and for their cubic fits (kLevelFitDegree), whose stated variance comes from the
// pooled w^2 density (polynomial_fit.hpp): exact here, where every hit weighs 1.
TEST(LevelEstimator, FlatLightIsUnbiasedAndCoarse) {
  const auto flat = [](double, double) { return 1.0; };
  for (int degree : {1, kLevelFitDegree})
  for (std::uint64_t seed : {31, 32, 33}) {
    SCOPED_TRACE("degree " + std::to_string(degree));
    const std::vector<Chosen> chosen = choose_on_grid(flat, 1.0, 5, 1000000, seed, degree);
    double err = 0, sd = 0, z2 = 0;
    int coarse = 0;
    for (const Chosen& c : chosen) {
      const double e = c.estimate.value[0] - 0.8, v = c.estimate.variance[0];
      ASSERT_GT(v, 0);
      err += e, sd += std::sqrt(v), z2 += e * e / v;
      coarse += c.depth == 0;
    }
    const double n = double(chosen.size());
    EXPECT_GE(coarse, 0.9 * n) << "seed " << seed;
    EXPECT_LT(std::abs(err / n), 4 * sd / n) << "seed " << seed;
    EXPECT_LT(std::sqrt(z2 / n), 1.5) << "seed " << seed;
  }
}

// Smooth light: a lamp's falloff, d = 1 / (1 + r^2 / 0.5)^2 about the centre (1 to 1/4 at the corners,
// analytic, as open-floor's floor), on 1024 leaves at 4 x 10^6 photons (~3,100 hits a leaf, 1.8% noise).
// A cubic over the whole square is biased by more than its noise (the cubic levels' RMS error is ~0.87%
// on these seeds, nearly all bias, at z-score RMS ~2.2); with the degree chosen per node by C_p (up to
// kLevelFitMaxDegree) the root's or a quadrant's fit is unbiased within its noise, and most leaves take
// it. Per seed: the RMS relative error over the leaves is below 0.8 of the cubic levels' on the same
// tallies (measured 0.49-0.65 of it); the mean error is within 4 of the chosen estimates' mean standard
// deviation; and the z-scores' RMS is below 2. Nearly all leaves share a few fits, so that RMS is one
// draw of sqrt(chi^2 / k) with k ~ 10-50 (the fits' terms): its 99.9% point at k = 10 is 1.72, and the
// stated variance pools the w^2 density over the node, ~30% off at the light's centre and corners.
TEST(LevelEstimator, SmoothLightPoolsAtHighDegreeUnbiased) {
  const auto lamp = [](double s, double t) {
    const double r2 = (s - 0.5) * (s - 0.5) + (t - 0.5) * (t - 0.5);
    return 1 / ((1 + r2 / 0.5) * (1 + r2 / 0.5));
  };
  double mean = 0;  // of d over the square: a 400 x 400 midpoint sum (error ~1e-6)
  for (int i = 0; i < 400; ++i)
    for (int j = 0; j < 400; ++j) mean += lamp((i + 0.5) / 400, (j + 0.5) / 400) / (400.0 * 400.0);
  for (std::uint64_t seed : {61, 62, 63}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    double rms[2] = {};
    for (int high : {0, 1}) {
      const std::vector<Chosen> chosen =
          choose_on_grid(lamp, 1.0, 5, 4000000, seed, kLevelFitDegree, high ? kLevelFitMaxDegree : -1);
      double err = 0, sd = 0, z2 = 0;
      for (const Chosen& c : chosen) {
        const double truth = 0.8 * lamp(c.s, c.t) / mean;
        const double e = c.estimate.value[0] - truth, v = c.estimate.variance[0];
        ASSERT_GT(v, 0);
        err += e, sd += std::sqrt(v), z2 += e * e / v, rms[high] += e * e / (truth * truth);
      }
      const double n = double(chosen.size());
      rms[high] = std::sqrt(rms[high] / n);
      if (!high) continue;
      EXPECT_LT(std::abs(err / n), 4 * sd / n);
      EXPECT_LT(std::sqrt(z2 / n), 2.0);
    }
    EXPECT_LT(rms[1], 0.8 * rms[0]);
  }
}

// A linear ramp is reproduced by every level's linear fit, so the root (10^6 photons) is consistent
// with all the finer levels: at least 85% of the leaves take depth <= 1, and each chosen value is
// within 4.5 of its own standard deviations of the ramp (3 kappa-bounded steps plus noise: at most 1%
// of the 1024 leaves beyond).
TEST(LevelEstimator, LinearRampPicksCoarseLevels) {
  const auto ramp = [](double s, double t) { return 1 + 0.8 * (s - 0.5) - 0.6 * (t - 0.5); };
  const std::vector<Chosen> chosen = choose_on_grid(ramp, 1.7, 5, 1000000, 41);
  int coarse = 0, far = 0;
  for (const Chosen& c : chosen) {
    coarse += c.depth <= 1;
    const double e = c.estimate.value[0] - 0.8 * ramp(c.s, c.t);
    far += e * e > 4.5 * 4.5 * c.estimate.variance[0];
  }
  EXPECT_GE(coarse, 0.85 * double(chosen.size()));
  EXPECT_LE(far, int(chosen.size()) / 100);
}

// A step of height E (twice the light for s < 0.3, inside a depth-5 leaf) at 4 x 10^6 photons (~3,000
// hits a leaf, 1.8% noise): a level whose cell holds the step has a fit off by a good part of the step
// wherever it is used, so Lepski keeps fine levels near it. Bound on the smear: every leaf whose centre
// is more than two leaf widths (1/16) from the step is within 10% of the truth (5.5 of the leaf's
// standard deviations, more than kappa plus noise); on the far side (centre s > 0.55, where the depth-1
// cell holds no step) at least 90% of the leaves pool at depth <= 2.
// The same bounds hold for the cubic fits: a cubic cannot bend round a step either.
TEST(LevelEstimator, StepKeepsFineLevelsNearTheStep) {
  const double edge = 0.3, mean = 2 * edge + (1 - edge);
  const auto step = [edge](double s, double) { return s < edge ? 2.0 : 1.0; };
  for (int degree : {1, kLevelFitDegree}) {
    SCOPED_TRACE("degree " + std::to_string(degree));
    const std::vector<Chosen> chosen = choose_on_grid(step, 2.0, 5, 4000000, 53, degree);
    int far_side = 0, pooled = 0, smeared = 0;
    for (const Chosen& c : chosen) {
      const double truth = 0.8 * step(c.s, c.t) / mean;
      if (std::abs(c.s - edge) > 1.0 / 16 && std::abs(c.estimate.value[0] - truth) > 0.1 * truth) ++smeared;
      if (c.s > 0.55) ++far_side, pooled += c.depth <= 2;
    }
    EXPECT_EQ(smeared, 0);
    EXPECT_GE(pooled, 0.9 * far_side);
  }
}

// A dark strip (no light for s < 0.3, as the floor under scene1's box) at 10^6 photons, ~780 hits a lit
// leaf: a leaf wholly in the dark has no hits, so too few to judge its variance, and its ancestors up to
// a cell that holds the edge have none either. The edge's cell fits a positive (or, by overshoot,
// negative) value there, which under that fit would put >= 9 hits in the leaf (it puts ~780 x its value
// / 0.8 there): no hits is then a 3-kappa miss of the Poisson count, so the dark leaf keeps its exact 0.
// Lit leaves more than two leaf widths from the edge stay within 10% of the truth (as the step above).
TEST(LevelEstimator, DarkLeavesKeepTheirZero) {
  const double edge = 0.3;
  const auto dark = [edge](double s, double) { return s < edge ? 0.0 : 1.0; };
  for (int degree : {1, kLevelFitDegree}) {
    SCOPED_TRACE("degree " + std::to_string(degree));
    const std::vector<Chosen> chosen = choose_on_grid(dark, 1.0, 5, 1000000, 61, degree);
    int dark_leaves = 0, lit_off = 0;
    for (const Chosen& c : chosen) {
      if (c.s + 1.0 / 64 <= edge) {
        ++dark_leaves;
        EXPECT_EQ(c.estimate.value[0], 0.0) << "leaf at s " << c.s;
      }
      const double truth = 0.8 * dark(c.s, c.t) / (1 - edge);
      if (c.s - edge > 1.0 / 16 && std::abs(c.estimate.value[0] - truth) > 0.1 * truth) ++lit_off;
    }
    EXPECT_EQ(dark_leaves, 9 * 32);
    EXPECT_EQ(lit_off, 0);
  }
}

// False splits on flat light, made at the end of a run (open-floor's seed 5 at 10^8 photons, one
// point 14% high). 1024 leaves at depth 5 of ~3,100 hits (4 x 10^6 photons); every leaf whose
// previews differ by the variance measure's contrast (a child's hits against the others', beyond
// sqrt(10) of its standard deviation sqrt(3 n), confidence 0.1, weights 1) is split there, then 2.5%
// more photons, so 1/41 of a split node's hits come after its split. The previews that became its
// children hold the fluctuation that split it (a child's own fit up to ~4 of its standard deviations
// off), and so does its cubic, which takes its finer terms from them; Lepski's chain stopped at that
// cubic where it agreed with a child and the coarse levels did not, or at the child itself. Over the
// split nodes' children of 40 seeds (968), the chosen value at a child's centre in the child's own
// standard deviations from the light: with the rule neither the child nor its parent takes part, and
// the value is a coarse level's, which sees the fluctuation only through its finer terms (1.18
// measured); without it 5.77 (5.7-6.5 on three other blocks of 40 seeds; 4.1-4.9 with only the
// split node left out). Bound: 3, below what the children's own fits reach even unselected (the
// largest of 968 normal deviates is ~3.3).
TEST(LevelEstimator, RecentFalseSplitLeavesNoFluctuation) {
  const auto flat = [](double, double) { return 1.0; };
  const Scene scene = unit_floor();
  const std::uint64_t before = 4000000, after = 100000, photons = before + after;
  double worst = 0;
  int children = 0;
  for (std::uint64_t seed = 71; seed < 111; ++seed) {
    Tree tree(Forest::adaptive(1, 9, 5));
    std::mt19937_64 rng(seed);
    EpochTally tally;
    tally.reset(tree.f.size());
    shoot_density(flat, 1.0, tree.f, tally, before, rng);
    tree.st.add(tree.f, tally);
    std::vector<NodeId> split;
    for (NodeId id : tree.f.current_nodes()) {
      const NodeId child = tree.f.first_child(id);
      double sum = 0;
      for (int c = 0; c < 4; ++c) sum += double(tree.st.hits[child + c]);
      bool differs = false;
      for (int c = 0; c < 4; ++c)
        differs |= std::abs(4 * double(tree.st.hits[child + c]) - sum) > std::sqrt(10.0 * 3 * sum);
      if (differs) split.push_back(id);
    }
    for (NodeId id : split) tree.split(id, before);
    tally.reset(tree.f.size());
    shoot_density(flat, 1.0, tree.f, tally, after, rng);
    tree.st.add(tree.f, tally);
    const LevelFitTable fits = fit_levels(tree.f, tree.st, scene, photons, 1.0, kLevelFitDegree, kLevelFitMaxDegree);
    const LevelFits levels{tree.f, tree.st, scene, photons, 1.0, &fits};
    for (NodeId id : split) {
      EXPECT_LT(since_split_share(tree.f, tree.st, id), kMinSinceSplitShare);
      for (int c = 0; c < 4; ++c) {
        const NodeId leaf = tree.f.first_child(id) + c;
        const Node n = tree.f.node(leaf);
        const double s = n.s0() + 0.5 * n.size(), t = n.t0() + 0.5 * n.size();
        const LevelEstimate chosen = choose_level(levels, leaf, s, t), own = levels.at(leaf, s, t, false);
        worst = std::max(worst, std::abs(chosen.value[0] - 0.8) / std::sqrt(own.variance[0]));
        ++children;
      }
    }
  }
  EXPECT_GT(children, 800);
  EXPECT_LT(worst, 3.0);
}

// ---- the edge rule of the interpolated display (edge_display) -----------------------------------

// A depth-5 grid lit by density d, its leaves valued by Lepski's choice (cubic levels) as Solution does,
// triangulated; display(s, t) is edge_display, plain(s, t) the triangulation's interpolation alone.
// polynomial(s, t) is the whole display (polynomial_display, as Solution::irradiance): edge_display
// corrected by the curvature of the point's curvature_level. A grid of another depth, and the levels'
// degrees raised by C_p up to max_degree, on request.
struct EdgeGrid {
  Scene scene = unit_floor();
  Tree tree;
  std::uint64_t photons;
  LevelFitTable fits;
  std::vector<PatchTriangulation> tri;
  PatchEdges edges;
  template <class D>
  EdgeGrid(D d, double peak, std::uint64_t n, std::uint64_t seed, int depth = 5, int max_degree = -1)
      : tree(Forest::uniform(1, depth)), photons(n) {
    EpochTally tally;
    tally.reset(tree.f.size());
    std::mt19937_64 rng(seed);
    shoot_density(d, peak, tree.f, tally, photons, rng);
    tree.st.add(tree.f, tally);
    fits = fit_levels(tree.f, tree.st, scene, photons, 1.0, kLevelFitDegree, max_degree);
    std::vector<Rgb> value(tree.f.size()), ds(tree.f.size()), dt(tree.f.size());
    for (NodeId id : tree.f.current_nodes()) {
      const Node n = tree.f.node(id);
      const LevelEstimate e = choose_level(context(), id, n.s0() + 0.5 * n.size(), n.t0() + 0.5 * n.size());
      value[id] = e.value, ds[id] = e.fit.ds, dt[id] = e.fit.dt;
    }
    tri.emplace_back(patch_leaves(tree.f, 0, value, ds, dt));
    tri[0].clamp_nonnegative();
    edges = patch_edges(tree.f, tree.st, 0);
  }
  LevelFits context() const { return {tree.f, tree.st, scene, photons, 1.0, &fits}; }
  double display(double s, double t) const { return edge_display(context(), tri[0], edges, tri[0].locate(s, t), s, t)[0]; }
  double plain(double s, double t) const { return tri[0].interpolate(s, t)[0]; }
  NodeId level(double s, double t) const {
    const TriangleLocation at = tri[0].locate(s, t);
    return curvature_level(context(), tri[0], at.triangle, edges.leaf[at.leaf]);
  }
  double polynomial(double s, double t) const {
    return polynomial_display(context(), tri[0], edges, level(s, t), tri[0].locate(s, t), s, t)[0];
  }
};

// The rule itself: no change within kEdgeZFrom standard deviations or on the leaf's boundary; the own
// fit from kEdgeZTo on, beyond the band; a zero variance (a leaf without hits) counts as past kEdgeZTo.
TEST(EdgeRule, MovesOnlyBeyondItsNoiseAndNeverOnTheBoundary) {
  const Rgb interp(1, 1, 1), var(0.01, 0.01, 0.01);  // sd 0.1
  EXPECT_EQ(edge_corrected(interp, Rgb(1.29, 0.71, 1), var, 0.3)[0], 1.0);
  EXPECT_EQ(edge_corrected(interp, Rgb(1.29, 0.71, 1), var, 0.3)[1], 1.0);
  const Rgb far = edge_corrected(interp, Rgb(1.6, 0.4, 0.0), var, 0.3);
  EXPECT_DOUBLE_EQ(far[0], 1.6);
  EXPECT_DOUBLE_EQ(far[1], 0.4);
  EXPECT_DOUBLE_EQ(far[2], 0.0);
  EXPECT_DOUBLE_EQ(edge_corrected(interp, Rgb(1.4, 1, 1), var, 0.3)[0], 1.2);  // z = 4: half way
  EXPECT_EQ(edge_corrected(interp, Rgb(0, 0, 0), Rgb(), 0.0)[0], 1.0);  // on the boundary
  EXPECT_DOUBLE_EQ(edge_corrected(interp, Rgb(0, 0, 0), Rgb(), 0.3)[0], 0.0);
  const double half_band = edge_corrected(interp, Rgb(0, 0, 0), Rgb(), 0.5 * kEdgeBand)[0];
  EXPECT_GT(half_band, 0.0);
  EXPECT_LT(half_band, 1.0);
}

// A dark strip (no light for s < 0.3, the edge inside the leaf [9/32, 10/32]) at 10^6 photons, ~780
// hits a lit leaf. The interpolation between the dark leaf [8/32, 9/32]'s centre and the edge leaf's
// lights the dark leaf's right half; its own fit is 0 with no hits, which the Poisson test rejects
// wherever the interpolation predicts more than kEdgeZTo^2 = 25 hits in it (about 3% of a lit leaf's),
// so there the display is exactly 0 where the plain interpolation is not (at 4 points across the leaf's
// right half in each of the 32 rows: >= 90% lit by the interpolation, >= 2/3 exactly 0 in the display,
// the rest, nearer the centre where fewer hits are predicted, moved part of the way: the display's sum
// at most 2% of the interpolation's, never above it). On every leaf boundary the display equals the
// interpolation (continuity).
TEST(EdgeRule, DarkLeafBesideAnEdgeShowsItsZero) {
  const double edge = 0.3;
  const EdgeGrid g([edge](double s, double) { return s < edge ? 0.0 : 1.0; }, 1.0, 1000000, 61);
  int lit_plain = 0, dark_shown = 0, points = 0;
  double plain_sum = 0, display_sum = 0;
  for (int j = 0; j < 32; ++j)
    for (double a : {0.55, 0.7, 0.85, 0.95}) {
      const double s = (8 + a) / 32, t = (j + 0.5) / 32;
      ++points;
      lit_plain += g.plain(s, t) > 0.01;
      dark_shown += g.display(s, t) == 0.0;
      plain_sum += g.plain(s, t), display_sum += g.display(s, t);
      EXPECT_LE(g.display(s, t), g.plain(s, t));
    }
  EXPECT_GE(lit_plain, points * 9 / 10);  // the smear the rule removes: the comparison can fail
  EXPECT_GE(dark_shown, points * 2 / 3);
  EXPECT_LE(display_sum, 0.02 * plain_sum);
  for (int j = 0; j <= 32; ++j)
    for (int i = 0; i <= 32; ++i) {
      const double s = i / 32.0, t = std::min(1.0, (j + 0.37) / 32);
      EXPECT_EQ(g.display(s, t), g.plain(s, t)) << s << " " << t;
    }
}

// A step inside a leaf (twice the light for s < 0.3; the edge at 60% of the leaf [9/32, 10/32]) at 4 x
// 10^6 photons (~3,000 hits a leaf, 1.8% noise). That leaf's own linear fit (the L2 projection of the
// step) overshoots the bright side by 16% at its left edge (mean 1.6, slope -1.44 a leaf: 2.32 at a = 0
// for a step of 2 to 1), far beyond kEdgeZTo of its noise, so the rule takes it there; the limiter holds
// it within the values of the triangle's vertices, bright leaves' centres within ~3 x 1.8% of the truth.
// Without the limiter the display reaches 1.21 x the bright truth at these points (this seed).
TEST(EdgeRule, StepInsideALeafDoesNotOvershoot) {
  const double edge = 0.3, mean = 2 * edge + (1 - edge);
  const EdgeGrid g([edge](double s, double) { return s < edge ? 2.0 : 1.0; }, 2.0, 4000000, 81);
  const double bright = 0.8 * 2 / mean;
  double highest = 0;
  for (int j = 0; j < 32; ++j)
    for (double a : {0.05, 0.1, 0.15}) highest = std::max(highest, g.display((9 + a) / 32, (j + 0.5) / 32));
  EXPECT_LE(highest, (1 + 3 * 0.018) * bright);
  EXPECT_GT(highest, 0.9 * bright);  // the rule did take the bright side
}

// A lit leaf beside a step on a leaf boundary (no light for s < 1/4, E = 0.8 / 0.75 beyond) at 3 x
// 10^5 photons: ~310 hits a lit leaf, each of weight 1, so its own fit's relative variance is
// (1 + spread) / hits: 8.0% standard deviation at its centre (spread 1), 11.2% at a = 0.1 and 8.9% at
// a = 0.3 (a its own coordinate), where the slope's noise adds. The interpolation towards the dark
// leaf's centre reads E (1/2 + a) in the lit leaf [8/32, 9/32]: 40-20% low at a = 0.1-0.3, z = 3.6-2.2
// by the variance at the point, so the switch from 3 to 5 takes little of the fit (RMS 0.237 without
// the step test, this seed set); at the step (the triangle's vertices 0 and ~E) the test uses the
// centre's variance (z = 5-2.5, from 2 to 3.33) and the display reads the leaf's own fit (0.077). The
// RMS relative error over 32 rows x 3 points x 4 seeds must stay below 0.12 (1.5 times the own fit's
// noise at these points, pooled over 384 correlated points) and below half the plain interpolation's
// (0.31), both of which fail without the step test.
TEST(EdgeRule, LitLeafBesideAStepReadsItsOwnLight) {
  const double step = 0.25, lit = 0.8 / (1 - step);
  double sq = 0, plain_sq = 0;
  int points = 0;
  for (std::uint64_t seed : {91, 92, 93, 94}) {
    const EdgeGrid g([step](double s, double) { return s < step ? 0.0 : 1.0; }, 1.0, 300000, seed);
    for (int j = 0; j < 32; ++j)
      for (double a : {0.1, 0.2, 0.3}) {
        const double s = (8 + a) / 32, t = (j + 0.5) / 32;
        sq += std::pow(g.display(s, t) / lit - 1, 2), plain_sq += std::pow(g.plain(s, t) / lit - 1, 2);
        ++points;
      }
  }
  const double rms = std::sqrt(sq / points), plain_rms = std::sqrt(plain_sq / points);
  std::printf("lit leaf beside a step: RMS %.4f (plain interpolation %.4f)\n", rms, plain_rms);
  EXPECT_LT(rms, 0.12);
  EXPECT_LT(rms, 0.5 * plain_rms);
}

// Flat light at 10^6 photons (~780 hits a leaf, 1024 leaves): the plain interpolation is right within
// its noise, and a leaf's own fit differs from it by more than kEdgeZFrom of its standard deviations
// with probability ~0.3% at a point (the interpolation's own noise, mostly a coarse level's, is small
// beside a leaf's). At 4 points in each leaf, at most 2% may move (about 7 times the expected rate;
// points of one leaf move together, so the count is lumpy).
TEST(EdgeRule, FlatLightIsLeftAlone) {
  for (std::uint64_t seed : {71, 72}) {
    const EdgeGrid g([](double, double) { return 1.0; }, 1.0, 1000000, seed);
    int moved = 0, points = 0;
    for (int j = 0; j < 32; ++j)
      for (int i = 0; i < 32; ++i)
        for (auto [a, b] : {std::pair{0.3, 0.3}, {0.7, 0.3}, {0.3, 0.7}, {0.6, 0.6}}) {
          const double s = (i + a) / 32, t = (j + b) / 32;
          const double d = std::abs(g.display(s, t) - g.plain(s, t));
          ++points;
          moved += d > 0;
        }
    EXPECT_LE(moved, points / 50) << "seed " << seed;
  }
}

// ---- the polynomial inside the display (curvature_level, curvature_corrected) --------------------

// A lamp's falloff (as LevelEstimator.SmoothLightPoolsAtHighDegreeUnbiased) on a depth-3 grid, 64
// leaves h = 1/8 wide, at 10^6 photons (~12,500 hits a leaf, 0.9% noise) with the degrees raised: the
// root's fit (degree 6 here, ~0.1% noise at a point) gives most leaves their vertex values, and the plain
// interpolation between them is off by the light's curvature, ~h^2 E'' / 8 (up to 1.6% of the light
// midway between centres near the peak). At 4 points in each leaf (a, b in {0.25, 0.75}, inside the
// band), on each of 3 seeds:
//  - where the point's triangle has three leaf-centre vertices valued by the curvature level's own fit
//    and the edge rule left the interpolation alone, the display is that polynomial P up to the
//    shrinkage: |display - P(x)| = (1 - w) |C| = min(|C|, Var C / |C|) <= sd(C); the plain
//    interpolation is off from P by |C| itself, beyond 3 sd(C) at a quarter of these points or more
//    (measured 88-100%; 15-136 such points of the 256 a seed, at least 12 asked);
//  - the RMS relative error against the light is below 0.85 of the edge rule's alone (measured
//    0.61-0.81: what remains is the degree-6 fit's own bias, 0.6-0.95% at these points).
// Without the correction the display is the interpolation (both fail); with C's sign or its weights
// wrong the first fails.
double lamp_light(double s, double t) {
  const double r2 = (s - 0.5) * (s - 0.5) + (t - 0.5) * (t - 0.5);
  return 1 / ((1 + r2 / 0.5) * (1 + r2 / 0.5));
}
double lamp_mean() {  // of lamp_light over the square: a 400 x 400 midpoint sum (error ~1e-6)
  double mean = 0;
  for (int i = 0; i < 400; ++i)
    for (int j = 0; j < 400; ++j) mean += lamp_light((i + 0.5) / 400, (j + 0.5) / 400) / (400.0 * 400.0);
  return mean;
}

TEST(PolynomialDisplay, ReproducesThePolynomialInsideALeaf) {
  const double mean = lamp_mean();
  for (std::uint64_t seed : {101, 102, 103}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    const EdgeGrid g(lamp_light, 1.0, 1000000, seed, 3, kLevelFitMaxDegree);
    const PatchTriangulation& tri = g.tri[0];
    double sq = 0, plain_sq = 0;
    int points = 0, own = 0, significant = 0;
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i)
        for (double a : {0.25, 0.75})
          for (double b : {0.25, 0.75}) {
            const double s = (i + a) / 8, t = (j + b) / 8, truth = 0.8 * lamp_light(s, t) / mean;
            const double shown = g.polynomial(s, t);
            sq += std::pow(shown / truth - 1, 2), plain_sq += std::pow(g.display(s, t) / truth - 1, 2);
            ++points;
            const TriangleLocation at = tri.locate(s, t);
            const NodeId level = g.level(s, t);
            if (level == kNoNode || g.display(s, t) != g.plain(s, t)) continue;
            const PolynomialFit& poly = *g.fits.find(level);
            PolynomialFit::WeightedPoint w[4] = {{s, t, 1.0}};
            bool same = true;
            for (int k = 0; k < 3; ++k) {
              const TriVertex& v = tri.vertices()[tri.triangles()[at.triangle].v[k]];
              same &= v.kind == VertexKind::leaf_centre && v.value[0] == poly.value(v.s, v.t)[0];
              w[k + 1] = {v.s, v.t, -at.bary[k]};
            }
            if (!same) continue;
            Rgb c, var;
            poly.combination(w, 4, c, var);
            ++own;
            significant += std::abs(c[0]) > 3 * std::sqrt(var[0]);
            EXPECT_LE(std::abs(shown - poly.value(s, t)[0]), std::sqrt(var[0]) * (1 + 1e-9) + 1e-12) << s << " " << t;
          }
    const double rms = std::sqrt(sq / points), plain_rms = std::sqrt(plain_sq / points);
    std::printf("smooth light, seed %llu: RMS %.5f (edge rule alone %.5f); %d points on the level's own vertices, "
                "%d of them significant\n", (unsigned long long)seed, rms, plain_rms, own, significant);
    EXPECT_GE(significant, own / 4);
    EXPECT_GE(own, 12);
    EXPECT_LT(rms, 0.85 * plain_rms);
  }
}

// The same grid (10^6 photons): on every leaf boundary (9 grid lines each way, 201 points along each)
// the display is the edge rule's alone, exactly (the correction's smoothstep is 0 there; the triangles
// join leaf centres, so the curvature itself is not 0 on a leaf boundary and this fails without the
// band), and it leaves the boundary continuously: 1e-4 of a leaf inside (x = 0.005 of the band, the
// smoothstep 7.4e-5) the correction is below 1e-5 of the mean light (C is at most ~2% of the light
// here, so 1.5e-6), while 0.2 of a leaf inside, where the band is 1, at least half of the points are
// corrected by more than 1e-4 of it.
TEST(PolynomialDisplay, ContinuousAcrossLeafBoundaries) {
  const EdgeGrid g(lamp_light, 1.0, 1000000, 104, 3, kLevelFitMaxDegree);
  const double light = 0.8;  // the mean irradiance: q x watts_per_weight / area
  for (int j = 0; j <= 8; ++j)
    for (int i = 0; i <= 200; ++i) {
      const double u = j / 8.0, v = i / 200.0;
      EXPECT_EQ(g.polynomial(u, v), g.display(u, v)) << u << " " << v;
      EXPECT_EQ(g.polynomial(v, u), g.display(v, u)) << v << " " << u;
    }
  int corrected = 0, points = 0;
  for (int j = 0; j < 8; ++j)
    for (int i = 0; i < 8; ++i)
      for (double b : {0.3, 0.5, 0.7})
        for (int side = 0; side < 2; ++side) {  // just inside the leaf's left and right edges
          const double t = (j + b) / 8;
          const double near = (i + (side ? 1 - 1e-4 : 1e-4)) / 8, inner = (i + (side ? 0.8 : 0.2)) / 8;
          const double c_near = g.polynomial(near, t) - g.display(near, t);
          const double c_inner = g.polynomial(inner, t) - g.display(inner, t);
          ++points;
          corrected += std::abs(c_inner) > 1e-4 * light;
          EXPECT_LE(std::abs(c_near), 1e-5 * light) << near << " " << t;
        }
  EXPECT_GE(corrected, points / 2);
}

// ---- polynomial fits from the subtree's moments (fit_polynomial) ----------------------------------

// Noiseless tallies of an irradiance E over three epochs of an adaptive forest: every deepest node d
// of the structure of the epoch receives n a_d mean_d(E) as W and n a_d mean_d(E phi_k) as m_k (n photons,
// a_d its area fraction: watts_per_weight 1, patch area 1, so node_irradiance is mean_d(E)). The root's and
// the ancestors' tallies come from NodeStatistics::add (children mapped into each ancestor's basis), the
// splits between epochs make residuals of different photon spans at every level. Each node counts 10^4
// hits an epoch, so the hits never limit a fit's degree (kMinRaisedFitHits); its w^2 sum is n a_d x
// w2_scale (the fits' stated variance, and C_p's scale, alone depend on it).
template <class E>
void noiseless_epoch(Tree& tree, E e, std::uint64_t photons, double w2_scale = 1) {
  // Gauss-Legendre 5 x 5: exact to degree 9 in each of a, b (a degree-7 E times a - 1/2).
  constexpr std::array<double, 5> x{-0.9061798459386640, -0.5384693101056831, 0.0, 0.5384693101056831,
                                    0.9061798459386640};
  constexpr std::array<double, 5> wq{0.2369268850561891, 0.4786286704993665, 0.5688888888888889,
                                     0.4786286704993665, 0.2369268850561891};
  for (NodeId id = 0; id < NodeId(tree.f.size()); ++id) {
    if (tree.f.has_children(id)) continue;
    const Node n = tree.f.node(id);
    double mean = 0, m1 = 0, m2 = 0;
    for (int i = 0; i < 5; ++i)
      for (int j = 0; j < 5; ++j) {
        const double a = 0.5 * (x[i] + 1), b = 0.5 * (x[j] + 1), w = 0.25 * wq[i] * wq[j];
        double s, t;
        n.patch_point(a, b, s, t);
        mean += w * e(s, t), m1 += w * e(s, t) * (a - 0.5), m2 += w * e(s, t) * (b - 0.5);
      }
    const double k = double(photons) * n.area_fraction();
    tree.st.add(tree.f, id, 10000, Rgb(1, 1, 1) * (k * mean), Rgb(1, 1, 1) * (k * w2_scale), Rgb(1, 1, 1) * (k * m1),
                Rgb(1, 1, 1) * (k * m2));
  }
}

// A polynomial in (s, t) with every term of total degree <= `degree` present (fixed, unremarkable
// coefficients), positive over the unit square.
double full_polynomial(int degree, double s, double t) {
  double e = 4;
  for (int p = 0; p <= degree; ++p)
    for (int r = 0; p + r <= degree; ++r)
      if (p + r > 0) e += 0.4 * std::sin(1.0 + 3 * p + 7 * r) * std::pow(s, p) * std::pow(t, r);
  return e;
}

// Three epochs of an adaptive forest with splits between them, so residuals of different photon spans
// come from every level, the root's and `child`'s (a depth-1 node) alike.
// w2_scale scales the tallied w^2 sums (the fits' stated variance) and nothing else.
Tree noiseless_forest(double (*e)(int, double, double), int degree, NodeId& child, double w2_scale = 1) {
  Tree tree(Forest::adaptive(1, 6));
  const auto field = [&](double s, double t) { return e(degree, s, t); };
  noiseless_epoch(tree, field, 1000000, w2_scale);
  tree.split(tree.root(0), 1000000);
  noiseless_epoch(tree, field, 2000000, w2_scale);
  child = tree.first_child(tree.root(0)) + 2;
  for (int c = 0; c < 4; ++c) tree.split(tree.first_child(tree.root(0)) + c, 3000000);
  for (int c = 0; c < 4; ++c) tree.split(tree.first_child(child) + c, 3000000);
  noiseless_epoch(tree, field, 3000000, w2_scale);
  return tree;
}

// Exact on a polynomial of its degree: the fits of degree 2, 3, 5 and 7 on the root and on a depth-1 node
// reproduce the irradiance at every point of the node to 1e-9 (rounding only),
// although no single node's moments determine more than a linear function. It fails if the residuals do
// not subtract the children's mapped moments, or if a degree's basis or cell integrals are wrong.
TEST(PolynomialFit, ExactOnItsDegreeFromNoiselessTallies) {
  const Scene scene = unit_floor();
  for (int degree : {2, 3, 5, 7}) {
    SCOPED_TRACE("degree " + std::to_string(degree));
    NodeId child;
    Tree tree = noiseless_forest(full_polynomial, degree, child);
    for (NodeId id : {tree.root(0), child}) {
      const PolynomialFit fit = fit_polynomial(tree.f, tree.st, id, scene, 6000000, 1.0, degree);
      ASSERT_TRUE(fit.usable) << "node " << id;
      ASSERT_EQ(fit.degree, degree);
      const Node n = tree.f.node(id);
      for (double a : {0.0, 0.13, 0.5, 0.77, 1.0})
        for (double b : {0.0, 0.31, 0.62, 1.0}) {
          double s, t;
          n.patch_point(a, b, s, t);
          const double e = full_polynomial(degree, s, t);
          EXPECT_NEAR(fit.value(s, t)[1], e, 1e-9 * e) << "node " << id << " at " << s << ", " << t;
        }
    }
  }
}

// C_p on noiseless tallies whose stated variance is 1e-8 of a photon count's (w^2 sums scaled down): the
// terms a polynomial lacks add only rounding to the fit's length, far below kDegreePenalty of that
// variance; the terms it has add far more, even the degree-7 Legendre components on the depth-1 node
// (~1e-6 of its mean); and the exact fit's residual chi^2 is rounding, within kMaxRaisedChi2 of its
// degrees of freedom. So the fit chosen between degrees 3 and 7 has the polynomial's own degree, and is
// exact, on the root and on a depth-1 node (at 1e-6 the depth-1 node's highest terms already fall
// below the penalty). At a photon count's variance those smallest components are below the noise and
// are left out: the same tallies choose a lower degree.
TEST(PolynomialFit, ChoosesTheDegreeOfNoiselessLight) {
  const Scene scene = unit_floor();
  for (int degree : {3, 4, 5, 6, 7}) {
    SCOPED_TRACE("degree " + std::to_string(degree));
    NodeId child;
    Tree tree = noiseless_forest(full_polynomial, degree, child, 1e-8);
    const PolynomialFit root = fit_polynomial(tree.f, tree.st, tree.root(0), scene, 6000000, 1.0, 3, 7);
    ASSERT_TRUE(root.usable);
    EXPECT_EQ(root.degree, degree);
    EXPECT_NEAR(root.value(0.3, 0.8)[0], full_polynomial(degree, 0.3, 0.8), 1e-9 * full_polynomial(degree, 0.3, 0.8));
    const PolynomialFit inner = fit_polynomial(tree.f, tree.st, child, scene, 6000000, 1.0, 3, 7);
    ASSERT_TRUE(inner.usable);
    EXPECT_EQ(inner.degree, degree);
    if (degree > 4) {
      Tree noisy = noiseless_forest(full_polynomial, degree, child);
      EXPECT_LT(fit_polynomial(noisy.f, noisy.st, noisy.root(0), scene, 6000000, 1.0, 3, 7).degree, degree);
    }
  }
}

// One node's own moments hold three functionals: a cubic is not determined by a leaf without children
// (a uniform grid's leaf), so its fit is not usable and the levels fall back to the linear fit.
TEST(PolynomialFit, UndeterminedWithoutASubtree) {
  const Scene scene = unit_floor();
  Tree tree(Forest::uniform(1, 2));
  noiseless_epoch(tree, [](double, double) { return 1.0; }, 1000000);
  const NodeId leaf = tree.f.current_nodes().back();
  EXPECT_FALSE(fit_polynomial(tree.f, tree.st, leaf, scene, 1000000, 1.0, 3).usable);
  EXPECT_TRUE(fit_polynomial(tree.f, tree.st, tree.root(0), scene, 1000000, 1.0, 3).usable);
}

// The estimator is what the Solution displays unless asked for the leaves' own fits.
TEST(LevelEstimator, NamesParse) {
  EXPECT_EQ(parse_estimator("levels"), Estimator::levels);
  EXPECT_EQ(parse_estimator("leaves"), Estimator::leaves);
  EXPECT_THROW(parse_estimator("level"), std::invalid_argument);
}

}  // namespace
}  // namespace hmcrad
