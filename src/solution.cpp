#include "hmcrad/solution.hpp"

namespace hmcrad {

Solution::Solution(RunFile file) : file_(std::move(file)) {
  const Forest& f = forest();
  node_irradiance_.assign(f.size(), Rgb{});
  for (NodeId id : f.current_nodes())
    node_irradiance_[id] = hmcrad::node_irradiance(f.node(id), file_.state.statistics.weight[id], scene(),
                                                   file_.state.photons_done, file_.meta.watts_per_weight);
  triangulations_.reserve(scene().patches.size());
  for (int p = 0; p < int(scene().patches.size()); ++p)
    triangulations_.emplace_back(patch_leaves(f, p, node_irradiance_));
}

Rgb Solution::irradiance(int patch, double s, double t, bool interpolate) const {
  const PatchTriangulation& tri = triangulations_[patch];
  return interpolate ? tri.interpolate(s, t) : tri.constant(s, t);
}

}  // namespace hmcrad
