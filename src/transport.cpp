#include "hmcrad/transport.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace hmcrad {

void TraceStats::merge(const TraceStats& o) {
  photons += o.photons;
  rays += o.rays;
  diffuse_hits += o.diffuse_hits;
  capped_photons += o.capped_photons;
  escaped_photons += o.escaped_photons;
  roulette_kills += o.roulette_kills;
  emitted += o.emitted;
  absorbed_surfaces += o.absorbed_surfaces;
  absorbed_lights += o.absorbed_lights;
  escaped += o.escaped;
  capped += o.capped;
}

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

// ---- sampling ---------------------------------------------------------------------------------------

namespace {

// Cosine-weighted direction about a frame's normal (Malley's method): a uniform point (x, y) on the unit disc,
// lifted to the hemisphere as (x, y, sqrt(1 - x^2 - y^2)). The disc point comes from rejection on the
// square (on average 4/pi pairs of numbers) rather than from sqrt(u1) and (cos, sin)(2 pi u2): the
// sincos call alone was ~15% of the tracer's time.
Vec3 sample_cosine(const Frame& frame, PhotonRng& rng) {
  double x, y, r2;
  do {
    x = 2.0 * rng.uniform() - 1.0;
    y = 2.0 * rng.uniform() - 1.0;
    r2 = x * x + y * y;
  } while (r2 >= 1.0);
  return frame.to_world(Vec3(x, y, std::sqrt(1.0 - r2)));
}

}  // namespace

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
  // The frames are fixed per surface: building one per bounce put a division on every photon's path.
  for (const Patch& p : scene.patches) patch_frame_.push_back(Frame::from_normal(p.shape.normal()));
  for (const Light& l : scene.lights) light_frame_.push_back(Frame::from_normal(l.shape.normal()));
  for (Rgb& w : emission_weight_) w = w / s_max;
  watts_per_weight_ = s_max;
}

void Tracer::trace(std::uint64_t index, HitSink& sink, TraceStats& stats) const {
  const RunSettings& settings = scene_.settings;
  const double offset = geometry_.ray_offset();
  PhotonRng rng(seed_, index);
  ++stats.photons;

  // Emission: a light by power, a uniform point on it, a cosine-distributed direction about its front.
  const double u_light = rng.uniform();
  const std::size_t light = std::min<std::size_t>(
      std::upper_bound(light_cdf_.begin(), light_cdf_.end(), u_light) - light_cdf_.begin(), light_cdf_.size() - 1);
  const Parallelogram& emitter = scene_.lights[light].shape;
  const double s0 = rng.uniform(), t0 = rng.uniform();
  const Vec3 n_light = light_frame_[light].n;
  Vec3 dir = sample_cosine(light_frame_[light], rng);
  Vec3 origin = emitter.point(s0, t0) + n_light * offset;
  Rgb w = emission_weight_[light];
  stats.emitted += w;

  for (int bounces = 0;; ) {
    const SurfaceHit hit = geometry_.intersect(origin, dir);
    ++stats.rays;

    switch (hit.kind) {
      case SurfaceKind::none:
        stats.escaped += w;
        ++stats.escaped_photons;
        return;
      case SurfaceKind::light:  // emitters absorb on both sides
        stats.absorbed_lights += w;
        return;
      case SurfaceKind::patch: {
        // A patch's back side is never seen from inside a closed room; an open scene's photon arriving
        // there is absorbed and not tallied (patches tally their front side only).
        if (dot(dir, hit.normal) >= 0) {
          stats.absorbed_surfaces += w;
          return;
        }
        const Patch& patch = scene_.patches[hit.index];
        sink.record(Hit{hit.index, hit.s, hit.t, w});
        ++stats.diffuse_hits;
        if (settings.absorption == Absorption::pattanaik) {
          // Reflect with probability p = mean reflectance, compensating the weight by rho / p. The
          // absorbed tally gets the matching estimator w (1 - rho) / (1 - p): its expectation is the
          // absorbed w (1 - rho) per channel, so the bookkeeping balances in expectation. (Adding
          // just w, as for grey surfaces where the two agree, would over-count coloured channels:
          // E = w (1 - p) + w rho != w.)
          const double p = patch.reflectance.mean();
          if (!(rng.uniform() < p)) {
            stats.absorbed_surfaces += w * (Rgb(1, 1, 1) - patch.reflectance) / (1 - p);
            return;
          }
          w = w * patch.reflectance / p;
        } else {
          // Suppressed absorption: the photon always survives carrying the reflected fraction.
          stats.absorbed_surfaces += w - w * patch.reflectance;
          w = w * patch.reflectance;
        }
        dir = sample_cosine(patch_frame_[hit.index], rng);
        origin = hit.point + hit.normal * offset;
        break;
      }
      case SurfaceKind::sphere: {
        // Smooth dielectric: Fresnel picks reflection or refraction; the weight is unchanged because
        // the choice probability equals the reflected (or transmitted) fraction.
        const double ior = scene_.spheres[hit.index].ior;
        const double cos_out = -dot(dir, hit.normal);
        const bool entering = cos_out > 0;
        const Vec3 n = entering ? hit.normal : -hit.normal;  // faces the incident side
        const double eta_i = entering ? 1.0 : ior, eta_t = entering ? ior : 1.0;
        const double fresnel = fresnel_dielectric(std::abs(cos_out), eta_i, eta_t);
        Vec3 refracted;
        if (rng.uniform() < fresnel || !refract(dir, n, eta_i / eta_t, refracted)) {
          dir = reflect(dir, n);
          origin = hit.point + n * offset;
        } else {
          dir = refracted;
          origin = hit.point - n * offset;
        }
        break;
      }
    }

    if (settings.roulette) {
      const double m = w.max();
      if (m < settings.roulette_weight) {
        const double q = m / settings.roulette_weight;  // survival probability
        if (!(rng.uniform() < q)) {
          ++stats.roulette_kills;  // its weight goes nowhere: survivors' w / q carry it in expectation
          return;
        }
        w = w / q;
      }
    }
    if (++bounces >= settings.max_path_length) {
      stats.capped += w;
      ++stats.capped_photons;
      return;
    }
  }
}

}  // namespace hmcrad
