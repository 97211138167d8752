// The criteria, driven by synthetic hit streams with fixed seeds.
//
// False splits: where a node is uniformly lit, Chebyshev's inequality bounds how often a criterion
// splits it; the observed rates are checked against those bounds (docs/criteria.md derives them) and
// printed, since they are the numbers worth knowing. Real edges (a step in hit density, a colour-only
// change) must split, and multistage must split a step far sooner than the single stage.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "hmcrad/errors.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/statistics.hpp"
#include "hmcrad/tally.hpp"
#include "forest_fixture.hpp"

namespace hmcrad {
namespace {

constexpr std::uint64_t kNoLimit = std::uint64_t(1) << 62;

Criterion make_criterion(Measure measure, std::vector<Stage> stages, double confidence = 0.1,
                         bool retest = true) {
  Criterion c;
  c.measure = measure;
  c.stages = std::move(stages);
  c.k = 1.0 / std::sqrt(confidence);
  c.retest = retest;
  return c;
}

using fixtures::Tree;

Tree adaptive(int patches, int max_depth) { return Tree(Forest::adaptive(patches, max_depth)); }

std::vector<NodeId> decide(Tree& t, const Criterion& c, std::uint64_t photon, std::uint64_t max_nodes,
                           RefineReport& report) {
  return decide_splits(t.f, t.st, c, photon, max_nodes, report);
}
bool differs(const Tree& t, NodeId id, const Criterion& c, const Stage& stage, std::uint64_t photon) {
  return differs(t.f, t.st, id, c, stage, photon);
}

// One hit of weight w in preview child c of current node `id`.
void hit_child(Tree& t, NodeId id, int c, const Rgb& w) { t.add(t.first_child(id) + c, 1, w, w * w); }

// A node's children's tallies, gathered locally and added once per child as the epoch tallies are.
struct ChildTally {
  std::uint64_t hits[4] = {0, 0, 0, 0};
  Rgb weight[4], weight_sq[4];
  void hit(int c, const Rgb& w) {
    ++hits[c];
    weight[c] += w;
    weight_sq[c] += w * w;
  }
  void add_to(Tree& t, NodeId id) const {
    for (int c = 0; c < 4; ++c) t.add(t.first_child(id) + c, hits[c], weight[c], weight_sq[c]);
  }
};

void record(const std::string& key, double value) {
  ::testing::Test::RecordProperty(key, std::to_string(value));
  std::printf("  %-28s %.5f\n", key.c_str(), value);
}

// Fraction of `nodes` uniformly lit roots that decide_splits splits once each has seen exactly
// stage.hits hits (children chosen uniformly; weight per hit from `weight`).
template <class Weight>
double uniform_split_rate(Measure measure, const Stage& stage, int nodes, std::uint64_t seed, Weight weight) {
  Tree f = adaptive(nodes, 3);
  std::mt19937_64 rng(seed);
  for (int p = 0; p < nodes; ++p) {
    ChildTally tally;
    for (std::uint64_t h = 0; h < stage.hits; ++h) tally.hit(int(rng() % 4), weight(rng));
    tally.add_to(f, f.root(p));
  }
  RefineReport report;
  const auto splits = decide(f, make_criterion(measure, {stage}), stage.hits, kNoLimit, report);
  EXPECT_EQ(report.tests, std::uint64_t(nodes));  // every node was due exactly at its stage
  EXPECT_EQ(report.splits, splits.size());
  return double(splits.size()) / nodes;
}

// ---- stage tables -------------------------------------------------------------------------------

TEST(Stages, PaperAndSingleTables) {
  EXPECT_EQ(paper_stages(),
            (std::vector<Stage>{{300, 0.33}, {600, 0.22}, {1200, 0.16}, {2400, 0.11}, {4800, 0.06}}));
  EXPECT_EQ(single_stage(), (std::vector<Stage>{{4800, 0.06}}));
  EXPECT_EQ(single_stage().back(), paper_stages().back());
}

TEST(Stages, ChebyshevThresholdsFollowTheShareVariance) {
  const std::vector<std::uint64_t> hits = {300, 600, 1200, 2400, 4800};
  for (double c : {0.05, 0.1, 0.2}) {
    const std::vector<Stage> stages = chebyshev_stages(c, hits);
    ASSERT_EQ(stages.size(), hits.size());
    for (std::size_t i = 0; i < hits.size(); ++i) {
      EXPECT_EQ(stages[i].hits, hits[i]);
      // Inverting the rule gives back the confidence: c = 3 / (n t^2).
      EXPECT_NEAR(3.0 / (double(hits[i]) * stages[i].threshold * stages[i].threshold), c, 1e-12);
    }
  }
  // Quadrupling the hits halves the threshold.
  const auto s = chebyshev_stages(0.1, {300, 1200});
  EXPECT_NEAR(s[0].threshold / s[1].threshold, 2.0, 1e-12);
  EXPECT_THROW(chebyshev_stages(0.0, hits), InputError);
  EXPECT_THROW(chebyshev_stages(1.5, hits), InputError);
  EXPECT_THROW(chebyshev_stages(0.1, {0}), InputError);
}

// ---- false splits under uniform light ---------------------------------------------------------------

// count: child share X of n hits has Var(X/p - 1) = 3/n (p = 1/4), so by Chebyshev one child exceeds
// threshold t with probability <= 3/(n t^2), and some child of four with at most four times that.
TEST(UniformLight, CountFalseSplitsStayBelowTheChebyshevBound) {
  std::printf("count, uniform hits: observed split rate vs bound min(1, 4*3/(n t^2))\n");
  for (const Stage& stage : paper_stages()) {
    const double rate =
        uniform_split_rate(Measure::count, stage, 1000, stage.hits, [](auto&) { return Rgb(1, 1, 1); });
    const double bound = std::min(1.0, 12.0 / (double(stage.hits) * stage.threshold * stage.threshold));
    record("count_" + std::to_string(stage.hits) + "_rate", rate);
    record("count_" + std::to_string(stage.hits) + "_bound", bound);
    EXPECT_LE(rate, bound) << "stage " << stage.hits;
  }
}

// multichannel: the weight of a hit is b * colour, b ~ U(0.5, 1.5). Every channel then has the same
// shares, so the union is over the four children only. A child's weight share has (delta method, n
// large) Var(X/p - 1) = (E[b^2] / E[b]^2) * 3/n = (13/12) * 3/n, hence the bound 4 * (13/12) * 3/(n t^2).
TEST(UniformLight, MultichannelFalseSplitsStayBelowTheChebyshevBound) {
  std::printf("multichannel, uniform hits, weights b*(1,0.6,0.3), b~U(0.5,1.5): rate vs bound\n");
  const double spread = (1.0 + 1.0 / 12.0) / 1.0;  // E[b^2] / E[b]^2
  for (const Stage& stage : paper_stages()) {
    const double rate = uniform_split_rate(Measure::multichannel, stage, 1000, stage.hits + 1, [](auto& rng) {
      const double b = 0.5 + std::uniform_real_distribution<double>(0.0, 1.0)(rng);
      return Rgb(1.0, 0.6, 0.3) * b;
    });
    const double bound =
        std::min(1.0, 4.0 * spread * 3.0 / (double(stage.hits) * stage.threshold * stage.threshold));
    record("multichannel_" + std::to_string(stage.hits) + "_rate", rate);
    record("multichannel_" + std::to_string(stage.hits) + "_bound", bound);
    EXPECT_LE(rate, bound) << "stage " << stage.hits;
  }
}

// variance: N photons are traced since the previews were created; each lands in a given child with
// probability q (here 4q = 0.2 for the node) carrying weight b * colour, b ~ U(0.5, 1.5). D_i =
// 4 W_i - sum W has true variance 12 N q E[w^2]; the criterion's estimate, treating the children as
// independent, has expectation (1 - rho) times that, rho = q E[w]^2 / E[w^2]. Chebyshev then gives, per
// child, P(|D_i| > k sigma_est) <= 1 / (k^2 (1 - rho)) = c / (1 - rho), and over four children
// 4c / (1 - rho). (Proportional colours make the three channels one event, as above; the sampling
// error of the variance estimate is second order at these hit counts.)
TEST(UniformLight, VarianceFalseSplitsStayBelowTheChebyshevBound) {
  constexpr double kNodeChance = 0.2;  // a photon lands in the node
  const double q = kNodeChance / 4;
  const double rho = q * 1.0 / (1.0 + 1.0 / 12.0);
  for (double confidence : {0.1, 0.02}) {
    std::printf("variance, confidence %.2f: rate vs bound min(1, 4c/(1-rho))\n", confidence);
    for (const Stage& stage : paper_stages()) {
      const int nodes = 1000;
      const auto photons = std::uint64_t(double(stage.hits) / kNodeChance);  // stage.hits hits on average
      Tree f = adaptive(nodes, 3);
      std::mt19937_64 rng(stage.hits * 7 + std::uint64_t(confidence * 100));
      std::binomial_distribution<std::uint64_t> landed(photons, kNodeChance);
      std::uniform_real_distribution<double> u(0.0, 1.0);
      for (int p = 0; p < nodes; ++p) {
        ChildTally tally;
        for (std::uint64_t h = landed(rng); h > 0; --h)
          tally.hit(int(rng() % 4), Rgb(1.0, 0.6, 0.3) * (0.5 + u(rng)));
        tally.add_to(f, f.root(p));
      }
      // Stage 1 hit: every node is due now, whatever its binomial hit count.
      RefineReport report;
      const auto splits =
          decide(f, make_criterion(Measure::variance, {{1, stage.threshold}}, confidence), photons,
                        kNoLimit, report);
      EXPECT_EQ(report.tests, std::uint64_t(nodes));
      const double rate = double(splits.size()) / nodes;
      const double bound = std::min(1.0, 4.0 * confidence / (1.0 - rho));
      const std::string key =
          "variance_c" + std::to_string(int(confidence * 100)) + "_" + std::to_string(stage.hits);
      record(key + "_rate", rate);
      record(key + "_bound", bound);
      EXPECT_LE(rate, bound) << "stage " << stage.hits;
    }
  }
}

// ---- real edges -------------------------------------------------------------------------------

// 80% of the hits in s < 0.5: the children there get 40% each, share/p - 1 = +0.6, and the others -0.6,
// six standard deviations (sqrt(3/300) = 0.1) at the first paper stage. Hits are fed in epochs of 50
// through locate; returns the hits each node had when it was split (0 if never).
std::vector<std::uint64_t> hits_at_split(const Criterion& criterion, int nodes, std::uint64_t max_hits) {
  Tree f = adaptive(nodes, 4);
  std::mt19937_64 rng(99);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<std::uint64_t> at(std::size_t(nodes), 0);
  std::uint64_t photon = 0;
  for (std::uint64_t hits = 50; hits <= max_hits; hits += 50) {
    for (int p = 0; p < nodes; ++p)
      for (int k = 0; k < 50; ++k, ++photon) {
        const double s = u(rng) < 0.8 ? 0.5 * u(rng) : 0.5 + 0.5 * u(rng);
        f.add(f.f.locate(p, s, u(rng)), 1, Rgb(1, 1, 1), Rgb(1, 1, 1));
      }
    RefineReport report;
    for (NodeId id : decide(f, criterion, photon, kNoLimit, report)) {
      if (f.f.depth(id) == 0) at[std::size_t(f.f.node(id).patch)] = f.st.hits[id];
      f.split(id, photon);
    }
  }
  return at;
}

TEST(Edges, HitDensityStepSplitsAndMultistageSplitsItFirst) {
  const int nodes = 50;
  const auto single = hits_at_split(make_criterion(Measure::count, single_stage()), nodes, 5000);
  const auto multi = hits_at_split(make_criterion(Measure::count, paper_stages()), nodes, 5000);
  const auto variance = hits_at_split(make_criterion(Measure::variance, paper_stages()), nodes, 5000);
  for (int p = 0; p < nodes; ++p) {
    EXPECT_EQ(single[p], 4800u) << "single stage splits the step at its only stage";
    EXPECT_GT(multi[p], 0u);
    EXPECT_LE(multi[p], 600u) << "multistage splits at the 300- or 600-hit stage";
    EXPECT_GT(variance[p], 0u);
    EXPECT_LE(variance[p], 600u);
  }
}

// Equal hit density (each child gets exactly a quarter: stratified, so count has nothing to see even
// by chance), weight (1,0,0) where s < 0.5 and (0,0,1) where s >= 0.5.
TEST(Edges, ColourOnlyEdgeSplitsMultichannelAndVarianceButNotCount) {
  const Stage stage = single_stage().back();
  Tree f = adaptive(1, 3);
  for (std::uint64_t h = 0; h < stage.hits; ++h) {
    const int c = int(h % 4);
    hit_child(f, f.root(0), c, (c & 1) == 0 ? Rgb(1, 0, 0) : Rgb(0, 0, 1));
  }
  const std::uint64_t photons = 4 * stage.hits;  // the node receives a quarter of the photons
  const NodeId root = f.root(0);
  EXPECT_FALSE(differs(f, root, make_criterion(Measure::count, {stage}), stage, photons));
  EXPECT_TRUE(differs(f, root, make_criterion(Measure::multichannel, {stage}), stage, photons));
  EXPECT_TRUE(differs(f, root, make_criterion(Measure::variance, {stage}), stage, photons));
  // Already at the first paper stage.
  Tree early = adaptive(1, 3);
  for (std::uint64_t h = 0; h < 300; ++h) {
    const int c = int(h % 4);
    hit_child(early, early.root(0), c, (c & 1) == 0 ? Rgb(1, 0, 0) : Rgb(0, 0, 1));
  }
  const Stage first = paper_stages().front();
  EXPECT_TRUE(differs(early, early.root(0), make_criterion(Measure::multichannel, {first}), first, 1200));
  EXPECT_TRUE(differs(early, early.root(0), make_criterion(Measure::variance, {first}), first, 1200));
}

// A channel no child received is skipped rather than read as a difference.
TEST(Edges, EmptyChannelIsNoEvidence) {
  Tree f = adaptive(1, 3);
  for (int h = 0; h < 400; ++h) hit_child(f, f.root(0), h % 4, Rgb(0.5, 0, 0.5));
  const Stage stage{300, 0.33};
  EXPECT_FALSE(differs(f, f.root(0), make_criterion(Measure::multichannel, {stage}), stage, 1600));
  EXPECT_FALSE(differs(f, f.root(0), make_criterion(Measure::variance, {stage}), stage, 1600));
}

// ---- edges between leaves (the neighbour test) --------------------------------------------------

Criterion default_variance() { return parse_criterion("variance+multistage", RunSettings{}); }

// One patch pre-split to 4 x 4 current cells (depth 2, previews at 3), lit with density d(s, t) <=
// peak per unit area (white hits, a hit for q = 0.8 of the photons), tallied through TallySink (so the
// moments are the tracer's), in epochs of 20,000 photons with a decision and its splits after each, as
// the run loop does. Returns the tree.
template <class D>
Tree refine_grid(D d, double peak, const Criterion& criterion, std::uint64_t photons, std::uint64_t seed) {
  Tree tree(Forest::adaptive(1, 9, 2));
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  constexpr std::uint64_t kEpoch = 20000;
  for (std::uint64_t photon = 0; photon < photons;) {
    EpochTally tally;
    tally.reset(tree.f.size());
    TallySink sink(tree.f, tally);
    for (std::uint64_t k = 0; k < kEpoch; ++k, ++photon) {
      if (u(rng) >= 0.8) continue;
      for (;;) {
        const double s = u(rng), t = u(rng);
        if (u(rng) * peak <= d(s, t)) {
          sink.record(Hit{0, s, t, Rgb(1, 1, 1)});
          break;
        }
      }
    }
    tree.st.add(tree.f, tally);
    RefineReport report;
    for (NodeId id : decide(tree, criterion, photon, kNoLimit, report)) tree.split(id, photon);
  }
  return tree;
}

int leaf_depth(const Tree& tree, double s, double t) {
  NodeId id = tree.f.locate(0, s, t);
  if (tree.f.role(id) == Role::preview) id = tree.f.parent(id);
  return tree.f.depth(id);
}

// A step in the light exactly on the boundary between the grid's second and third columns (s = 0.5,
// 4x brighter beyond): every cell is uniform inside, so its previews show nothing and the variance test
// leaves the cells beside it at depth 2 (it splits a uniform cell at a stage with ~1% chance, below).
// Their own fits differ at the shared edge by far more than sqrt(2) k: at the first stage (300 hits,
// ~120 on the dark side's cell) the dark cell's fit has a relative standard deviation ~sqrt(4 / 120)
// at its edge midpoint (the slope's share makes it 4 times the mean's variance), so the jump of 3 times
// its value is ~16 of them. So each leaf beside the step splits when it is first due, and its children
// beside the step again once they reach 300 hits: at 3 x 10^6 photons a dark-side cell of depth d
// receives 3e6 x 0.8 x (1 / 2.5) x 4^-d hits over the whole run, 938 at depth 5 and 234 at depth 6 (a
// bright-side cell four times that), so every leaf along the step reaches depth 5 at least (they reach
// 6 on the dark side, 7 on the bright). Cells a column or more away from the step refine exactly as
// without the neighbour test (the same photons: the in-node test's own false splits, ~1% a test, happen
// in both): each compares with its neighbour's ancestor of its own size, lit alike.
TEST(Neighbours, StepOnALeafBoundarySplitsBesideIt) {
  const auto step = [](double s, double) { return s < 0.5 ? 1.0 : 4.0; };
  const Criterion with = default_variance();
  ASSERT_GT(with.neighbour_k, with.k);
  Criterion without = with;
  without.neighbour_k = 0;
  const std::uint64_t photons = 3000000;
  const Tree a = refine_grid(step, 4.0, with, photons, 11);
  const Tree b = refine_grid(step, 4.0, without, photons, 11);
  int beside_with = 9, beside_without = 0, far = 0, far_changed = 0;
  for (int j = 0; j < 64; ++j) {
    const double t = (j + 0.5) / 64;
    for (double s : {0.5 - 1e-6, 0.5 + 1e-6}) {
      beside_with = std::min(beside_with, leaf_depth(a, s, t));
      beside_without = std::max(beside_without, leaf_depth(b, s, t));
    }
    for (double s : {0.05, 0.2, 0.8, 0.95}) {
      ++far;
      far_changed += leaf_depth(a, s, t) != leaf_depth(b, s, t);
    }
  }
  EXPECT_GE(beside_with, 5) << "every leaf beside the step split to depth 5 or more";
  EXPECT_LE(beside_without, 3) << "without the neighbour test the cells beside the step stay coarse";
  EXPECT_EQ(far_changed, 0) << "of " << far << " points a column or more away from the step";
}

// Linear light (density 1 + 0.8 (s - 0.5) + 0.4 (t - 0.5)): a linear fit is unbiased on it, so two
// neighbours' fits agree at their edge within their noise, and the neighbour test adds no splits that
// the variance test (which follows the slope as hits grow) does not make. Same photons, same seed,
// with and without it: at most 2 of the final leaves' 16 starting cells refined differently (a false
// neighbour split has probability ~1e-5 a comparison at sqrt(2) k = 4.5 normal deviations).
TEST(Neighbours, LinearLightSplitsAsWithoutThem) {
  const auto ramp = [](double s, double t) { return 1 + 0.8 * (s - 0.5) + 0.4 * (t - 0.5); };
  const Criterion with = default_variance();
  Criterion without = with;
  without.neighbour_k = 0;
  const std::uint64_t photons = 3000000;
  int differ = 0;
  for (std::uint64_t seed : {21, 22, 23}) {
    const Tree a = refine_grid(ramp, 1.6, with, photons, seed);
    const Tree b = refine_grid(ramp, 1.6, without, photons, seed);
    differ += a.f.size() != b.f.size();
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) differ += leaf_depth(a, (i + 0.5) / 4, (j + 0.5) / 4) != leaf_depth(b, (i + 0.5) / 4, (j + 0.5) / 4);
  }
  EXPECT_LE(differ, 2);
}

// Uniform light, the neighbour test alone (the in-node test switched off with k = 1e9): 1000 patches of
// 2 x 2 current cells, each cell with 300 / 1200 / 4800 hits since its start; every cell has two
// neighbours on its patch, so by Chebyshev (the difference of the two fits, per channel: the channels
// are one event here) a cell splits with probability <= 2 / neighbour_k^2 = 2 c / 2 = c.
TEST(UniformLight, NeighbourFalseSplitsStayBelowTheChebyshevBound) {
  constexpr double kNodeChance = 0.2;  // a photon lands in the patch
  std::printf("neighbour test, confidence 0.10: rate vs bound 2 / neighbour_k^2\n");
  for (std::uint64_t hits : {300, 1200, 4800}) {
    const int patches = 1000;
    Tree f(Forest::adaptive(patches, 4, 1));
    const auto photons = std::uint64_t(4 * double(hits) / kNodeChance);
    std::mt19937_64 rng(hits + 5);
    std::binomial_distribution<std::uint64_t> landed(photons, kNodeChance);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    EpochTally tally;
    tally.reset(f.f.size());
    TallySink sink(f.f, tally);
    for (int p = 0; p < patches; ++p)
      for (std::uint64_t h = landed(rng); h > 0; --h) sink.record(Hit{p, u(rng), u(rng), Rgb(1.0, 0.6, 0.3) * (0.5 + u(rng))});
    f.st.add(f.f, tally);
    Criterion c = default_variance();
    c.k = 1e9;
    c.stages = {{1, 1.0}};
    RefineReport report;
    const auto splits = decide(f, c, photons, kNoLimit, report);
    EXPECT_EQ(report.tests, std::uint64_t(4 * patches));
    const double rate = double(splits.size()) / double(4 * patches);
    const double bound = 2.0 / (c.neighbour_k * c.neighbour_k);
    record("neighbour_c10_" + std::to_string(hits) + "_rate", rate);
    record("neighbour_c10_" + std::to_string(hits) + "_bound", bound);
    EXPECT_LE(rate, bound) << hits << " hits";
  }
}

// ---- steps inside a leaf (the step stages) ------------------------------------------------------

Criterion without_steps(Criterion c) {
  c.stages.erase(c.stages.begin(), c.stages.begin() + std::ptrdiff_t(c.step_stages));
  c.step_stages = 0;
  return c;
}

// A dim step inside the leaves: light 1 for s < 0.3, 0.05 beyond (a lamp's outline on the ceiling). 0.3
// is no binary fraction, so at every depth the edge lies inside a leaf. Where the leaf's lit part is at
// most half of it, its two preview children beyond the edge are dim: with weights 1 : 1 : 0.05 : 0.05
// (the worst case, lit part exactly half) a dim child stands D / sd = 0.905 n / sqrt(1.19 n) = 0.83
// sqrt(n) from the rest, 7.2 at 75 hits and 10.2 at 150, against the step stages' 1.5 k = 4.7: such a
// leaf is split at the first step stage, or the second if it is unlucky. So at the run's end (epochs
// of 2 x 10^4 photons, 2 x 10^6 photons) no leaf on the edge with a dim half has 150 hits since its
// previews; without the step stages they keep up to 300 (observed 276-277). The starting cells (1/4
// wide) that do not hold the edge refine as without them (same photons; a uniformly lit node's step
// test splits with chance ~1e-4, below), but for the one beside it.
TEST(Steps, DimStepInsideALeafSplitsByTheSecondStepStage) {
  constexpr double kEdge = 0.3;
  const auto step = [](double s, double) { return s < kEdge ? 1.0 : 0.05; };
  const Criterion with = default_variance();
  ASSERT_EQ(with.step_stages, 2u);
  const Criterion without = without_steps(with);
  // The most hits since its previews of a current node with previews on the edge whose lit part is at
  // most half, and how many such nodes.
  const auto dim_edge_leaves = [&](const Tree& tree) {
    std::uint64_t most = 0, count = 0;
    for (NodeId id = 0; id < NodeId(tree.f.size()); ++id) {
      const Node n = tree.f.node(id);
      if (tree.f.role(id) != Role::current || !n.has_children()) continue;
      const double lit = (kEdge - n.s0()) / n.size();
      if (!(lit > 0 && lit <= 0.5)) continue;
      ++count;
      most = std::max(most, tree.st.hits[id] - tree.st.preview_base[id]);
    }
    return std::make_pair(most, count);
  };
  int far = 0, far_changed = 0;
  for (std::uint64_t seed : {31, 32}) {
    const Tree a = refine_grid(step, 1.0, with, 2000000, seed);
    const Tree b = refine_grid(step, 1.0, without, 2000000, seed);
    const auto [most_with, count_with] = dim_edge_leaves(a);
    const auto [most_without, count_without] = dim_edge_leaves(b);
    std::printf("seed %llu: leaves %zu / %zu; dim edge leaves %llu / %llu, most hits since previews %llu / %llu\n",
                (unsigned long long)seed, a.f.current_count(), b.f.current_count(), (unsigned long long)count_with,
                (unsigned long long)count_without, (unsigned long long)most_with, (unsigned long long)most_without);
    EXPECT_GT(count_with, 0u);
    EXPECT_LT(most_with, 150u) << "a leaf with a dim half passed the second step stage";
    EXPECT_GE(most_without, 150u) << "without the step stages such leaves are first tested at 300 hits";
    for (int j = 0; j < 64; ++j)
      for (double s : {0.05, 0.15, 0.6, 0.8, 0.95}) {
        ++far;
        far_changed += leaf_depth(a, s, (j + 0.5) / 64) != leaf_depth(b, s, (j + 0.5) / 64);
      }
  }
  EXPECT_EQ(far_changed, 0) << "of " << far << " points in starting cells without the edge";
}

// Linear light, as for the neighbour test (density 1 +- 0.4 across the patch): a preview's share moves
// by a few percent, far less than its standard deviation sqrt(3 / 75) = 0.2, so only chance splits
// it at 1.5 k: ~700 step tests a run (two for each of the ~350 current nodes) at <= 2e-4 each (the
// binomial tails, "Observed false-split rates"), 0.4 splits over the three seeds expected. A split
// adds 16 nodes; at most 3 more splits in all than without the step stages (Poisson(0.4): P(>= 4) <
// 1e-3), the same photons. At k instead of 1.5 k (~1% a test) it was 12.
// The splits by which two criteria's forests differ on a ramp of +-40% (3 seeds of 3 x 10^6 photons).
std::size_t ramp_split_difference(const Criterion& with, const Criterion& without) {
  const auto ramp = [](double s, double t) { return 1 + 0.8 * (s - 0.5) + 0.4 * (t - 0.5); };
  std::size_t extra = 0;
  for (std::uint64_t seed : {21, 22, 23}) {
    const Tree a = refine_grid(ramp, 1.6, with, 3000000, seed);
    const Tree b = refine_grid(ramp, 1.6, without, 3000000, seed);
    extra += (std::max(a.f.size(), b.f.size()) - std::min(a.f.size(), b.f.size())) / 16;
  }
  return extra;
}

TEST(Steps, LinearLightSplitsAsWithoutThem) {
  const std::size_t extra = ramp_split_difference(default_variance(), without_steps(default_variance()));
  record("step_linear_extra_splits", double(extra));
  EXPECT_LE(extra, 3u);
}

// ---- the curvature test ----------------------------------------------------------------------

// The curvature test is opt-in (+curvature): on scene1 and scene2 it adds leaves for no gain.
Criterion with_curvature() { return parse_criterion("variance+multistage+curvature", RunSettings{}); }

Criterion without_curvature(Criterion c) {
  c.curvature_k = 0;
  return c;
}

// A dome peaked at the centre of a starting cell, (0.375, 0.375): E = 1 - 1.6 r^2, so E'' = -3.2 along
// each axis and a leaf of size h, interpolated between centres h apart, is biased by ~0.4 h^2 midway:
// 2.5% at depth 2, 0.63% at depth 3, 0.16% at depth 4 against kCurvatureBias = 0.4%. The peak's cell's
// four previews are symmetric about it and receive equal shares, so its in-node test sees only noise;
// its grandparent (the root, all the hits) sees the curvature.
double dome(double s, double t) { return 1 - 1.6 * ((s - 0.375) * (s - 0.375) + (t - 0.375) * (t - 0.375)); }

// At 2 x 10^6 photons (3 seeds) the leaves around the peak reach depth 4 at least (the rule splits at
// depth 3, 0.63% > 0.4%, and not at 4; observed 4 and 5), without the rule they stay at depth 3 or less
// (observed 2: the previews' own test never splits them).
TEST(Curvature, PeakSplitsWhereThePreviewsShowNothing) {
  const Criterion with = with_curvature();
  const Criterion without = without_curvature(with);
  for (std::uint64_t seed : {31, 32, 33}) {
    const Tree a = refine_grid(dome, 1.0, with, 2000000, seed);
    const Tree b = refine_grid(dome, 1.0, without, 2000000, seed);
    for (double ds : {-0.05, 0.05})
      for (double dt : {-0.05, 0.05}) {
        EXPECT_GE(leaf_depth(a, 0.375 + ds, 0.375 + dt), 4) << "seed " << seed;
        EXPECT_LE(leaf_depth(b, 0.375 + ds, 0.375 + dt), 3) << "seed " << seed;
      }
  }
}

// A ramp has no curvature: the cubic's second differences are noise, beyond k of their standard
// deviations in ~0.16% of each of a test's two directions (normal tails). Over 3 seeds of 3 x 10^6
// photons (~2200 leaves each) that is a few false splits a seed: observed 6 in all; accept 15.
TEST(Curvature, LinearLightSplitsAsWithoutIt) {
  const std::size_t extra = ramp_split_difference(with_curvature(), without_curvature(with_curvature()));
  record("curvature_linear_extra_splits", double(extra));
  EXPECT_LE(extra, 15u);
}

// The default method has no curvature test: on the dome (where the test splits around the peak, above)
// its forest is the one of +curvature with the test switched off, node for node.
TEST(Curvature, DefaultMethodHasNone) {
  EXPECT_EQ(default_variance().curvature_k, 0.0);
  const Tree a = refine_grid(dome, 1.0, default_variance(), 2000000, 31);
  const Tree b = refine_grid(dome, 1.0, without_curvature(with_curvature()), 2000000, 31);
  const Tree c = refine_grid(dome, 1.0, with_curvature(), 2000000, 31);
  EXPECT_EQ(a.f.nodes(), b.f.nodes());
  EXPECT_NE(a.f.nodes(), c.f.nodes());  // the comparison can fail: the test changes this forest
}

// Uniform light at the step stages (1000 nodes, exactly 75 or 150 hits each, the weights of the variance
// test above): a split needs a child 1.5 k = 4.7 standard deviations from the rest. For equal weights
// that is a child with at most 5 of 75 hits (binomial chance 3.6e-5) or 17 of 150 (~5e-5); the upper
// side is far rarer. Four children: ~2e-4 a node, 0.2 expected in 1000 nodes; with these weights'
// spread not much more. So at most 3 of 1000 split (Poisson(0.3): P(>= 4) < 3e-4); at k itself
// (the paper's stages' rate, ~1%) it was 12 and 7.
TEST(UniformLight, StepStageFalseSplitsAreRare) {
  constexpr double kNodeChance = 0.2;
  const Criterion c = default_variance();
  ASSERT_EQ(c.step_stages, 2u);
  for (std::size_t i = 0; i < c.step_stages; ++i) {
    const std::uint64_t hits = c.stages[i].hits;
    const int nodes = 1000;
    Tree f = adaptive(nodes, 3);
    std::mt19937_64 rng(hits + 41);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int p = 0; p < nodes; ++p) {
      ChildTally tally;
      for (std::uint64_t h = 0; h < hits; ++h) tally.hit(int(rng() % 4), Rgb(1.0, 0.6, 0.3) * (0.5 + u(rng)));
      tally.add_to(f, f.root(p));
    }
    RefineReport report;
    const auto splits = decide(f, c, std::uint64_t(double(hits) / kNodeChance), kNoLimit, report);
    EXPECT_EQ(report.tests, std::uint64_t(nodes));
    record("step_stage_" + std::to_string(hits) + "_splits", double(splits.size()));
    EXPECT_LE(splits.size(), 3u) << hits << " hits";
  }
}

