#pragma once
// The a-priori mesh the paper starts from: every patch cut into 2^d x 2^d equal cells, each tallying its
// hits, summed weight and summed squared weight per channel. A reference HitSink for tests and for
// comparing node counts against the adaptive quad-trees.
#include <algorithm>
#include <cstdint>
#include <vector>

#include "hmcrad/hit.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad {

class UniformGrid : public HitSink {
 public:
  // One cache line per cell: a hit touches one line (the tally's cost is the cache miss).
  struct alignas(64) Cell {
    std::uint64_t hits = 0;
    Rgb weight;     // sum of incoming weights
    Rgb weight_sq;  // sum of squared incoming weights, per channel (for the standard error)
  };

  UniformGrid(const Scene& scene, int depth);

  void record(const Hit& hit) override { commit(&cell_of(hit), hit); }
  // record() in two steps, for the tracer: prepare() at the bounce finds the cell and starts loading
  // it, commit() after the photon's path adds the hit, so the cell's cache miss overlaps the rest of
  // the path. commit(prepare(hit), hit) == record(hit).
  Cell* prepare(const Hit& hit) const {
    Cell* c = &cell_of(hit);
    __builtin_prefetch(c, 1);
    return c;
  }
  static void commit(Cell* c, const Hit& hit) {
    ++c->hits;
    c->weight += hit.weight;
    c->weight_sq += hit.weight * hit.weight;
  }
  void merge(const UniformGrid& other);  // same scene and depth
  void clear();

  int depth() const { return depth_; }
  int cells_per_side() const { return side_; }
  int patches() const { return static_cast<int>(cell_area_.size()); }
  double cell_area(int patch) const { return cell_area_[patch]; }

  // Cell (i, j) covers s in [i, i+1) / 2^d and t in [j, j+1) / 2^d.
  const Cell& cell(int patch, int i, int j) const { return cells_[offset(patch, i, j)]; }

  // Mean irradiance over the cell in W/m^2 per channel after `photons` photons.
  Rgb irradiance(int patch, int i, int j, std::uint64_t photons, double watts_per_weight) const;
  // Standard error of irradiance(), from the cell's sums (assumes a photon hits a cell at most once,
  // exact for planar patches seen by one bounce; otherwise a close estimate).
  Rgb irradiance_std_error(int patch, int i, int j, std::uint64_t photons, double watts_per_weight) const;

 private:
  Cell& cell_of(const Hit& hit) const {
    // s = 1 exactly belongs to the last cell.
    const int i = std::min(static_cast<int>(hit.s * side_), side_ - 1);
    const int j = std::min(static_cast<int>(hit.t * side_), side_ - 1);
    return const_cast<Cell&>(cells_[offset(hit.patch, i, j)]);
  }
  std::size_t offset(int patch, int i, int j) const {
    return (static_cast<std::size_t>(patch) * side_ + j) * side_ + i;
  }

  int depth_, side_;
  std::vector<double> cell_area_;  // per patch
  std::vector<Cell> cells_;
};

}  // namespace hmcrad
