#pragma once
// Error of a solution against a reference (README, "The error metric"): the area-weighted RMS difference
// of radiosity over all diffuse surfaces, relative to the area-weighted mean radiosity of the reference,
// per channel and combined, for the constant and the interpolated representation.
#include <functional>
#include <vector>

#include "hmcrad/solution.hpp"

namespace hmcrad {

// A radiosity (W/m^2 per channel) on the diffuse patches: a solution, a fine reference or a closed form.
using RadiosityField = std::function<Rgb(int patch, double s, double t)>;

struct ErrorReport {
  Rgb channel;          // relative RMS per channel
  double combined = 0;  // sqrt(mean over channels of mean sq diff) / (mean over channels of mean B)
};

// The reference sampled once on a midpoint grid of 2^depth x 2^depth points per patch (area-weighted;
// a triangle patch: the centroids of its 4^depth triangle cells),
// so that many results can be compared against it cheaply. Depth 8 integrates a piecewise-constant
// answer exactly wherever its leaves are no deeper than 8, and samples deeper ones.
class ReferenceSamples {
 public:
  ReferenceSamples(const Scene& scene, const RadiosityField& reference, int depth = 8);
  ErrorReport error(const RadiosityField& result) const;
  Rgb mean_radiosity() const { return mean_; }  // area-weighted

 private:
  const Scene& scene_;
  int depth_;
  std::vector<Rgb> values_;  // patch-major, then t, then s
  Rgb mean_;
  double area_ = 0;
};

RadiosityField field_of(const Solution& solution, bool interpolate);

// Lambert's closed form for a point on a plane under a one-sided uniform (Lambertian) parallelogram
// light wholly above the point's tangent plane: E = M * F, M = power / area, F the point-to-polygon
// form factor. Exact for open-floor, where nothing occludes and nothing reflects back.
Rgb closed_form_irradiance(const Light& light, const Vec3& point, const Vec3& normal);
// Radiosity of direct light only, unoccluded, from every light: the reference for open-floor.
RadiosityField closed_form_field(const Scene& scene);
// The closed form is the exact answer only where light arrives straight from the lights: every patch
// in one plane (a plane cannot light itself) and no sphere. Throws InputError naming `path` otherwise.
void require_closed_form_exact(const Scene& scene, const std::string& path);

}  // namespace hmcrad