// ---- when nodes are due -------------------------------------------------------------------------

// Feeds one uniformly lit (stratified) node `step` hits at a time and returns the hits since its
// previews at which decide_splits tested it.
std::vector<std::uint64_t> test_points(const Criterion& criterion, std::uint64_t total, std::uint64_t step) {
  Tree f = adaptive(1, 3);
  std::vector<std::uint64_t> at;
  std::uint64_t hits = 0;
  while (hits < total) {
    for (std::uint64_t k = 0; k < step; ++k, ++hits) hit_child(f, f.root(0), int(hits % 4), Rgb(1, 1, 1));
    RefineReport report;
    EXPECT_TRUE(decide(f, criterion, hits, kNoLimit, report).empty());
    if (report.tests > 0) at.push_back(hits);
    EXPECT_LE(report.tests, 1u);
  }
  return at;
}

TEST(Due, EachStageOnceThenEveryMultipleOfTheLast) {
  const std::vector<Stage> table = {{100, 0.5}, {200, 0.5}};
  EXPECT_EQ(test_points(make_criterion(Measure::count, table), 1000, 10),
            (std::vector<std::uint64_t>{100, 200, 400, 600, 800, 1000}));
  EXPECT_EQ(test_points(make_criterion(Measure::count, {{100, 0.5}}), 450, 10),
            (std::vector<std::uint64_t>{100, 200, 300, 400}));
  EXPECT_EQ(test_points(make_criterion(Measure::count, table, 0.1, /*retest=*/false), 1000, 10),
            (std::vector<std::uint64_t>{100, 200}));
}

