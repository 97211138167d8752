#include "hmcrad/evaluate.hpp"

#include <array>
#include <cmath>

namespace hmcrad {

ErrorReport relative_rms_error(const Scene& scene, const RadiosityField& result, const RadiosityField& reference,
                               int sample_depth) {
  const int m = 1 << sample_depth;
  Rgb sq, mean;
  double area_total = 0;
  for (int p = 0; p < int(scene.patches.size()); ++p) {
    const double cell_area = scene.patches[p].shape.area() / double(m) / double(m);
    area_total += scene.patches[p].shape.area();
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        const double s = (i + 0.5) / m, t = (j + 0.5) / m;
        const Rgb ref = reference(p, s, t), d = result(p, s, t) - ref;
        sq += d * d * cell_area;
        mean += ref * cell_area;
      }
  }
  ErrorReport out;
  for (int c = 0; c < kChannels; ++c) out.channel[c] = mean[c] > 0 ? std::sqrt(sq[c] / area_total) / (mean[c] / area_total) : 0;
  out.combined = mean.sum() > 0 ? std::sqrt(sq.sum() / 3 / area_total) / (mean.sum() / 3 / area_total) : 0;
  return out;
}

RadiosityField field_of(const Solution& solution, bool interpolate) {
  return [&solution, interpolate](int patch, double s, double t) {
    return solution.radiosity(patch, s, t, interpolate);
  };
}

Rgb closed_form_irradiance(const Light& light, const Vec3& point, const Vec3& normal) {
  const Parallelogram& q = light.shape;
  const std::array<Vec3, 4> v = {q.origin, q.origin + q.edge_u, q.origin + q.edge_u + q.edge_v, q.origin + q.edge_v};
  // Lambert: F = 1/(2 pi) sum_i angle_i * (n . unit(r_i x r_{i+1})), vertices ordered so the light's
  // front faces the point; with the light's own winding the sum comes out negative, hence the abs below.
  double f = 0;
  for (int i = 0; i < 4; ++i) {
    const Vec3 a = normalize(v[i] - point), b = normalize(v[(i + 1) % 4] - point);
    const Vec3 c = cross(a, b);
    const double len = length(c);
    if (len <= 0) continue;
    f += std::atan2(len, dot(a, b)) * dot(normal, c / len);
  }
  f = std::abs(f) / (2 * kPi);
  // Only the light's front side emits: a point behind its plane gets nothing.
  if (dot(point - q.origin, q.normal()) <= 0) return {};
  return light.power * (f / q.area());
}

}  // namespace hmcrad
