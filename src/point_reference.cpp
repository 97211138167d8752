#include "hmcrad/point_reference.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <thread>

#include "hmcrad/parallel.hpp"
#include "hmcrad/transport.hpp"

namespace hmcrad {

namespace {

constexpr double kRouletteThroughput = 0.1;  // as the photon tracer's default weight threshold
constexpr int kMaxVertices = 1000;           // as the photon tracer's default path-length cap
constexpr double kSphereShare = 0.25;        // of continuation directions aimed at a glass sphere

// A uniform point on a shape: (s, t) uniform on the unit square, folded onto the triangle's half.
Vec3 uniform_point(const Shape& shape, double s, double t) {
  if (shape.is_triangle() && s + t > 1) {
    s = 1 - s;
    t = 1 - t;
  }
  return shape.point(s, t);
}

// Cosine-distributed direction about frame.n (pdf cos / pi): a uniform disc point lifted.
Vec3 cosine_direction(const Frame& frame, double u1, double u2) {
  const double r = std::sqrt(u1), phi = 2 * kPi * u2;
  return frame.to_world(Vec3(r * std::cos(phi), r * std::sin(phi), std::sqrt(std::max(0.0, 1 - u1))));
}

// Directions uniform in the cone a sphere subtends from x (x outside it): cos theta uniform in
// [cos theta_max, 1] about the axis towards the centre.
struct SphereCone {
  Vec3 axis;
  double cos_max = 1;
  bool valid = false;