TEST(Due, AnEpochCrossingSeveralStagesTestsOnceAtTheHighest) {
  const std::vector<Stage> table = {{100, 0.5}, {200, 0.5}, {400, 0.5}};
  // 150 at a time: due at 150 (stage 100), 300 (stage 200), 450 (stage 400), then multiples of 400.
  EXPECT_EQ(test_points(make_criterion(Measure::count, table), 1500, 150),
            (std::vector<std::uint64_t>{150, 300, 450, 900, 1200}));
  // One big epoch past the whole table: a single test, next at the following multiple of 400.
  EXPECT_EQ(test_points(make_criterion(Measure::count, table), 2000, 1000),
            (std::vector<std::uint64_t>{1000, 2000}));
}

// The highest stage reached decides the threshold: max |share/p - 1| = 0.25 after 800 hits fails the
// 300-hit stage (33%) but passes the 600-hit one (22%).
TEST(Due, TheHighestStageReachedSetsTheThreshold) {
  const std::uint64_t child_hits[4] = {250, 184, 183, 183};
  const auto fill = [&](Tree& f) {
    for (int c = 0; c < 4; ++c) f.add(f.first_child(f.root(0)) + c, child_hits[c], Rgb(), Rgb());
  };
  Tree f = adaptive(1, 3);
  fill(f);
  RefineReport report;
  EXPECT_EQ(decide(f, make_criterion(Measure::count, paper_stages()), 0, kNoLimit, report),
            (std::vector<NodeId>{f.root(0)}));
  EXPECT_EQ(f.st.next_stage[f.root(0)], 2u);
  Tree g = adaptive(1, 3);
  fill(g);
  const Stage first = paper_stages().front();
  EXPECT_FALSE(differs(g, g.root(0), make_criterion(Measure::count, {first}), first, 0));
}

