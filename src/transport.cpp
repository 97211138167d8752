#include "hmcrad/transport.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>


namespace hmcrad {

// ---- dielectric interface -------------------------------------------------------------------------

// Unpolarised Fresnel reflectance of a smooth dielectric interface: the mean of the s- and
// p-polarised amplitude ratios squared. cos_i is measured on the incident side (>= 0); returns 1 on
// total internal reflection.
double fresnel_dielectric(double cos_i, double eta_i, double eta_t) {
  cos_i = std::clamp(cos_i, 0.0, 1.0);
  const double sin_i = std::sqrt(std::max(0.0, 1.0 - cos_i * cos_i));
  const double sin_t = eta_i / eta_t * sin_i;  // Snell's law
  if (sin_t >= 1.0) return 1.0;
  const double cos_t = std::sqrt(std::max(0.0, 1.0 - sin_t * sin_t));
  const double r_s = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
  const double r_p = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
  return 0.5 * (r_s * r_s + r_p * r_p);
}

// Snell's law in vector form, eta_ratio = eta_i / eta_t; n faces the incident side (dot(d, n) < 0).
bool refract(const Vec3& d, const Vec3& n, double eta_ratio, Vec3& out) {
  const double cos_i = -dot(d, n);
  const double sin2_t = eta_ratio * eta_ratio * std::max(0.0, 1.0 - cos_i * cos_i);
  if (sin2_t >= 1.0) return false;  // total internal reflection
  const double cos_t = std::sqrt(1.0 - sin2_t);
  out = d * eta_ratio + n * (eta_ratio * cos_i - cos_t);
  return true;
}

Vec3 reflect(const Vec3& d, const Vec3& n) { return d - n * (2.0 * dot(d, n)); }

// ---- tracer -------------------------------------------------------------------------------------------

Tracer::Tracer(const Scene& scene, const Geometry& geometry)
    : scene_(scene), geometry_(geometry), seed_(scene.settings.seed) {
  double total = 0;
  for (const Light& l : scene.lights) total += l.power.sum();
  if (scene.lights.empty() || !(total > 0)) throw std::invalid_argument("Tracer: the scene has no emitting light");

  // Photons of light L carry power_L / p_L = power_L * P_total / P_L_sum per photon (times 1/N);
  // dividing by the largest such channel value S makes every emission weight <= 1.
  double cumulative = 0, s_max = 0;
  for (const Light& l : scene.lights) {
    const double p_sum = l.power.sum();
    cumulative += p_sum;
    light_cdf_.push_back(cumulative / total);
    const Rgb flux = p_sum > 0 ? l.power * (total / p_sum) : Rgb{};
    emission_weight_.push_back(flux);
    s_max = std::max(s_max, flux.max());
  }
  light_cdf_.back() = 1.0;
  // Everything a bounce needs about its patch, in one place: the frame is fixed per surface (building
  // one per bounce put a division on every photon's path).
  for (const Patch& p : scene.patches)
    patch_data_.push_back({Frame::from_normal(p.shape.normal()), p.shape, p.reflectance, p.reflectance.mean()});
  for (const Light& l : scene.lights) light_frame_.push_back(Frame::from_normal(l.shape.normal()));
  for (Rgb& w : emission_weight_) w = w / s_max;
  watts_per_weight_ = s_max;
}

}  // namespace hmcrad
