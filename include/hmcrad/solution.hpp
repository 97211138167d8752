#pragma once
// The answer a run produced, ready to evaluate anywhere on the diffuse surfaces: per patch the
// piecewise-constant irradiance of the current leaves and its T-vertex-free interpolation (paper
// section 5) of the values the estimator gives the leaves (by default the multi-level estimator, each
// leaf's value and gradient at its centre from the chosen level's fit). Everything after a run (probe,
// render, export, error) reads a result through this.
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "hmcrad/io/results.hpp"
#include "hmcrad/polynomial_fit.hpp"
#include "hmcrad/statistics.hpp"
#include "hmcrad/triangulate.hpp"

namespace hmcrad {

// A node's irradiance as a linear function of the patch's (s, t): E(s, t) = mean + ds (s - s_c) + dt (t - t_c)
// about the node's centroid (s_c, t_c), W/m^2 per channel. The L2 projection of the irradiance onto
// {1, phi1, phi2} over the node (basis.hpp), estimated from its moments: c_k = mean m_k / (W <phi_k^2>),
// unbiased wherever the mean is (the moments are Monte Carlo estimates of integral E phi_k, as W of
// integral E: local linear density estimation, Walter et al., ACM TOG 1997). Order 0 (zero gradient)
// unless `linear` and raise_order says the slope pays for its noise.
struct NodeFit {
  Rgb mean, ds, dt;
  bool linear = false;
};
NodeFit fit_node(const Forest& forest, const NodeStatistics& statistics, NodeId id, const Scene& scene,
                 std::uint64_t photons, double watts_per_weight, bool linear);

// How a leaf's value is estimated from the tallies (docs/criteria.md, "The multi-level estimator").
//  leaves: the leaf's own fit (its constant, or its linear fit under +linear).
//  levels: of the chain of nodes from the patch root to the leaf, each node's fit evaluated at the
//          point, the coarsest level consistent with every finer one (Lepski's method): every node
//          counts every hit in its area since it started, so a coarse level is a mesh-independent
//          estimate with more photons, used wherever the finer levels cannot tell it from their own.
//          A node's fit is its cubic fitted to its subtree's moments (polynomial_fit.hpp), or its own
//          linear fit where the cubic is not determined (few hits, a triangle cell).
enum class Estimator { leaves, levels };
Estimator parse_estimator(const std::string& name);  // "leaves" | "levels"; std::invalid_argument otherwise
// One line naming the estimator and its parameters (the results file's /mesh attribute `estimator`).
std::string estimator_description(Estimator estimator);

// One level's estimate at a patch point: the node's fit there and that value's variance, per channel
// (W/m^2 and (W/m^2)^2); fit.ds, fit.dt its gradient there. `usable` is false for a node with too few
// hits to judge its variance from them; such a level is still compared against coarser ones through
// `poisson`: the variance its value would have if the light there were f, Var = poisson x w x f, w the
// mean weight of a hit (a sum of hits: Var = K^2 sum w^2 ~ K w f, K the watts a unit weight gives).
// poisson is 0 for a node that has seen no photons (nothing to compare).
struct LevelEstimate {
  NodeFit fit;
  Rgb value, variance;
  bool usable = false;
  double poisson = 0;
};
// The node's own linear fit at (s, t).
LevelEstimate level_estimate(const Forest& forest, const NodeStatistics& statistics, NodeId id,
                             const Scene& scene, std::uint64_t photons, double watts_per_weight, double s,
                             double t);
// A usable polynomial fit at (s, t); its gradient (fit.ds, fit.dt) only if asked.
LevelEstimate level_estimate(const PolynomialFit& poly, double s, double t, bool gradient = true);

// Lepski's choice at (s, t) along the chain from the patch root to `leaf`: the coarsest usable level j
// (or the leaf itself) with |f_j - f_k| <= kappa sqrt(v_k) for every finer level k (per channel, all
// levels from j to the leaf agreeing), kappa = kLepskiKappa; v_k is level k's own variance where it is
// usable, else the variance it would have if f_j were the light there (`poisson`), so a dark leaf (no
// hits where a coarse fit predicts many) keeps its zero. Returns the chosen level's estimate and its
// depth. 3.5: measured against 3 with the raised degrees and the neighbour test (docs/criteria.md,
// "Why kappa = 3.5").
inline constexpr double kLepskiKappa = 3.5;

// The usable polynomial fits of a forest's nodes. Only nodes with a subtree can have one (a leaf's three
// functionals never determine a polynomial), so they are stored apart with an index: a fit is ~1 kB and
// one a node would be hundreds of MB on a large forest, most of it page faults.
struct LevelFitTable {
  std::vector<std::int32_t> index;  // by NodeId: position in `fits`, or -1
  std::vector<PolynomialFit> fits;
  const PolynomialFit* find(NodeId id) const {
    return id < NodeId(index.size()) && index[id] >= 0 ? &fits[index[id]] : nullptr;
  }
};
// Every level's polynomial fit from its subtree, of the degree in [degree, max_degree] C_p prefers
// (polynomial_fit.hpp; max_degree < degree: `degree` alone); degree < 2: none (the linear fits alone).
// Previews get none: they are never a level of a leaf's chain. On up to `threads` threads
// (parallel.hpp); the table does not depend on how many.
LevelFitTable fit_levels(const Forest& forest, const NodeStatistics& statistics, const Scene& scene,
                         std::uint64_t photons, double watts_per_weight, int degree, int max_degree = -1,
                         int threads = 1);
// The levels' estimators of one solution: a node's polynomial fit where usable, its linear fit otherwise.
struct LevelFits {
  const Forest& forest;
  const NodeStatistics& statistics;
  const Scene& scene;
  std::uint64_t photons;
  double watts_per_weight;
  const LevelFitTable* fits = nullptr;  // null: linear fits only
  LevelEstimate at(NodeId id, double s, double t, bool gradient = true) const;
};
LevelEstimate choose_level(const LevelFits& fits, NodeId leaf, double s, double t, int* chosen_depth = nullptr,
                           double kappa = kLepskiKappa);
// A node whose hits since the split that made it what it is fall below this share of its hits is no
// level of the chain: a split node (since its own split) is neither a candidate nor compared against,
// a leaf (since its parent's split made it current) is not the chain's start, and is the value only
// where no coarser level is usable. The split rule splits a node where its previews differ, so the
// previews it makes its children hold the fluctuation that decided the split; just after it they hold
// little else, and the node's fit takes its finer terms from them: off by that fluctuation at their
// centres and noisier there than a child's own fit, it agreed with the child, the precise coarse
// levels disagreed with it, and the chain stopped at it (open-floor, seed 5 at 10^8 photons: a node
// split after 97.4% of its hits read 14% high; docs/criteria.md, "Recent splits in the chain").
inline constexpr double kMinSinceSplitShare = 0.1;
// That share: 1 - (the node's hits at that split) / hits. A leaf's are its preview_base (its hits when
// it became current); a split node's its preview_base plus its children's. 1 for a node without hits.
double since_split_share(const Forest& forest, const NodeStatistics& statistics, NodeId id);
// The same with the linear fits alone.
LevelEstimate choose_level(const Forest& forest, const NodeStatistics& statistics, NodeId leaf,
                           const Scene& scene, std::uint64_t photons, double watts_per_weight, double s,
                           double t, int* chosen_depth = nullptr, double kappa = kLepskiKappa);

// The edge rule of the interpolated display (docs/criteria.md, "Edges inside the display"). The
// triangulation interpolates between leaf centres, so where the light changes sharply within a leaf or
// two (a shadow's or a caustic's edge, a lamp's outline) it averages across the edge; the leaf's own
// linear fit (from its own tallies alone) does not. Inside a leaf the display moves from the
// interpolation to the leaf's own fit where the two differ by more than kEdgeZFrom of the own fit's
// standard deviations, fully from kEdgeZTo, per channel; within kEdgeBand of the leaf's size from its
// boundary it blends back to the interpolation, so the surface stays continuous.
inline constexpr double kEdgeZFrom = 3.0, kEdgeZTo = 5.0, kEdgeBand = 0.02;
// How far (s, t) lies inside `node`, in its own coordinates: the distance to the cell's nearest edge
// (0 on its boundary, 1/2 at a square's centre, 1/3 at a triangle's centroid; negative outside).
double edge_distance(const Node& node, double s, double t);
// The display's value at a point `distance` inside its leaf (edge_distance): `interpolated` moved
// towards `own` (the leaf's own fit there) by the edge rule, with `own_variance` that fit's variance.
// z_from and z_to: the switch's thresholds (kEdgeZFrom, kEdgeZTo; at a step kEdgeStepZFrom, kEdgeStepZTo).
Rgb edge_corrected(const Rgb& interpolated, const Rgb& own, const Rgb& own_variance, double distance,
                   double z_from = kEdgeZFrom, double z_to = kEdgeZTo);
// A step among the values around a point (its triangle's vertices, lo and hi per channel): in every
// channel the lowest is below (1 - kEdgeStepContrast) of the highest. There the edge rule tests the
// leaf's own fit by its variance at the leaf's centre, from kEdgeStepZFrom to kEdgeStepZTo of its
// standard deviations (docs/criteria.md, "Edges inside the display", "At a step"): measured on 15 seeds
// against the thresholds elsewhere and contrasts of 0.25; open-floor's smooth light never passes it.
inline constexpr double kEdgeStepContrast = 0.5, kEdgeStepZFrom = 2.0, kEdgeStepZTo = 10.0 / 3.0;
bool edge_contrast(const Rgb& lo, const Rgb& hi);
// What the edge rule needs of one patch: its leaves in triangulation order, and for each the mean weight
// of a hit (sum w^2 / W) of its nearest ancestor-or-self with enough hits to judge its variance by, for
// a leaf with too few hits (as choose_level's few-hits rule).
struct PatchEdges {
  std::vector<NodeId> leaf;
  std::vector<Rgb> mean_weight;
};
PatchEdges patch_edges(const Forest& forest, const NodeStatistics& statistics, int patch);
// The interpolated display at (s, t) of a patch whose triangulation `tri` carries the chosen levels'
// values, the point located in it at `at` (tri.locate(s, t), found once by the caller for the whole
// display): tri.interpolate corrected by the edge rule with the leaf's own linear fit (level_estimate). A
// leaf with too few hits to judge its own variance is judged by the variance its hits would have if the
// interpolation were the light (Poisson, with its mean_weight), never below its own, so a dark leaf
// (no hits where the interpolation predicts more than kEdgeZFrom^2 of them) shows its zero.
Rgb edge_display(const LevelFits& context, const PatchTriangulation& tri, const PatchEdges& edges,
                 const TriangleLocation& at, double s, double t);

// The polynomial inside the display (docs/criteria.md, "The polynomial inside the display"). The
// triangulation is linear between its vertices, so where the light curves (a lamp's smooth peak, a
// caustic's ramp) it is off by the light's own curvature: at x in a triangle with vertices v_k and
// barycentric weights b_k, by C(x) = E(x) - sum_k b_k E(v_k), which is 0 at the vertices. A level's
// polynomial fit P gives C and its variance (PolynomialFit::combination); the display adds it where it
// is significant. Which level, per triangle and leaf (the part of the triangle inside the leaf): Lepski's
// rule on C instead of E, along the leaf's chain, among the levels with a polynomial fit whose cell
// holds the triangle's three vertices (no extrapolation) and not split just now (kMinSinceSplitShare):
// the coarsest level whose C at the triangle's centroid agrees with every finer eligible level's within
// kappa of that level's standard deviation. The walk stops below the first level that does not
// reproduce the vertices' values (|P(v) - value| <= kappa sqrt(2 Var P(v)) in every channel: the
// vertices are the chosen levels at the neighbouring leaves, so a polynomial they contradict misses
// structure between them, a lamp's outline or a shadow, and its curvature there is its misfit). None
// where the triangle spans a step (edge_contrast). kNoNode: no correction.
NodeId curvature_level(const LevelFits& fits, const PatchTriangulation& tri, std::uint32_t triangle, NodeId leaf,
                       double kappa = kLepskiKappa);
// `shown` (the edge rule's display at a point `distance` inside its leaf, at `at` in `tri`) plus the
// curvature C of `poly` there, per channel times max(0, 1 - Var C / C^2) (the weight of least squared
// error for an unbiased correction of variance Var C, with C^2 - Var C estimating its square: 0 within
// one standard deviation, 3/4 at two, 8/9 at three) and by the edge rule's smoothstep in `distance`
// (0 on the leaf's boundary, 1 from kEdgeBand inside), so the display is the interpolation on every
// leaf boundary. Never negative.
Rgb curvature_corrected(const Rgb& shown, const PolynomialFit& poly, const PatchTriangulation& tri,
                        const TriangleLocation& at, double distance);
// The interpolated display of the levels estimator at (s, t), located at `at` in `tri`: edge_display,
// corrected by the curvature of `level`'s polynomial (curvature_level of the point's triangle and leaf;
// kNoNode: none).
Rgb polynomial_display(const LevelFits& context, const PatchTriangulation& tri, const PatchEdges& edges, NodeId level,
                       const TriangleLocation& at, double s, double t);

class Solution {
 public:
  // Built on up to `threads` threads (the level fits, the leaves' values, the patches' triangulations):
  // the same solution, bit for bit, on any number.
  explicit Solution(RunFile file, Estimator estimator = Estimator::levels, int threads = 1);
  // The same over a run's scene and state held by the caller, which must outlive it: no copy of the
  // forest and its tallies (the results writer's end, where a copy was about 35 MB of memory the process
  // had not touched yet on the office at 3x10^6 photons: docs/performance.md).
  Solution(const Scene& scene, const RunMeta& meta, const RunState& state, Estimator estimator = Estimator::levels,
           int threads = 1);
  static Solution load(const std::string& path, Estimator estimator = Estimator::levels) {
    return Solution(read_run_file(path), estimator);
  }