// ---- limits -------------------------------------------------------------------------------------

// A step at s = 1/3 lies inside a cell at every depth, so refinement presses on to the depth limit.
TEST(Limits, DepthLimitIsRespectedAndReported) {
  constexpr int kMaxDepth = 3;
  Tree f = adaptive(1, kMaxDepth);
  const Criterion criterion = make_criterion(Measure::count, paper_stages());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RefineReport total;
  std::uint64_t photon = 0;
  for (int epoch = 0; epoch < 200; ++epoch) {
    for (int k = 0; k < 2000; ++k, ++photon) {
      const double s = u(rng) < 0.8 ? u(rng) / 3 : 1.0 / 3 + 2.0 * u(rng) / 3;
      f.add(f.f.locate(0, s, u(rng)), 1, Rgb(1, 1, 1), Rgb(1, 1, 1));
    }
    RefineReport report;
    for (NodeId id : decide(f, criterion, photon, kNoLimit, report)) f.split(id, photon);
    total.merge(report);
  }
  EXPECT_NO_THROW(Forest::from_nodes(f.f.nodes(), 1, kMaxDepth));
  EXPECT_NO_THROW(f.st.check(f.f));
  std::uint64_t deepest_current = 0, interior = 0;
  for (const Node& n : f.f.nodes()) {
    EXPECT_LE(n.depth, kMaxDepth);
    if (n.role == Role::current && n.depth == kMaxDepth) ++deepest_current;
    if (n.role == Role::interior) ++interior;
  }
  EXPECT_GT(deepest_current, 0u);
  EXPECT_EQ(total.splits, interior);
  EXPECT_GT(total.refused_depth, 0u) << "current nodes at the limit were due but could not be tested";
  EXPECT_GE(total.tests, total.splits);
  std::printf("  depth limit: tests %lu splits %lu refused_depth %lu\n", (unsigned long)total.tests,
              (unsigned long)total.splits, (unsigned long)total.refused_depth);
}

