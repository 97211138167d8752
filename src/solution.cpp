#include "hmcrad/solution.hpp"

#include "hmcrad/basis.hpp"
#include "hmcrad/refine.hpp"

namespace hmcrad {

NodeFit fit_node(const Forest& forest, const NodeStatistics& statistics, NodeId id, const Scene& scene,
                 std::uint64_t photons, double watts_per_weight, bool linear) {
  const Node node = forest.node(id);
  NodeFit fit;
  fit.mean = node_irradiance(node, statistics.weight[id], scene, photons, watts_per_weight);
  if (!linear || photons <= node.start_photon ||
      !raise_order(forest, statistics, id, double(photons - node.start_photon)))
    return fit;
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

Solution::Solution(RunFile file) : file_(std::move(file)), linear_(has_linear_elements(file_.meta.method)) {
  const Forest& f = forest();
  node_irradiance_.assign(f.size(), Rgb{});
  std::vector<Rgb> ds(linear_ ? f.size() : 0), dt(linear_ ? f.size() : 0);
  for (NodeId id : f.current_nodes()) {
    const NodeFit fit = fit_node(f, file_.state.statistics, id, scene(), file_.state.photons_done,
                                 file_.meta.watts_per_weight, linear_);
    node_irradiance_[id] = fit.mean;
    if (linear_) ds[id] = fit.ds, dt[id] = fit.dt;
  }
  triangulations_.reserve(scene().patches.size());
  for (int p = 0; p < int(scene().patches.size()); ++p)
    triangulations_.emplace_back(linear_ ? patch_leaves(f, p, node_irradiance_, ds, dt)
                                         : patch_leaves(f, p, node_irradiance_));
}

Rgb Solution::irradiance(int patch, double s, double t, bool interpolate) const {
  const PatchTriangulation& tri = triangulations_[patch];
  return interpolate ? tri.interpolate(s, t) : tri.constant(s, t);
}

}  // namespace hmcrad
