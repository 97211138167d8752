#pragma once
// A photon hit on a diffuse patch, and the interface that tallies hits (uniform grid, quad-trees).
#include "hmcrad/vec3.hpp"

namespace hmcrad {

// The incoming weight of a photon where it landed, before reflection scales it. Weights are relative:
// emission weights are at most 1 (see Tracer::watts_per_weight), so sums fit fixed-point tallies.
struct Hit {
  int patch = -1;
  double s = 0, t = 0;  // the patch's own parameters in [0,1]
  Rgb weight;
};

class HitSink {
 public:
  virtual ~HitSink() = default;
  virtual void record(const Hit& hit) = 0;
};

}  // namespace hmcrad