TEST(Limits, NodeLimitRefusesSplitsInIdOrder) {
  const auto stepped = [] {
    Tree f = adaptive(3, 6);
    for (int p = 0; p < 3; ++p)
      for (int c = 0; c < 4; ++c)
        f.add(f.first_child(f.root(p)) + c, (c & 1) ? 100 : 1100, Rgb(), Rgb());
    return f;
  };
  const Criterion criterion = make_criterion(Measure::count, paper_stages());
  {
    Tree f = stepped();  // 15 nodes; room for one split of 16 more
    RefineReport report;
    EXPECT_EQ(decide(f, criterion, 0, f.f.size() + 16, report), (std::vector<NodeId>{f.root(0)}));
    EXPECT_EQ(report.tests, 3u);
    EXPECT_EQ(report.splits, 1u);
    EXPECT_EQ(report.refused_nodes, 2u);
    EXPECT_EQ(f.f.size(), 15u) << "decide_splits does not split";
  }
  {
    Tree f = stepped();
    RefineReport report;
    EXPECT_EQ(decide(f, criterion, 0, f.f.size() + 32, report),
              (std::vector<NodeId>{f.root(0), f.root(1)}));
    EXPECT_EQ(report.refused_nodes, 1u);
  }
  {
    Tree f = stepped();
    RefineReport report;
    EXPECT_TRUE(decide(f, criterion, 0, f.f.size(), report).empty());
    EXPECT_EQ(report.refused_nodes, 3u);
  }
}

