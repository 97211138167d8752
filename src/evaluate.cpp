#include "hmcrad/evaluate.hpp"

#include <array>
#include <cmath>

#include "hmcrad/errors.hpp"

namespace hmcrad {

ReferenceSamples::ReferenceSamples(const Scene& scene, const RadiosityField& reference, int depth)
    : scene_(scene), depth_(depth) {
  const int m = 1 << depth;
  for (int p = 0; p < int(scene.patches.size()); ++p) {
    const double cell_area = scene.patches[p].shape.area() / double(m) / double(m);
    area_ += scene.patches[p].shape.area();
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        values_.push_back(reference(p, (i + 0.5) / m, (j + 0.5) / m));
        mean_ += values_.back() * cell_area;
      }
  }
  mean_ = mean_ / area_;
}

ErrorReport ReferenceSamples::error(const RadiosityField& result) const {
  const int m = 1 << depth_;
  Rgb sq;
  std::size_t k = 0;
  for (int p = 0; p < int(scene_.patches.size()); ++p) {
    const double cell_area = scene_.patches[p].shape.area() / double(m) / double(m);
    for (int j = 0; j < m; ++j)
      for (int i = 0; i < m; ++i) {
        const Rgb d = result(p, (i + 0.5) / m, (j + 0.5) / m) - values_[k++];
        sq += d * d * cell_area;
      }
  }
  ErrorReport out;
  for (int c = 0; c < kChannels; ++c) out.channel[c] = mean_[c] > 0 ? std::sqrt(sq[c] / area_) / mean_[c] : 0;
  out.combined = mean_.sum() > 0 ? std::sqrt(sq.sum() / 3 / area_) / (mean_.sum() / 3) : 0;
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

namespace hmcrad {

void require_closed_form_exact(const Scene& scene, const std::string& path) {
  if (scene.patches.size() == 1 && scene.spheres.empty()) return;
  throw InputError(path + ": --reference closed-form is exact only for direct light (one patch, no sphere, as in "
                   "open-floor); this scene has " + std::to_string(scene.patches.size()) + " patches and " +
                   std::to_string(scene.spheres.size()) + " spheres: make a reference with 'hmcrad reference'");
}

RadiosityField closed_form_field(const Scene& scene) {
  return [&scene](int patch, double s, double t) {
    const Patch& p = scene.patches[patch];
    Rgb e;
    for (const Light& light : scene.lights) e += closed_form_irradiance(light, p.shape.point(s, t), p.shape.normal());
    return p.reflectance * e;
  };
}

}  // namespace hmcrad
