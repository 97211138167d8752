#include "hmcrad/evaluate.hpp"

#include <array>
#include <cmath>

#include "hmcrad/errors.hpp"

namespace hmcrad {

namespace {

// The 4^depth sample points of a patch, each standing for 4^-depth of its area: the midpoints of the
// 2^depth x 2^depth square cells, or for a triangle the centroids of the 4^depth triangle cells of its
// depth-`depth` subdivision (docs/triangle-elements.md): upright cells (i, j), i + j <= m - 1, and flipped
// ones, i + j <= m - 2. Either way a piecewise-constant answer no deeper than `depth` is integrated exactly.
template <class F>
void for_each_sample(const Shape& shape, int depth, F&& f) {
  const int m = 1 << depth;
  for (int j = 0; j < m; ++j)
    for (int i = 0; i < m; ++i) {
      if (!shape.is_triangle()) {
        f((i + 0.5) / m, (j + 0.5) / m);
        continue;
      }
      if (i + j <= m - 1) f((i + 1.0 / 3) / m, (j + 1.0 / 3) / m);
      if (i + j <= m - 2) f((i + 2.0 / 3) / m, (j + 2.0 / 3) / m);
    }
}

}  // namespace

ReferenceSamples::ReferenceSamples(const Scene& scene, const RadiosityField& reference, int depth)
    : scene_(scene), depth_(depth) {
  const int m = 1 << depth;
  for (int p = 0; p < int(scene.patches.size()); ++p) {
    const double cell_area = scene.patches[p].shape.area() / double(m) / double(m);
    area_ += scene.patches[p].shape.area();
    for_each_sample(scene.patches[p].shape, depth, [&](double s, double t) {
      values_.push_back(reference(p, s, t));
      mean_ += values_.back() * cell_area;
    });
  }
  mean_ = mean_ / area_;
}

ErrorReport ReferenceSamples::error(const RadiosityField& result) const {
  const int m = 1 << depth_;
  Rgb sq;
  std::size_t k = 0;
  for (int p = 0; p < int(scene_.patches.size()); ++p) {
    const double cell_area = scene_.patches[p].shape.area() / double(m) / double(m);
    for_each_sample(scene_.patches[p].shape, depth_, [&](double s, double t) {
      const Rgb d = result(p, s, t) - values_[k++];
      sq += d * d * cell_area;
    });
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
  // The light's polygon in its own winding: four corners, or three for a triangle.
  const std::array<Vec3, 4> v = {q.origin, q.origin + q.edge_u,
                                 q.is_triangle() ? q.origin + q.edge_v : q.origin + q.edge_u + q.edge_v, q.origin + q.edge_v};
  const int corners = q.is_triangle() ? 3 : 4;
  // Lambert: F = 1/(2 pi) sum_i angle_i * (n . unit(r_i x r_{i+1})), vertices ordered so the light's
  // front faces the point; with the light's own winding the sum comes out negative, hence the abs below.
  double f = 0;
  for (int i = 0; i < corners; ++i) {
    const Vec3 a = normalize(v[i] - point), b = normalize(v[(i + 1) % corners] - point);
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
  // Light reaches a surface only straight from the lights when no surface can see another: every
  // patch in one plane, facing the same way, and no sphere to bend light back.
  bool one_plane = !scene.patches.empty();
  if (one_plane) {
    const Vec3 n = scene.patches[0].shape.normal();
    const double d = dot(n, scene.patches[0].shape.origin);
    for (const Patch& p : scene.patches) {
      const double size = length(p.shape.edge_u) + length(p.shape.edge_v);
      one_plane = one_plane && dot(p.shape.normal(), n) > 1 - 1e-6 && std::abs(dot(n, p.shape.origin) - d) <= 1e-6 * size &&
                  std::abs(dot(n, p.shape.point(1, 1)) - d) <= 1e-6 * size;
    }
  }
  if (one_plane && scene.spheres.empty()) return;
  throw InputError(path + ": --reference closed-form is exact only for direct light (every patch in one plane, no "
                   "sphere, as in open-floor); this scene's surfaces light each other: make a reference with "
                   "'hmcrad reference'");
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