  const Scene& scene() const { return *scene_; }
  const RunMeta& meta() const { return *meta_; }
  const RunState& state() const { return *state_; }
  const Forest& forest() const { return state_->forest; }
  const PatchTriangulation& triangulation(int patch) const { return triangulations_[patch]; }

  // W/m^2 per channel at (s, t) on a patch: the leaf's constant value, or interpolated (with the levels
  // estimator, corrected at edges by the edge rule, edge_display, and inside each leaf by its curvature
  // level's polynomial, curvature_corrected). Safe to call from several threads.
  Rgb irradiance(int patch, double s, double t, bool interpolate) const;
  Rgb radiosity(int patch, double s, double t, bool interpolate) const {
    return scene().patches[patch].reflectance * irradiance(patch, s, t, interpolate);
  }
  // Per-node irradiance, indexed by NodeId (0 for nodes that are not current).
  const std::vector<Rgb>& node_irradiance() const { return node_irradiance_; }
  bool linear_elements() const { return linear_; }
  Estimator estimator() const { return estimator_; }

 private:
  void build(int threads);

  std::unique_ptr<const RunFile> owned_;  // when built from a file (the pointers below are into it)
  const Scene* scene_;
  const RunMeta* meta_;
  const RunState* state_;
  bool linear_ = false;
  Estimator estimator_;
  std::vector<Rgb> node_irradiance_;
  std::vector<PatchTriangulation> triangulations_;  // of irradiance, one per patch
  std::vector<PatchEdges> edges_;                    // per patch, for the edge rule (levels only)
  LevelFitTable level_fits_;                         // levels only: the display reads the polynomials
  // Per patch, leaf and triangle of its star (PatchTriangulation::star, in that order) their
  // curvature_level, found when first asked for (the results writer's /mesh never asks): kUnknownLevel
  // until then. Racing threads find the same node.
  static constexpr NodeId kUnknownLevel = -2;
  std::vector<std::unique_ptr<std::atomic<NodeId>[]>> curvature_levels_;
};

}  // namespace hmcrad