TEST(Limits, ReportsMerge) {
  RefineReport a{1, 2, 3, 4}, b{10, 20, 30, 40};
  a.merge(b);
  EXPECT_EQ(a.tests, 11u);
  EXPECT_EQ(a.splits, 22u);
  EXPECT_EQ(a.refused_depth, 33u);
  EXPECT_EQ(a.refused_nodes, 44u);
}

// ---- parse_criterion ----------------------------------------------------------------------------

TEST(ParseCriterion, AcceptsEveryMeasureWithAndWithoutMultistage) {
  RunSettings settings;
  settings.confidence = 0.25;
  settings.retest_after_last_stage = false;
  const struct {
    const char* name;
    Measure measure;
    bool multistage;
  } cases[] = {
      {"count", Measure::count, false},
      {"multichannel", Measure::multichannel, false},
      {"variance", Measure::variance, false},
      {"count+multistage", Measure::count, true},
      {"multistage+count", Measure::count, true},
      {"multistage", Measure::count, true},
      {"multichannel+multistage", Measure::multichannel, true},
      {"multistage+multichannel", Measure::multichannel, true},
      {"variance+multistage", Measure::variance, true},
  };
  for (const auto& c : cases) {
    const Criterion criterion = parse_criterion(c.name, settings);
    EXPECT_EQ(criterion.measure, c.measure) << c.name;
    // variance+multistage tests steps inside a leaf first, at 75 and 150 hits at 1.5 k (share threshold
    // sqrt(3 / n) 1.5 k, as a count table would state it); k = 2 here.
    const bool steps = c.multistage && c.measure == Measure::variance;
    std::vector<Stage> table = c.multistage ? paper_stages() : single_stage();
    if (steps) table.insert(table.begin(), {{75, std::sqrt(3.0 / 75) * 3.0}, {150, std::sqrt(3.0 / 150) * 3.0}});
    EXPECT_EQ(criterion.stages, table) << c.name;
    EXPECT_EQ(criterion.step_stages, steps ? 2u : 0u) << c.name;
    EXPECT_DOUBLE_EQ(criterion.step_k, steps ? 3.0 : 0.0) << c.name;
    EXPECT_DOUBLE_EQ(criterion.k, 2.0) << c.name;
    EXPECT_FALSE(criterion.retest) << c.name;
  }
}