  SphereCone(const Sphere& sphere, const Vec3& x) {
    const Vec3 to = sphere.centre - x;
    const double d2 = dot(to, to), r2 = sphere.radius * sphere.radius;
    if (!(d2 > r2)) return;
    axis = to / std::sqrt(d2);
    cos_max = std::sqrt(1 - r2 / d2);
    valid = cos_max < 1;
  }
  double pdf(const Vec3& dir) const { return valid && dot(dir, axis) >= cos_max ? 1 / (2 * kPi * (1 - cos_max)) : 0; }
  Vec3 sample(double u1, double u2) const {
    const double c = 1 - u1 * (1 - cos_max), sn = std::sqrt(std::max(0.0, 1 - c * c)), phi = 2 * kPi * u2;
    return Frame::from_normal(axis).to_world(Vec3(sn * std::cos(phi), sn * std::sin(phi), c));
  }
};

}  // namespace

PathTracer::PathTracer(const Scene& scene, const Geometry& geometry) : scene_(scene), geometry_(geometry) {
  double total = 0;
  for (const Light& l : scene.lights) total += l.power.sum();
  if (scene.lights.empty() || !(total > 0)) throw std::invalid_argument("PathTracer: the scene has no emitting light");
  double cumulative = 0;
  for (const Light& l : scene.lights) {
    cumulative += l.power.sum();
    light_cdf_.push_back(cumulative / total);
    light_probability_.push_back(l.power.sum() / total);
    light_normal_.push_back(l.shape.normal());
  }
  light_cdf_.back() = 1.0;
  for (const Patch& p : scene.patches) patch_frame_.push_back(Frame::from_normal(p.shape.normal()));
}

// Direct irradiance at x from one light point: Phi cos_x cos_y / (pi d^2 p_l), zero if occluded.
Rgb PathTracer::next_event(const Vec3& x, const Vec3& n, PhotonRng& rng) const {
  const double u = rng.uniform();
  const std::size_t l = std::min<std::size_t>(
      std::upper_bound(light_cdf_.begin(), light_cdf_.end(), u) - light_cdf_.begin(), light_cdf_.size() - 1);
  const Light& light = scene_.lights[l];
  const double s = rng.uniform(), t = rng.uniform();
  const Vec3 y = uniform_point(light.shape, s, t);
  const Vec3 d = y - x;
  const double d2 = dot(d, d), dist = std::sqrt(d2);
  const double cos_x = dot(d, n) / dist, cos_y = -dot(d, light_normal_[l]) / dist;
  if (cos_x <= 0 || cos_y <= 0) return {};
  const double offset = geometry_.ray_offset();
  const Vec3 origin = x + n * offset;
  // Anything nearer than the light (short of it by twice the offset) occludes, spheres included.
  const SurfaceHit blocker = geometry_.intersect(origin, y - origin, 0.0, 1.0 - 2 * offset / dist);
  if (blocker.kind != SurfaceKind::none) return {};
  return light.power * (cos_x * cos_y / (kPi * d2 * light_probability_[l]));
}

Rgb PathTracer::sample(int patch, const Vec3& point, PhotonRng& rng) const {
  const double offset = geometry_.ray_offset();
  Rgb estimate, throughput(1, 1, 1);
  Vec3 x = point;
  const Frame* frame = &patch_frame_[patch];
  bool through_glass = false;  // since the last diffuse vertex
  Vec3 dir;
  Vec3 origin;
  // Returns false when the chosen direction is below the surface (it carries nothing).
  auto diffuse_vertex = [&](const Frame& f, const Vec3& at) {
    estimate += throughput * next_event(at, f.n, rng);
    origin = at + f.n * offset;
    through_glass = false;
    const double u0 = rng.uniform(), u1 = rng.uniform(), u2 = rng.uniform();
    // One-sample mixture of the cosine density and the cones of the spheres x sees from outside
    // (kSphereShare, one cone chosen uniformly): the light seen in or through glass is found
    // kSphereShare / (the cone's cosine measure) times more often. The estimate L cos / pdf_mix stays
    // unbiased, as the cosine part covers the hemisphere; its factor cos / (pi pdf_mix) is 1 for pure
    // cosine sampling.
    std::vector<SphereCone> cones;
    for (const Sphere& sphere : scene_.spheres)
      if (SphereCone cone(sphere, at); cone.valid) cones.push_back(cone);
    if (cones.empty()) {
      dir = cosine_direction(f, u1, u2);
      return true;
    }
    const double share = kSphereShare / double(cones.size());
    if (u0 < kSphereShare) {
      dir = cones[std::min<std::size_t>(std::size_t(u0 / share), cones.size() - 1)].sample(u1, u2);
    } else {
      dir = cosine_direction(f, u1, u2);
    }
    const double cos = dot(dir, f.n);
    if (!(cos > 0)) return false;
    double pdf = (1 - kSphereShare) * cos / kPi;
    for (const SphereCone& cone : cones) pdf += share * cone.pdf(dir);
    throughput = throughput * (cos / (kPi * pdf));
    return true;
  };
  if (!diffuse_vertex(*frame, x)) return estimate;
  for (int vertex = 0; vertex < kMaxVertices; ++vertex) {
    const SurfaceHit hit = geometry_.intersect(origin, dir);
    const bool front = dot(dir, hit.normal) < 0;
    if (hit.kind == SurfaceKind::none) break;
    if (hit.kind == SurfaceKind::light) {
      if (through_glass && front) {
        const Light& light = scene_.lights[hit.index];
        estimate += throughput * light.power / light.shape.area();
      }
      break;
    }
    if (hit.kind == SurfaceKind::sphere) {
      // The photon tracer's dielectric: Fresnel chooses, the throughput is unchanged.
      const Sphere& sphere = scene_.spheres[hit.index];
      const double cos_out = -dot(dir, hit.normal);
      const bool entering = cos_out > 0;
      const Vec3 n = entering ? hit.normal : -hit.normal;
      const double eta_i = entering ? 1.0 : sphere.ior, eta_t = entering ? sphere.ior : 1.0;
      const double fresnel = fresnel_dielectric(std::abs(cos_out), eta_i, eta_t);
      Vec3 refracted;
      if (rng.uniform() < fresnel || !refract(dir, n, eta_i / eta_t, refracted)) {
        dir = reflect(dir, n);
        origin = hit.point + n * offset;
      } else {
        dir = refracted;
        origin = hit.point - n * offset;
      }
      through_glass = true;
    } else {  // a patch
      if (!front) break;
      throughput = throughput * scene_.patches[hit.index].reflectance;
      const double m = throughput.max();
      if (m < kRouletteThroughput) {
        const double q = m / kRouletteThroughput;
        if (!(rng.uniform() < q)) break;
        throughput = throughput / q;
      }
      if (!diffuse_vertex(patch_frame_[hit.index], hit.point)) break;
    }
  }
  return estimate;
}

PointEstimate PathTracer::estimate(int patch, const Vec3& point, std::uint64_t seed, std::uint64_t stream,
                                   std::uint64_t paths) const {
  // Welford's running mean and sum of squared deviations, per channel.
  Rgb mean, m2;
  for (std::uint64_t k = 0; k < paths; ++k) {
    PhotonRng rng(seed, (stream << 32) + k);
    const Rgb e = sample(patch, point, rng);
    const Rgb delta = e - mean;
    mean += delta / double(k + 1);
    m2 += delta * (e - mean);
  }
  PointEstimate out;
  out.irradiance = mean;
  out.paths = paths;
  if (paths > 1)
    for (int c = 0; c < kChannels; ++c) out.std_error[c] = std::sqrt(m2[c] / double(paths - 1) / double(paths));
  return out;
}

std::vector<AreaPoint> area_uniform_points(const Scene& scene, std::size_t count, std::uint64_t seed) {
  double total = 0;
  for (const Patch& p : scene.patches) total += p.shape.area();
  std::vector<AreaPoint> out;
  for (std::size_t k = 0; k < scene.patches.size(); ++k) {
    const Shape& shape = scene.patches[k].shape;
    const std::size_t n = std::max<std::size_t>(1, std::size_t(std::llround(double(count) * shape.area() / total)));
    PhotonRng rng(seed, k);
    for (std::size_t i = 0; i < n; ++i) {
      const double s = rng.uniform(), t = rng.uniform();
      out.push_back({{int(k), uniform_point(shape, s, t)}, shape.area() / double(n)});
    }
  }
  return out;
}

std::vector<PointEstimate> estimate_points(const PathTracer& tracer, const std::vector<ReferencePoint>& points,
                                           std::uint64_t seed, std::uint64_t paths, unsigned threads) {
  if (threads == 0) threads = std::max(1u, std::thread::hardware_concurrency());
  threads = std::min<unsigned>(threads, std::max<std::size_t>(1, points.size()));
  std::vector<PointEstimate> out(points.size());
  enable_ftz_daz();  // the tracer's mode, which the workers take from this thread
  parallel_for(points.size(), int(threads),
               [&](std::size_t i) { out[i] = tracer.estimate(points[i].patch, points[i].point, seed, i, paths); }, 1);
  return out;
}

}  // namespace hmcrad
