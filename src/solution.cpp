#include "hmcrad/solution.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <stdexcept>
#include <utility>

#include "hmcrad/basis.hpp"
#include "hmcrad/parallel.hpp"
#include "hmcrad/polynomial_fit.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/triangulate.hpp"

namespace hmcrad {

namespace {

// The node's linear fit, slope included whatever raise_order says.
NodeFit linear_fit(const Node& node, const NodeStatistics& statistics, NodeId id, const Scene& scene,
                   std::uint64_t photons, double watts_per_weight) {
  NodeFit fit;
  fit.mean = node_irradiance(node, statistics.weight[id], scene, photons, watts_per_weight);
  fit.linear = true;
  const bool triangle = node.is_triangle();
  const BasisValues norm = basis_norm(triangle);
  // d phi_k / d(a, b): square (1, 0), (0, 1); triangle (1, 0), (1/2, 1). d(a, b)/d(s, t) = +-1 / size
  // (a flipped triangle's own axes point the other way).
  const double dphi[kBasis][2] = {{1, 0}, {triangle ? 0.5 : 0.0, 1}};
  const double to_patch = (node.cell == Cell::triangle_flipped ? -1.0 : 1.0) / node.size();
  const Rgb m[kBasis] = {statistics.moment1[id], statistics.moment2[id]};
  for (int ch = 0; ch < kChannels; ++ch) {
    const double w = statistics.weight[id][ch];
    if (!(w > 0)) continue;
    for (int k = 0; k < kBasis; ++k) {
      const double c = fit.mean[ch] * m[k][ch] / (w * norm[k]);
      fit.ds[ch] += c * dphi[k][0] * to_patch;
      fit.dt[ch] += c * dphi[k][1] * to_patch;
    }
  }
  return fit;
}

// Below this many hits a node's variance estimate (from its own weight^2 sum) is too rough to judge
// finer levels by: such a level takes no part in the comparison.
constexpr std::uint64_t kMinLevelHits = 16;

// The edge rule's smoothstep in a point's distance inside its leaf: 0 on the leaf's boundary, 1 from
// kEdgeBand inside, so a correction it weights vanishes where the leaf meets its neighbours and the
// display stays continuous whatever each leaf's own fit says.
double edge_band(double distance) {
  const double x = std::clamp(distance / kEdgeBand, 0.0, 1.0);
  return x * x * (3 - 2 * x);
}

// The lowest and the highest of a triangle's vertex values, per channel.
void vertex_range(const PatchTriangulation& tri, std::uint32_t triangle, Rgb& lo, Rgb& hi) {
  const auto& corner = tri.triangles()[triangle].v;
  for (int k = 0; k < 3; ++k) {
    const Rgb& v = tri.vertices()[corner[k]].value;
    for (int ch = 0; ch < kChannels; ++ch) {
      lo[ch] = k == 0 ? v[ch] : std::min(lo[ch], v[ch]);
      hi[ch] = k == 0 ? v[ch] : std::max(hi[ch], v[ch]);
    }
  }
}

}  // namespace

NodeFit fit_node(const Forest& forest, const NodeStatistics& statistics, NodeId id, const Scene& scene,
                 std::uint64_t photons, double watts_per_weight, bool linear) {
  const Node node = forest.node(id);
  if (!linear || photons <= node.start_photon ||
      !raise_order(forest, statistics, id, double(photons - node.start_photon))) {
    NodeFit fit;
    fit.mean = node_irradiance(node, statistics.weight[id], scene, photons, watts_per_weight);
    return fit;
  }
  return linear_fit(node, statistics, id, scene, photons, watts_per_weight);
}

Estimator parse_estimator(const std::string& name) {
  if (name == "levels") return Estimator::levels;
  if (name == "leaves") return Estimator::leaves;
  throw std::invalid_argument("unknown estimator '" + name + "': use 'levels' or 'leaves'");
}

std::string estimator_description(Estimator estimator) {
  if (estimator == Estimator::leaves) return "leaves: each leaf's own fit";
  char kappa[16];
  std::snprintf(kappa, sizeof kappa, "%g", kLepskiKappa);  // 3.5, not std::to_string's 3.500000
  char step[32];
  std::snprintf(step, sizeof step, "from %.3g to %.3g", kEdgeStepZFrom, kEdgeStepZTo);
  return "levels: Lepski's choice (kappa " + std::string(kappa) + ") among the chain's fits of degree " +
         std::to_string(kLevelFitDegree) + " to " + std::to_string(kLevelFitMaxDegree) +
         " (each node's by Mallows' C_p) from their subtrees' moments, linear where undetermined; levels under " + std::to_string(kMinLevelHits) +
         " hits checked by their Poisson variance under the candidate; negative values raised to 0; interpolated "
         "display moved to the leaf's own linear fit where they differ by more than " + std::to_string(int(kEdgeZFrom)) +
         " standard deviations (fully from " + std::to_string(int(kEdgeZTo)) + "; " + step +
         " of its deviation at the leaf's centre where the triangle's vertices step by half), blended back within " +
         std::to_string(kEdgeBand).substr(0, 4) + " of the leaf's size from its edges";
}

// f(x) = K (W + sum_k phi_k(x) m_k / <phi_k^2>), K = watts_per_weight / (photons x area): a sum over
// photons of w (1 + sum_k phi_k(x) phi_k(y) / <phi_k^2>), y the hit. Its variance is estimated as
// K^2 ((sum w^2 - W^2 / N) + sum w^2 sum_k phi_k(x)^2 / <phi_k^2>): Var W, plus each moment's
// Var m_k ~ sum w^2 <phi_k^2> (E[phi_k(y)^2] = <phi_k^2> for hits spread over the node; the moments'
// means are second order); the cross terms average to zero over the node by orthogonality.
LevelEstimate level_estimate(const Forest& forest, const NodeStatistics& statistics, NodeId id,
                             const Scene& scene, std::uint64_t photons, double watts_per_weight, double s,
                             double t) {
  const Node node = forest.node(id);
  LevelEstimate out;
  if (photons <= node.start_photon + 1) return out;
  out.fit = linear_fit(node, statistics, id, scene, photons, watts_per_weight);
  const bool triangle = node.is_triangle();
  const auto centre = basis_centre(triangle);
  double sc, tc, a, b;
  node.patch_point(centre[0], centre[1], sc, tc);
  node.local(s, t, a, b);
  const BasisValues phi = linear_basis(triangle, a, b), norm = basis_norm(triangle);
  double spread = 0;
  for (int k = 0; k < kBasis; ++k) spread += phi[k] * phi[k] / norm[k];
  const double n = double(photons - node.start_photon);
  const double scale = watts_per_weight / (scene.patches[node.patch].shape.area() * node.area_fraction() * n);
  out.value = out.fit.mean + out.fit.ds * (s - sc) + out.fit.dt * (t - tc);
  for (int ch = 0; ch < kChannels; ++ch) {
    const double w = statistics.weight[id][ch];
    const double w2 = statistics.weight_sq[id][ch];
    out.variance[ch] = scale * scale * (std::max(0.0, w2 - w * w / n) + w2 * spread);
  }
  out.usable = statistics.hits[id] >= kMinLevelHits;
  out.poisson = scale * (1 + spread);
  return out;
}

LevelEstimate level_estimate(const PolynomialFit& poly, double s, double t, bool gradient) {
  LevelEstimate out;
  poly.estimate(s, t, out.value, out.variance);
  out.fit.mean = out.value;
  if (gradient) poly.gradient(s, t, out.fit.ds, out.fit.dt);
  out.fit.linear = true;
  out.usable = true;
  return out;
}

LevelFitTable fit_levels(const Forest& forest, const NodeStatistics& statistics, const Scene& scene,
                         std::uint64_t photons, double watts_per_weight, int degree, int max_degree, int threads) {
  LevelFitTable table;
  if (degree < 2) return table;
  table.index.assign(forest.size(), -1);
  // Each block of node ids fits its own nodes (a node's fit reads only the tallies); the blocks are then
  // appended in id order, so the table is the same on any number of threads.
  constexpr std::size_t kBlock = 512;
  const std::size_t nodes = forest.size(), blocks = (nodes + kBlock - 1) / kBlock;
  std::vector<std::vector<std::pair<NodeId, PolynomialFit>>> found(blocks);
  parallel_for(blocks, threads, [&](std::size_t b) {
    for (std::size_t i = b * kBlock; i < std::min(nodes, (b + 1) * kBlock); ++i) {
      const NodeId id = NodeId(i);
      if (forest.role(id) == Role::preview || forest.first_child(id) == kNoNode) continue;
      PolynomialFit fit = fit_polynomial(forest, statistics, id, scene, photons, watts_per_weight, degree,
                                         std::max(degree, max_degree));
      if (fit.usable) found[b].emplace_back(id, std::move(fit));
    }
  }, 1);
  std::size_t total = 0;
  for (const auto& f : found) total += f.size();
  table.fits.reserve(total);
  for (auto& f : found) {
    for (auto& [id, fit] : f) {
      table.index[id] = std::int32_t(table.fits.size());
      table.fits.push_back(std::move(fit));  // its coefficient arrays move, not copy
    }
    std::vector<std::pair<NodeId, PolynomialFit>>().swap(f);  // freed as it is appended: one copy at a time
  }
  return table;
}

LevelEstimate LevelFits::at(NodeId id, double s, double t, bool gradient) const {
  const PolynomialFit* poly = fits ? fits->find(id) : nullptr;
  if (poly) return level_estimate(*poly, s, t, gradient);
  return level_estimate(forest, statistics, id, scene, photons, watts_per_weight, s, t);
}

double since_split_share(const Forest& forest, const NodeStatistics& statistics, NodeId id) {
  if (!(statistics.hits[id] > 0)) return 1;
  double at_split = double(statistics.preview_base[id]);
  const NodeId child = forest.first_child(id);
  if (child != kNoNode && forest.role(child) == Role::current)
    for (int c = 0; c < 4; ++c) at_split += double(statistics.preview_base[child + c]);
  return 1 - at_split / double(statistics.hits[id]);
}

LevelEstimate choose_level(const LevelFits& fits, NodeId leaf, double s, double t, int* chosen_depth,
                           double kappa) {
  const Forest& forest = fits.forest;
  std::vector<NodeId> chain;  // leaf first
  for (NodeId id = leaf; id != kNoNode; id = forest.parent(id)) chain.push_back(id);
  std::vector<LevelEstimate> level;
  level.reserve(chain.size());
  for (NodeId id : chain) level.push_back(fits.at(id, s, t, false));  // the chosen one's gradient below
  // Level k's variance under the hypothesis that candidate j is the light: its own where usable, else
  // what its hits would give if f_j were right (with j's mean weight a hit), never below its own.
  const auto variance_under = [&](std::size_t k, std::size_t j, int ch) {
    if (level[k].usable) return level[k].variance[ch];
    const double w = fits.statistics.weight[chain[j]][ch];
    const double mean_weight = w > 0 ? fits.statistics.weight_sq[chain[j]][ch] / w : 0.0;
    return std::max(level[k].variance[ch], level[k].poisson * mean_weight * std::max(0.0, level[j].value[ch]));
  };
  // Coarser from the leaf, while the candidate agrees with every finer level that has seen photons
  // within kappa of that level's standard deviation (a nested pair: var(f_j - f_k) <= v_k, so kappa
  // bounds the false-alarm rate). Only usable levels are candidates; the leaf is the start whatever
  // its hits, so a level no usable one agrees with (a dark leaf under a bright parent) keeps its own.
  // A raised-degree level (above kLevelFitDegree) noisier at the point than the level chosen so far
  // (a fit its node's functionals barely determine) is no candidate: Lepski's family goes from noisy
  // to precise, and such a level would only add false alarms (it is still compared against, by its own
  // variance). A noisy cubic keeps its say: skipping those too let coarser levels past scene1's caustic.
  const auto total = [](const Rgb& v) { return v[0] + v[1] + v[2]; };
  const auto raised = [&](std::size_t j) {
    const PolynomialFit* poly = fits.fits ? fits.fits->find(chain[j]) : nullptr;
    return poly && poly->degree > kLevelFitDegree;
  };
  // A node split just now, and a leaf made current just now, is no level (kMinSinceSplitShare): they
  // carry the split's fluctuation. Such a leaf is no start either; it is the value only where no
  // coarser level is usable.
  for (std::size_t k = 1; k < level.size(); ++k)
    if (since_split_share(forest, fits.statistics, chain[k]) < kMinSinceSplitShare) level[k] = LevelEstimate{};
  const LevelEstimate own = level[0];
  if (level[0].usable && level.size() > 1 && since_split_share(forest, fits.statistics, leaf) < kMinSinceSplitShare)
    level[0] = LevelEstimate{};
  std::size_t chosen = 0;
  for (std::size_t j = 1; j < level.size(); ++j) {
    if (!level[j].usable) continue;
    if (raised(j) && level[chosen].usable && total(level[j].variance) > total(level[chosen].variance)) continue;
    bool agrees = true;
    for (std::size_t k = 0; k < j && agrees; ++k) {
      if (!level[k].usable && !(level[k].poisson > 0)) continue;
      for (int ch = 0; ch < kChannels; ++ch) {
        const double d = level[j].value[ch] - level[k].value[ch];
        if (d * d > kappa * kappa * variance_under(k, j, ch)) agrees = false;
      }
    }
    if (!agrees) break;
    chosen = j;
  }
  if (chosen == 0) level[0] = own;
  if (chosen_depth) *chosen_depth = forest.depth(chain[chosen]);
  if (const PolynomialFit* poly = fits.fits ? fits.fits->find(chain[chosen]) : nullptr)
    poly->gradient(s, t, level[chosen].fit.ds, level[chosen].fit.dt);
  return level[chosen];
}

LevelEstimate choose_level(const Forest& forest, const NodeStatistics& statistics, NodeId leaf,
                           const Scene& scene, std::uint64_t photons, double watts_per_weight, double s,
                           double t, int* chosen_depth, double kappa) {
  return choose_level(LevelFits{forest, statistics, scene, photons, watts_per_weight, {}}, leaf, s, t,
                      chosen_depth, kappa);
}

Solution::Solution(RunFile file, Estimator estimator, int threads)
    : owned_(std::make_unique<const RunFile>(std::move(file))), scene_(&owned_->scene), meta_(&owned_->meta),
      state_(&owned_->state), linear_(has_linear_elements(meta_->method)), estimator_(estimator) {
  build(threads);
}

Solution::Solution(const Scene& scene, const RunMeta& meta, const RunState& state, Estimator estimator, int threads)
    : scene_(&scene), meta_(&meta), state_(&state), linear_(has_linear_elements(meta.method)), estimator_(estimator) {
  build(threads);
}

void Solution::build(int threads) {
  const Forest& f = forest();
  const bool fitted = linear_ || estimator_ == Estimator::levels;
  node_irradiance_.assign(f.size(), Rgb{});
  std::vector<Rgb> ds(fitted ? f.size() : 0), dt(fitted ? f.size() : 0);
  const std::uint64_t photons = state_->photons_done;
  const double wpw = meta_->watts_per_weight;
  if (estimator_ == Estimator::levels)
    level_fits_ = fit_levels(f, state_->statistics, scene(), photons, wpw, kLevelFitDegree, kLevelFitMaxDegree, threads);
  const LevelFits levels{f, state_->statistics, scene(), photons, wpw, &level_fits_};
  // Every leaf, patch and edge table below is computed from the inputs alone into its own slot.
  const std::vector<NodeId> leaves = f.current_nodes();
  parallel_for(leaves.size(), threads, [&](std::size_t i) {
    const NodeId id = leaves[i];
    if (estimator_ == Estimator::levels) {
      // The chosen level at the leaf's centroid: the value the triangulation puts at the leaf centre,
      // with that level's slope for the boundary vertices.
      const Node node = f.node(id);
      const auto centre = basis_centre(node.is_triangle());
      double s, t;
      node.patch_point(centre[0], centre[1], s, t);
      const LevelEstimate e = choose_level(levels, id, s, t);
      node_irradiance_[id] = e.value;
      ds[id] = e.fit.ds, dt[id] = e.fit.dt;
      return;
    }
    const NodeFit fit = fit_node(f, state_->statistics, id, scene(), photons, wpw, linear_);
    node_irradiance_[id] = fit.mean;
    if (linear_) ds[id] = fit.ds, dt[id] = fit.dt;
  });
  const std::size_t patches = scene().patches.size();
  std::vector<std::optional<PatchTriangulation>> tris(patches);
  if (estimator_ == Estimator::levels) edges_.resize(patches);
  parallel_for(patches, threads, [&](std::size_t p) {
    tris[p].emplace(fitted ? patch_leaves(f, int(p), node_irradiance_, ds, dt)
                           : patch_leaves(f, int(p), node_irradiance_));
    tris[p]->clamp_nonnegative();
    if (estimator_ == Estimator::levels) edges_[p] = patch_edges(f, state_->statistics, int(p));
  }, 8);
  triangulations_.reserve(patches);
  for (std::optional<PatchTriangulation>& tri : tris) triangulations_.push_back(std::move(*tri));
  if (estimator_ == Estimator::levels) {
    curvature_levels_.resize(patches);
    for (std::size_t p = 0; p < patches; ++p) {
      const PatchTriangulation& tri = triangulations_[p];
      const std::span<const std::uint32_t> last = tri.star(std::uint32_t(tri.leaves().size() - 1));
      const std::size_t n = std::size_t(last.data() + last.size() - tri.star(0).data());
      curvature_levels_[p] = std::make_unique<std::atomic<NodeId>[]>(n);
      for (std::size_t i = 0; i < n; ++i) curvature_levels_[p][i].store(kUnknownLevel, std::memory_order_relaxed);
    }
  }
  for (Rgb& e : node_irradiance_) e = nonnegative(e);
}

Rgb Solution::irradiance(int patch, double s, double t, bool interpolate) const {
  const PatchTriangulation& tri = triangulations_[patch];
  if (!interpolate) return tri.constant(s, t);
  if (estimator_ != Estimator::levels) return tri.interpolate(s, t);
  const LevelFits context{forest(), state_->statistics, scene(), state_->photons_done,
                          meta_->watts_per_weight, &level_fits_};
  const TriangleLocation at = tri.locate(s, t);
  const std::span<const std::uint32_t> star = tri.star(at.leaf);
  const std::size_t slot = std::size_t(std::find(star.begin(), star.end(), at.triangle) - star.begin());
  const NodeId leaf = edges_[patch].leaf[at.leaf];
  if (slot == star.size())  // not in its leaf's star (does not happen): unremembered
    return polynomial_display(context, tri, edges_[patch], curvature_level(context, tri, at.triangle, leaf), at, s, t);
  std::atomic<NodeId>& cached = curvature_levels_[patch][std::size_t(star.data() - tri.star(0).data()) + slot];
  NodeId level = cached.load(std::memory_order_relaxed);
  if (level == kUnknownLevel) {
    level = curvature_level(context, tri, at.triangle, leaf);
    cached.store(level, std::memory_order_relaxed);
  }
  return polynomial_display(context, tri, edges_[patch], level, at, s, t);
}

Rgb polynomial_display(const LevelFits& context, const PatchTriangulation& tri, const PatchEdges& edges, NodeId level,
                       const TriangleLocation& at, double s, double t) {
  const Rgb shown = edge_display(context, tri, edges, at, s, t);
  const PolynomialFit* poly = level == kNoNode || !context.fits ? nullptr : context.fits->find(level);
  if (!poly) return shown;
  s = std::clamp(s, 0.0, 1.0), t = std::clamp(t, 0.0, 1.0);
  return curvature_corrected(shown, *poly, tri, at, edge_distance(context.forest.node(edges.leaf[at.leaf]), s, t));
}

double edge_distance(const Node& node, double s, double t) {
  double a, b;
  node.local(s, t, a, b);
  if (node.is_triangle()) return std::min({a, b, 1 - a - b});
  return std::min({a, 1 - a, b, 1 - b});
}

Rgb edge_corrected(const Rgb& interpolated, const Rgb& own, const Rgb& own_variance, double distance,
                   double z_from, double z_to) {
  const double band = edge_band(distance);
  Rgb out = interpolated;
  if (!(band > 0)) return out;
  for (int ch = 0; ch < kChannels; ++ch) {
    const double d = own[ch] - interpolated[ch];
    if (d == 0) continue;
    const double z = own_variance[ch] > 0 ? std::abs(d) / std::sqrt(own_variance[ch]) : z_to;
    const double take = std::clamp((z - z_from) / (z_to - z_from), 0.0, 1.0);
    out[ch] += band * take * d;
  }
  return out;
}

PatchEdges patch_edges(const Forest& forest, const NodeStatistics& statistics, int patch) {
  PatchEdges out;
  out.leaf = patch_leaf_nodes(forest, patch);
  out.mean_weight.reserve(out.leaf.size());
  for (NodeId id : out.leaf) {
    NodeId judge = id;
    while (statistics.hits[judge] < kMinLevelHits && forest.parent(judge) != kNoNode) judge = forest.parent(judge);
    Rgb w;
    for (int ch = 0; ch < kChannels; ++ch) {
      const double sum = statistics.weight[judge][ch];
      w[ch] = sum > 0 ? statistics.weight_sq[judge][ch] / sum : 0.0;
    }
    out.mean_weight.push_back(w);
  }
  return out;
}

bool edge_contrast(const Rgb& lo, const Rgb& hi) {
  for (int ch = 0; ch < kChannels; ++ch)
    if (!(hi[ch] - lo[ch] > kEdgeStepContrast * hi[ch])) return false;
  return true;
}

// The variance of a leaf's own linear fit at the leaf's centre, where the slope adds least.
static Rgb centre_variance(const LevelFits& context, NodeId id) {
  const Node node = context.forest.node(id);
  const auto centre = basis_centre(node.is_triangle());
  double sc, tc;
  node.patch_point(centre[0], centre[1], sc, tc);
  return level_estimate(context.forest, context.statistics, id, context.scene, context.photons,
                        context.watts_per_weight, sc, tc).variance;
}

Rgb edge_display(const LevelFits& context, const PatchTriangulation& tri, const PatchEdges& edges,
                 const TriangleLocation& at, double s, double t) {
  const auto& corner = tri.triangles()[at.triangle].v;
  Rgb interpolated, lo, hi;
  for (int k = 0; k < 3; ++k) interpolated += tri.vertices()[corner[k]].value * at.bary[k];
  vertex_range(tri, at.triangle, lo, hi);
  s = std::clamp(s, 0.0, 1.0), t = std::clamp(t, 0.0, 1.0);
  const NodeId id = edges.leaf[at.leaf];
  const double distance = edge_distance(context.forest.node(id), s, t);
  if (!(distance > 0)) return interpolated;
  const LevelEstimate own = level_estimate(context.forest, context.statistics, id, context.scene, context.photons,
                                           context.watts_per_weight, s, t);
  // At a step between the triangle's vertices the test is the leaf's fit at its centre against the
  // interpolation: the slope's noise, which dominates the fit's variance near the leaf's edges, would
  // keep a lit leaf beside a dark one on the interpolation that reaches across the step.
  const bool step = edge_contrast(lo, hi);
  Rgb variance = step ? centre_variance(context, id) : own.variance, limited;
  for (int ch = 0; ch < kChannels; ++ch) {
    if (!own.usable)
      variance[ch] = std::max(variance[ch], own.poisson * edges.mean_weight[at.leaf][ch] * std::max(0.0, interpolated[ch]));
    // A limiter: the own fit only within the values around the point (the triangle's vertices). A linear
    // fit to a step within one leaf overshoots it by up to a quarter at the lit edge (the L2 projection
    // of a half-lit cell is 1.25 there), which would show as a bright rim along a shadow.
    limited[ch] = std::clamp(own.value[ch], lo[ch], hi[ch]);
  }
  return nonnegative(step ? edge_corrected(interpolated, limited, variance, distance, kEdgeStepZFrom, kEdgeStepZTo)
                          : edge_corrected(interpolated, limited, variance, distance));
}

namespace {

// The interpolation's bias C at (s, t) by `poly`, a point in triangle `tri_index` with barycentric
// weights `bary`, and its variance.
void curvature(const PolynomialFit& poly, const PatchTriangulation& tri, std::uint32_t tri_index,
               const std::array<double, 3>& bary, double s, double t, Rgb& value, Rgb& variance) {
  const auto& corner = tri.triangles()[tri_index].v;
  PolynomialFit::WeightedPoint points[4] = {{s, t, 1.0}};
  for (int k = 0; k < 3; ++k) points[k + 1] = {tri.vertices()[corner[k]].s, tri.vertices()[corner[k]].t, -bary[k]};
  poly.combination(points, 4, value, variance);
}

// Whether a level's polynomial reproduces the values of the triangle's vertices: within kappa of
// sqrt(2 Var P(v)) of each, the spread of two estimates as precise as P.
bool describes(const PolynomialFit& poly, const PatchTriangulation& tri, std::uint32_t triangle, double kappa) {
  for (std::uint32_t v : tri.triangles()[triangle].v) {
    const TriVertex& vertex = tri.vertices()[v];
    Rgb value, variance;
    poly.estimate(vertex.s, vertex.t, value, variance);
    for (int ch = 0; ch < kChannels; ++ch) {
      const double d = value[ch] - vertex.value[ch];
      if (d * d > kappa * kappa * 2 * variance[ch]) return false;
    }
  }
  return true;
}

}  // namespace

NodeId curvature_level(const LevelFits& fits, const PatchTriangulation& tri, std::uint32_t triangle, NodeId leaf,
                       double kappa) {
  const auto& corner = tri.triangles()[triangle].v;
  Rgb lo, hi;
  vertex_range(tri, triangle, lo, hi);
  if (edge_contrast(lo, hi)) return kNoNode;
  double sc = 0, tc = 0;  // the triangle's centroid, where each level's C is compared
  for (int c = 0; c < 3; ++c) sc += tri.vertices()[corner[c]].s / 3, tc += tri.vertices()[corner[c]].t / 3;
  std::vector<Rgb> accepted_value, accepted_variance;  // finest first
  NodeId chosen = kNoNode;
  const Forest& forest = fits.forest;
  for (NodeId id = leaf; id != kNoNode; id = forest.parent(id)) {
    const PolynomialFit* poly = fits.fits ? fits.fits->find(id) : nullptr;
    if (!poly) continue;
    if (forest.parent(id) != kNoNode && since_split_share(forest, fits.statistics, id) < kMinSinceSplitShare) continue;
    const Node cell = forest.node(id);
    bool holds = true;
    for (std::uint32_t v : corner) holds &= edge_distance(cell, tri.vertices()[v].s, tri.vertices()[v].t) >= -1e-12;
    if (!holds) continue;  // a coarser cell may hold the triangle
    if (!describes(*poly, tri, triangle, kappa)) return chosen;
    Rgb value, variance;
    curvature(*poly, tri, triangle, {1.0 / 3, 1.0 / 3, 1.0 / 3}, sc, tc, value, variance);
    for (std::size_t j = 0; j < accepted_value.size(); ++j)
      for (int ch = 0; ch < kChannels; ++ch) {
        const double d = value[ch] - accepted_value[j][ch];
        if (d * d > kappa * kappa * accepted_variance[j][ch]) return chosen;
      }
    accepted_value.push_back(value), accepted_variance.push_back(variance);
    chosen = id;
  }
  return chosen;
}

Rgb curvature_corrected(const Rgb& shown, const PolynomialFit& poly, const PatchTriangulation& tri,
                        const TriangleLocation& at, double distance) {
  const double band = edge_band(distance);
  if (!(band > 0)) return shown;
  const auto& corner = tri.triangles()[at.triangle].v;
  double s = 0, t = 0;
  for (int k = 0; k < 3; ++k) s += at.bary[k] * tri.vertices()[corner[k]].s, t += at.bary[k] * tri.vertices()[corner[k]].t;
  Rgb c, variance;
  curvature(poly, tri, at.triangle, at.bary, s, t, c, variance);
  Rgb out = shown;
  for (int ch = 0; ch < kChannels; ++ch)
    if (c[ch] != 0) out[ch] += band * std::max(0.0, 1 - variance[ch] / (c[ch] * c[ch])) * c[ch];
  return nonnegative(out);
}

}  // namespace hmcrad
