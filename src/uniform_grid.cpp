#include "hmcrad/uniform_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace hmcrad {

UniformGrid::UniformGrid(const Scene& scene, int depth) : depth_(depth) {
  if (depth < 0 || depth > 12) throw std::invalid_argument("UniformGrid: depth must be in [0, 12]");
  side_ = 1 << depth;
  for (const Patch& p : scene.patches) {
    // Square cells of the (s, t) square: a triangle patch's cells along its diagonal would be partial.
    if (depth > 0 && p.shape.is_triangle())
      throw std::invalid_argument("UniformGrid: patch '" + p.name +
                                  "' is a triangle; only depth 0 is exact for triangles (Forest::uniform grids them)");
    cell_area_.push_back(p.shape.area() / (double(side_) * side_));
  }
  cells_.resize(cell_area_.size() * side_ * side_);
}

void UniformGrid::merge(const UniformGrid& other) {
  if (other.cells_.size() != cells_.size()) throw std::invalid_argument("UniformGrid::merge: different grids");
  for (std::size_t k = 0; k < cells_.size(); ++k) {
    cells_[k].hits += other.cells_[k].hits;
    cells_[k].weight += other.cells_[k].weight;
    cells_[k].weight_sq += other.cells_[k].weight_sq;
  }
}

void UniformGrid::clear() { std::fill(cells_.begin(), cells_.end(), Cell{}); }

Rgb UniformGrid::irradiance(int patch, int i, int j, std::uint64_t photons, double watts_per_weight) const {
  return cell(patch, i, j).weight * (watts_per_weight / (double(photons) * cell_area_[patch]));
}

Rgb UniformGrid::irradiance_std_error(int patch, int i, int j, std::uint64_t photons, double watts_per_weight) const {
  // Per photon the cell receives X (0 for most photons); the mean of X has variance
  // (sum X^2 - (sum X)^2 / N) / (N (N - 1)).
  const Cell& c = cell(patch, i, j);
  const double n = double(photons);
  Rgb se;
  for (int k = 0; k < kChannels; ++k) {
    const double var_mean = std::max(0.0, c.weight_sq[k] - c.weight[k] * c.weight[k] / n) / (n * std::max(1.0, n - 1));
    se[k] = std::sqrt(var_mean) * watts_per_weight / cell_area_[patch];
  }
  return se;
}

}  // namespace hmcrad
