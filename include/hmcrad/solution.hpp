#pragma once
// The answer a run produced, ready to evaluate anywhere on the diffuse surfaces: per patch the
// piecewise-constant irradiance of the current leaves and its T-vertex-free interpolation (paper
// section 5). Everything after a run (probe, render, export, error) reads a result through this.
#include <string>
#include <vector>

#include "hmcrad/io/results.hpp"
#include "hmcrad/triangulate.hpp"

namespace hmcrad {

class Solution {
 public:
  explicit Solution(RunFile file);
  static Solution load(const std::string& path) { return Solution(read_run_file(path)); }

  const Scene& scene() const { return file_.scene; }
  const RunFile& file() const { return file_; }
  const Forest& forest() const { return file_.state.forest; }
  const PatchTriangulation& triangulation(int patch) const { return triangulations_[patch]; }

  // W/m^2 per channel at (s, t) on a patch: the leaf's constant value, or interpolated.
  Rgb irradiance(int patch, double s, double t, bool interpolate) const;
  Rgb radiosity(int patch, double s, double t, bool interpolate) const {
    return scene().patches[patch].reflectance * irradiance(patch, s, t, interpolate);
  }
  // Per-node irradiance, indexed by NodeId (0 for nodes that are not current).
  const std::vector<Rgb>& node_irradiance() const { return node_irradiance_; }

 private:
  RunFile file_;
  std::vector<Rgb> node_irradiance_;
  std::vector<PatchTriangulation> triangulations_;  // of irradiance, one per patch
};

}  // namespace hmcrad
