#pragma once
// Error of a solution against a reference (README, "The error metric"): the area-weighted RMS difference
// of radiosity over all diffuse surfaces, relative to the area-weighted mean radiosity of the reference,
// per channel and combined, for the constant and the interpolated representation.
#include <functional>

#include "hmcrad/solution.hpp"

namespace hmcrad {

// A reference radiosity on the diffuse patches: a fine solution or a closed form.
using RadiosityField = std::function<Rgb(int patch, double s, double t)>;

struct ErrorReport {
  Rgb channel;          // relative RMS per channel
  double combined = 0;  // sqrt(sum_c mean sq diff_c / 3) / (sum_c mean B_c / 3)
};

// Integrates on a midpoint grid of 2^sample_depth x 2^sample_depth points per patch, weighted by area.
// Patches where the reference is zero everywhere still count in the RMS (their error is absolute).
ErrorReport relative_rms_error(const Scene& scene, const RadiosityField& result, const RadiosityField& reference,
                               int sample_depth = 8);

RadiosityField field_of(const Solution& solution, bool interpolate);

// Lambert's closed form for a point on a plane under a one-sided uniform (Lambertian) parallelogram
// light: E = M * F with M = power / area and F the point-to-polygon form factor.
Rgb closed_form_irradiance(const Light& light, const Vec3& point, const Vec3& normal);

}  // namespace hmcrad