TEST(ParseCriterion, UsesTheSettingsTable) {
  RunSettings settings;
  settings.stages = {{100, 0.4}, {1000, 0.1}};
  EXPECT_EQ(parse_criterion("count+multistage", settings).stages, settings.stages);
  EXPECT_EQ(parse_criterion("count", settings).stages, (std::vector<Stage>{{1000, 0.1}}));
  EXPECT_TRUE(parse_criterion("count", settings).retest);
  // Step stages only below the table's first, and not with +linear.
  const Criterion v = parse_criterion("variance+multistage", settings);
  EXPECT_EQ(v.step_stages, 1u);
  EXPECT_EQ(v.stages.size(), 3u);
  EXPECT_EQ(v.stages[0].hits, 75u);
  EXPECT_EQ(parse_criterion("variance+multistage+linear", settings).stages, settings.stages);
  EXPECT_EQ(parse_criterion("variance+multistage+linear", settings).step_stages, 0u);
  settings.stages = {{1000, 0.1}, {100, 0.4}};
  EXPECT_THROW(parse_criterion("count", settings), InputError);
  settings.stages = {{0, 0.1}};
  EXPECT_THROW(parse_criterion("count", settings), InputError);
  settings.stages = {};
  settings.confidence = 0;
  EXPECT_THROW(parse_criterion("variance", settings), InputError);
}

// +curvature: with variance, in any order, with or without +multistage; the only way to set the
// curvature test (k = 2 here, kCurvatureK = 1 times it, and the 0.4% bias floor).
TEST(ParseCriterion, CurvatureIsOptIn) {
  RunSettings settings;
  settings.confidence = 0.25;
  for (const char* name : {"variance+curvature", "curvature+variance", "variance+multistage+curvature",
                           "curvature+multistage+variance", "multistage+curvature+variance"}) {
    const Criterion c = parse_criterion(name, settings);
    EXPECT_EQ(c.measure, Measure::variance) << name;
    EXPECT_DOUBLE_EQ(c.curvature_k, 2.0) << name;
    EXPECT_DOUBLE_EQ(c.curvature_bias, 0.004) << name;
  }
  EXPECT_EQ(parse_criterion("variance+multistage+curvature", settings).stages,
            parse_criterion("variance+multistage", settings).stages);
  for (const char* name : {"count", "multichannel", "variance", "multistage", "count+multistage",
                           "variance+multistage", "variance+multistage+linear"}) {
    EXPECT_EQ(parse_criterion(name, settings).curvature_k, 0.0) << name;
    EXPECT_EQ(parse_criterion(name, settings).curvature_bias, 0.0) << name;
  }
  const struct {
    const char* name;
    const char* why;
  } bad[] = {
      {"variance+curvature+curvature", "curvature named twice"},
      {"count+curvature", "needs the variance measure"},
      {"multichannel+multistage+curvature", "needs the variance measure"},
      {"curvature", "needs the variance measure"},
      {"variance+linear+curvature", "does not combine with +linear"},
      {"variance+curvature+", "empty part"},
  };
  for (const auto& b : bad) {
    try {
      parse_criterion(b.name, settings);
      ADD_FAILURE() << "accepted '" << b.name << "'";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find(b.why), std::string::npos) << message;
      EXPECT_NE(message.find("+curvature"), std::string::npos) << message;
    }
  }
}

