#include "hmcrad/render.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "hmcrad/errors.hpp"
#include "hmcrad/random.hpp"
#include "hmcrad/transport.hpp"

namespace hmcrad {

namespace {

// A branch through glass carrying less than this fraction of the eye ray's radiance is dropped: the
// ~4% internal reflections of a clear sphere would otherwise multiply rays for no visible change.
constexpr double kMinThroughput = 1e-3;
// Half the width of a drawn leaf edge, in pixels, and how dark the edge is drawn.
constexpr double kEdgeHalfWidth = 0.5;
constexpr double kEdgeDarkening = 0.8;
constexpr std::uint64_t kSamplerSeed = 0x68726e64;  // any constant: sample positions per pixel are fixed

struct Bounds {
  Vec3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  void grow(const Vec3& p) {
    lo = {std::min(lo.x, p.x), std::min(lo.y, p.y), std::min(lo.z, p.z)};
    hi = {std::max(hi.x, p.x), std::max(hi.y, p.y), std::max(hi.z, p.z)};
  }
  void grow(const Parallelogram& q) {
    grow(q.origin);
    grow(q.origin + q.edge_u);
    grow(q.origin + q.edge_v);
    grow(q.origin + q.edge_u + q.edge_v);
  }
};

// The dual basis of a parallelogram's edges: s = dot(p - origin, du), t = dot(p - origin, dv) for p
// in its plane, whatever the angle between the edges.
void dual_basis(const Parallelogram& q, Vec3& du, Vec3& dv) {
  const double a = dot(q.edge_u, q.edge_u), b = dot(q.edge_u, q.edge_v), c = dot(q.edge_v, q.edge_v);
  const double det = a * c - b * b;
  du = (q.edge_u * c - q.edge_v * b) / det;
  dv = (q.edge_v * a - q.edge_u * b) / det;
}

// Where origin + tau * dir meets the plane through `point` with normal `n` (`point` when parallel).
Vec3 on_plane(const Vec3& origin, const Vec3& dir, const Vec3& point, const Vec3& n) {
  const double denom = dot(dir, n);
  if (std::abs(denom) < 1e-300) return point;
  return origin + dir * (dot(point - origin, n) / denom);
}

// Sample positions in the unit pixel: a jittered k x k grid when spp is a square, else N-rooks (one
// sample per row and per column of an spp x spp grid), so both axes are stratified either way.
std::vector<std::array<double, 2>> pixel_samples(int spp, PhotonRng& rng) {
  std::vector<std::array<double, 2>> out(spp);
  const int k = static_cast<int>(std::lround(std::sqrt(double(spp))));
  if (k * k == spp) {
    for (int j = 0; j < k; ++j)
      for (int i = 0; i < k; ++i) out[j * k + i] = {(i + rng.uniform()) / k, (j + rng.uniform()) / k};
    return out;
  }
  std::vector<int> column(spp);
  for (int i = 0; i < spp; ++i) column[i] = i;
  for (int i = spp - 1; i > 0; --i)
    std::swap(column[i], column[std::min(i, static_cast<int>(rng.uniform() * (i + 1)))]);
  for (int i = 0; i < spp; ++i) out[i] = {(i + rng.uniform()) / spp, (column[i] + rng.uniform()) / spp};
  return out;
}

}  // namespace

// ---- camera ---------------------------------------------------------------------------------------

Camera default_camera(const Scene& scene) {
  Bounds b;
  for (const Patch& p : scene.patches) b.grow(p.shape);
  for (const Light& l : scene.lights) b.grow(l.shape);
  for (const Sphere& s : scene.spheres) {
    b.grow(s.centre - Vec3(s.radius, s.radius, s.radius));
    b.grow(s.centre + Vec3(s.radius, s.radius, s.radius));
  }
  Camera c;
  c.vfov_degrees = 45;
  c.width = 640;
  c.height = 512;
  if (b.lo.x > b.hi.x) return c;  // nothing to look at
  const Vec3 centre = (b.lo + b.hi) * 0.5;
  const double radius = std::max(0.5 * length(b.hi - b.lo), 1e-3);
  const double distance = radius / std::sin(0.5 * c.vfov_degrees * kPi / 180);
  c.look_at = centre;
  c.eye = centre + Vec3(0, 0.5, 0.866) * distance;  // 30 degrees up: under ceiling lights
  c.up = {0, 1, 0};
  return c;
}

PinholeCamera::PinholeCamera(const Camera& camera, int width, int height)
    : eye_(camera.eye), width_(width), height_(height) {
  if (width <= 0 || height <= 0) throw InputError("camera: image size must be positive");
  if (!(camera.vfov_degrees > 0 && camera.vfov_degrees < 180))
    throw InputError("camera: the vertical field of view must be between 0 and 180 degrees");
  const Vec3 view = camera.look_at - camera.eye;
  if (!(length(view) > 0)) throw InputError("camera: eye and look_at are the same point");
  forward_ = normalize(view);
  const Vec3 side = cross(forward_, camera.up);
  if (!(length(side) > 1e-9 * length(camera.up))) throw InputError("camera: up is parallel to the view direction");
  // Square pixels: one pixel step spans the same angle-plane distance in x and y.
  const double pixel = 2 * std::tan(0.5 * camera.vfov_degrees * kPi / 180) / height;
  right_ = normalize(side) * pixel;
  down_ = -normalize(cross(side, forward_)) * pixel;
}

Ray PinholeCamera::generate_ray(double film_x, double film_y) const {
  Ray r;
  r.origin = eye_;
  r.dir = forward_ + right_ * (film_x - 0.5 * width_) + down_ * (film_y - 0.5 * height_);
  r.has_differentials = true;
  r.ddir_dx = right_;
  r.ddir_dy = down_;
  return r;
}

// ---- integrator -----------------------------------------------------------------------------------

RadiosityIntegrator::RadiosityIntegrator(const Solution& solution, const Geometry& geometry,
                                         const RenderOptions& options)
    : solution_(solution), geometry_(geometry), options_(options) {}

Rgb RadiosityIntegrator::radiance(const Ray& ray, int depth, double throughput) const {
  const SurfaceHit hit = geometry_.intersect(ray.origin, ray.dir);
  switch (hit.kind) {
    case SurfaceKind::none:
      return {};
    case SurfaceKind::patch: {
      if (dot(ray.dir, hit.normal) >= 0) return {};  // back side: no solution there
      const Rgb l = diffuse(hit);
      if (!options_.show_mesh || !ray.has_differentials) return l;
      return l * (1.0 - kEdgeDarkening * mesh_coverage(hit, ray));
    }
    case SurfaceKind::light:
      return light(hit, ray.dir);
    case SurfaceKind::sphere:
      return glass(hit, ray, depth, throughput);
  }
  return {};
}

Rgb RadiosityIntegrator::diffuse(const SurfaceHit& hit) const {
  return solution_.radiosity(hit.index, hit.s, hit.t, options_.interpolate) / kPi;
}

Rgb RadiosityIntegrator::light(const SurfaceHit& hit, const Vec3& dir) const {
  if (dot(dir, hit.normal) >= 0) return {};  // one-sided emitter
  const Light& l = solution_.scene().lights[hit.index];
  return l.power / (l.shape.area() * kPi);
}

// Both branches, each weighted by its Fresnel fraction: a deterministic split rather than the
// tracer's random choice, so the glass is noise-free. Radiance crossing into glass is scaled by
// (eta_t / eta_i)^2 and back by the inverse; every path through the convex sphere leaves it again, so
// the factors cancel and are left out.
Rgb RadiosityIntegrator::glass(const SurfaceHit& hit, const Ray& ray, int depth, double throughput) const {
  if (depth >= options_.max_specular_depth) return {};
  const double ior = solution_.scene().spheres[hit.index].ior;
  const Vec3 d = normalize(ray.dir);
  const double cos_out = -dot(d, hit.normal);
  const bool entering = cos_out > 0;
  const Vec3 n = entering ? hit.normal : -hit.normal;  // faces the incident side
  const double eta_i = entering ? 1.0 : ior, eta_t = entering ? ior : 1.0;
  Vec3 refracted;
  const bool transmits = refract(d, n, eta_i / eta_t, refracted);
  const double f = transmits ? fresnel_dielectric(std::abs(cos_out), eta_i, eta_t) : 1.0;
  const double offset = geometry_.ray_offset();
  Rgb l;
  if (f * throughput > kMinThroughput)
    l += radiance(Ray{hit.point + n * offset, reflect(d, n)}, depth + 1, throughput * f) * f;
  if (transmits && (1 - f) * throughput > kMinThroughput)
    l += radiance(Ray{hit.point - n * offset, refracted}, depth + 1, throughput * (1 - f)) * (1 - f);
  return l;
}

// 1 when the hit lies within kEdgeHalfWidth pixels of its leaf's boundary, else 0 (supersampling
// turns this into a smooth line). The distance in pixels is the distance in s (or t) divided by how
// fast s changes per pixel, found by meeting the neighbouring pixels' rays with the patch's plane.
double RadiosityIntegrator::mesh_coverage(const SurfaceHit& hit, const Ray& ray) const {
  const Parallelogram& q = solution_.scene().patches[hit.index].shape;
  const PatchTriangulation& tri = solution_.triangulation(hit.index);
  const Leaf& leaf = tri.leaves()[tri.locate_leaf(hit.s, hit.t)];
  const double size = std::ldexp(1.0, -leaf.depth);
  const double s0 = leaf.ix * size, t0 = leaf.iy * size;

  Vec3 du, dv;
  dual_basis(q, du, dv);
  const Vec3 px = on_plane(ray.origin, ray.dir + ray.ddir_dx, hit.point, hit.normal) - hit.point;
  const Vec3 py = on_plane(ray.origin, ray.dir + ray.ddir_dy, hit.point, hit.normal) - hit.point;
  const double grad_s = std::hypot(dot(px, du), dot(py, du));
  const double grad_t = std::hypot(dot(px, dv), dot(py, dv));
  auto pixels_to_edge = [](double x, double lo, double size_, double grad) {
    const double d = std::min(x - lo, lo + size_ - x);
    return grad > 0 ? d / grad : 1e300;
  };
  double d;
  if (leaf.cell == Cell::square) {
    d = std::min(pixels_to_edge(hit.s, s0, size, grad_s), pixels_to_edge(hit.t, t0, size, grad_t));
  } else {
    // A triangle leaf: its two legs are an s-line and a t-line of its square, its third edge an
    // s + t line; the leaf's own coordinates (a, b) measure the distances to them.
    Node cell;
    cell.depth = leaf.depth, cell.ix = leaf.ix, cell.iy = leaf.iy, cell.cell = leaf.cell;
    double a, b;
    cell.local(hit.s, hit.t, a, b);
    const double grad_st = std::hypot(dot(px, du + dv), dot(py, du + dv));
    auto pixels = [](double distance, double grad) { return grad > 0 ? distance / grad : 1e300; };
    d = std::min({pixels(a * size, grad_s), pixels(b * size, grad_t), pixels((1 - a - b) * size, grad_st)});
  }
  return d < kEdgeHalfWidth ? 1.0 : 0.0;
}

// ---- the render loop ------------------------------------------------------------------------------

Image render(const Solution& solution, const Camera& camera, const RenderOptions& options, RenderStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  const int width = options.width > 0 ? options.width : camera.width;
  const int height = options.height > 0 ? options.height : camera.height;
  const PinholeCamera cam(camera, width, height);
  if (options.spp < 1) throw InputError("render: samples per pixel must be at least 1");
  const Geometry geometry(solution.scene());
  const RadiosityIntegrator integrator(solution, geometry, options);

  Image image(width, height);
  std::atomic<int> next_row{0};
  auto work = [&] {
    enable_ftz_daz();
    for (int y; (y = next_row.fetch_add(1)) < height;) {
      for (int x = 0; x < width; ++x) {
        PhotonRng rng(kSamplerSeed, std::uint64_t(y) * std::uint64_t(width) + std::uint64_t(x));
        Rgb sum;
        for (const auto& u : pixel_samples(options.spp, rng))
          sum += integrator.radiance(cam.generate_ray(x + u[0], y + u[1]));
        image.set(x, y, sum / options.spp);  // box filter
      }
    }
  };
  const int threads = options.threads > 0 ? options.threads
                                          : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(work);
  work();
  for (std::thread& t : pool) t.join();

  if (stats) {
    stats->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    stats->samples = std::uint64_t(width) * height * options.spp;
  }
  return image;
}

}  // namespace hmcrad