TEST(ParseCriterion, RejectsOtherNamesListingTheAccepted) {
  const RunSettings settings;
  for (const char* bad : {"", "uniform", "Count", "counts", "count+", "+count", "count++multistage",
                          "count+multichannel", "multistage+multistage", "count+multistage+variance"}) {
    try {
      parse_criterion(bad, settings);
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const InputError& e) {
      const std::string message = e.what();
      EXPECT_NE(message.find("multichannel"), std::string::npos) << message;
      EXPECT_NE(message.find("+multistage"), std::string::npos) << message;
    }
  }
}

}  // namespace
}  // namespace hmcrad

namespace hmcrad {
namespace {

// Visiting only the current nodes an epoch's hits reached decides exactly what visiting every node
// does: two copies grown side by side, one decided each way, stay identical (splits, stage
// bookkeeping, report).
TEST(Due, VisitingOnlyTouchedNodesDecidesTheSame) {
  for (const Measure measure : {Measure::count, Measure::multichannel, Measure::variance}) {
    const Criterion criterion = make_criterion(measure, paper_stages());
    Tree all = adaptive(4, 3), some = adaptive(4, 3);
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    RefineReport report_all, report_some;
    std::uint64_t photon = 0;
    for (int epoch = 0; epoch < 60; ++epoch) {
      EpochTally tally;
      tally.reset(all.f.size());
      const int hits = 200 + int(rng() % 2000);
      for (int k = 0; k < hits; ++k, ++photon) {
        const int p = int(rng() % 3);  // patch 3 is never hit
        const double s = u(rng) < 0.7 ? 0.3 * u(rng) : u(rng);
        tally.record(all.f.locate(p, s, u(rng)), Hit{p, 0, 0, Rgb(u(rng), 0.5, 1)}, {});
      }
      all.st.add(all.f, tally);
      const std::vector<NodeId> touched = tally.touched();
      some.st.add(some.f, tally, touched);
      const std::uint64_t limit = 300;
      const auto a = decide_splits(all.f, all.st, criterion, photon, limit, report_all);
      const auto b = decide_splits(some.f, some.st, criterion, photon, limit, report_some,
                                   touched_current(some.f, touched));
      ASSERT_EQ(a, b) << "epoch " << epoch;
      for (NodeId id : a) all.split(id, photon);
      for (NodeId id : b) some.split(id, photon);
    }
    EXPECT_EQ(all.st.next_stage, some.st.next_stage);
    EXPECT_EQ(all.st.hits, some.st.hits);
    EXPECT_EQ(report_all.tests, report_some.tests);
    EXPECT_EQ(report_all.refused_depth, report_some.refused_depth);
    EXPECT_EQ(report_all.refused_nodes, report_some.refused_nodes);
    EXPECT_GT(report_all.splits, 5u);
  }
}

// The packed records of a tally's touched rows, added to an empty tally, give the tally back.
TEST(EpochTallyPack, RoundTripsTheTouchedRows) {
  EpochTally a, b;
  a.reset(50);
  b.reset(50);
  for (NodeId id : {3, 17, 17, 49}) a.record(id, Hit{0, 0, 0, Rgb(0.25, 0.5, 1)}, {0.25, -0.125});
  const std::vector<NodeId> touched = a.touched();
  EXPECT_EQ(touched, (std::vector<NodeId>{3, 17, 49}));
  b.add_packed(a.pack(touched));
  EXPECT_EQ(b.data(), a.data());
  EXPECT_EQ(b.touched(), touched);
  EXPECT_THROW(b.add_packed(std::vector<std::uint64_t>{999, 1, 2, 3, 4, 5, 6, 7}), std::logic_error);
}

// The tally clears and merges only the rows it touched; every path must leave it as a plain
// row-by-row tally would: empty after reset, the union of rows after a merge, exact sums.
TEST(EpochTallyRows, ResetAndMergeAgreeWithDenseRows) {
  const Hit hit{0, 0, 0, Rgb(0.25, 0.5, 1)};
  EpochTally a, b;
  a.reset(1000);
  b.reset(1000);
  for (NodeId id : {900, 5, 5, 77}) a.record(id, hit, {0.125, -0.25});
  for (NodeId id : {77, 3}) b.record(id, hit, {0.125, -0.25});
  a.merge(b);
  const EpochTally& seen = a;  // reads through data() const keep the touched rows known
  EXPECT_EQ(a.touched(), (std::vector<NodeId>{3, 5, 77, 900}));
  EXPECT_EQ(seen.row(77)[TallyFields::kHits], 2u);
  EXPECT_EQ(seen.row(5)[TallyFields::kHits], 2u);
  a.reset(1200);  // few rows touched: cleared one by one
  EXPECT_EQ(a.node_count(), 1200u);
  EXPECT_TRUE(std::all_of(seen.data().begin(), seen.data().end(), [](std::uint64_t v) { return v == 0; }));
  a.data()[std::size_t(600) * EpochTally::kFields] = 4;  // written from outside (a dense reduce)
  EXPECT_EQ(a.touched(), (std::vector<NodeId>{600}));
  a.reset(1200);  // the tally no longer knows its rows: cleared whole
  EXPECT_TRUE(a.touched().empty());
  EXPECT_TRUE(std::all_of(a.data().begin(), a.data().end(), [](std::uint64_t v) { return v == 0; }));
  for (NodeId id = 0; id < 1200; id += 2) a.record(id, hit, {0.125, -0.25});  // most rows: cleared whole
  a.reset(10);
  EXPECT_EQ(a.node_count(), 10u);
  EXPECT_TRUE(a.touched().empty());
  a.reset(1200);
  EXPECT_TRUE(std::all_of(a.data().begin(), a.data().end(), [](std::uint64_t v) { return v == 0; }));
}

}  // namespace
}  // namespace hmcrad
