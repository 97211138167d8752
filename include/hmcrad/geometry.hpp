#pragma once
// The Embree scene built from a Scene: patches and lights as quads or triangles (whose hit (u, v) is the
// shape's own (s, t)), spheres analytic. Answers nearest-hit queries in terms of the scene's objects.
#include <cmath>
#include <limits>
#include <utility>
#include <memory>
#include <vector>

#include <embree3/rtcore.h>

#include "hmcrad/scene.hpp"

namespace hmcrad {

enum class SurfaceKind { none, patch, light, sphere };

struct SurfaceHit {
  SurfaceKind kind = SurfaceKind::none;
  int index = -1;        // into Scene::patches, ::lights or ::spheres
  double distance = std::numeric_limits<double>::infinity();
  double s = 0, t = 0;   // patch/light parameters (undefined for spheres)
  Vec3 point;
  Vec3 normal;           // unit geometric normal: the front side for patches and lights, outward for spheres
};

// How spheres are intersected. analytic (the default, measured fastest: bench_throughput) solves the
// sphere in double outside Embree and clips the Embree ray at the sphere's distance; user_geometry
// puts the spheres into the Embree scene as user primitives (one scene then holds every surface).
enum class SphereMode { analytic, user_geometry };

// What the photon tracer needs from a nearest-hit query, nothing derived: see Geometry::nearest.
struct NearestHit {
  SurfaceKind kind = SurfaceKind::none;
  int index = -1;       // into Scene::patches, ::lights or ::spheres
  double distance = std::numeric_limits<double>::infinity();
  double s = 0, t = 0;  // patches and lights: the shape's (s, t), not clamped (see ShapePlane)
};

// A patch's or light's plane, for recomputing a hit in double: Embree says which shape a ray hit, and
// the distance, point and (s, t) come from the ray and this plane, so they do not depend on which of
// Embree's kernels (SSE, AVX2, AVX-512: CPU types differ across a cluster) found the hit. The same
// formula serves parallelograms and triangles: point = origin + s edge_u + t edge_v.
struct ShapePlane {
  Vec3 origin, edge_u, edge_v, n;  // n = edge_u x edge_v (not normalised)
  double inv_nn = 0;               // 1 / |n|^2

  static ShapePlane of(const Shape& shape) {
    ShapePlane p{shape.origin, shape.edge_u, shape.edge_v, cross(shape.edge_u, shape.edge_v), 0};
    p.inv_nn = 1.0 / dot(p.n, p.n);
    return p;
  }
  // Solves origin + d dir = this->origin + s edge_u + t edge_v; false when the ray is parallel to
  // the plane (Embree then reported a grazing hit, and its own values stand).
  bool solve(const Vec3& o, const Vec3& dir, double& distance, double& s, double& t) const {
    const double denom = dot(dir, n);
    if (!(std::abs(denom) > 0.0)) return false;
    distance = dot(origin - o, n) / denom;
    const Vec3 q = o + dir * distance - origin;
    s = dot(cross(q, edge_v), n) * inv_nn;
    t = dot(cross(edge_u, q), n) * inv_nn;
    return true;
  }
};

// One ray as the tracer handed it to Embree (for the bare-Embree benchmark).
struct LoggedRay {
  float org[3], dir[3];
};

// Nearest root of |o + t d - c| = r in (tmin, tmax). The discriminant b^2 - a c is formed as
// a r^2 - |oc x d|^2 (the ray's perpendicular distance to the centre, no cancellation of two large
// terms, no division) and the roots from the stable quadratic form, so rays that start near the
// surface (after a reflection or refraction) keep their precision. Most rays miss: they leave at the
// discriminant test.
inline bool solve_sphere(const Vec3& centre, double radius, const Vec3& o, const Vec3& d, double tmin, double tmax,
                  double& t_hit) {
  const Vec3 oc = o - centre;
  const double a = dot(d, d);
  const Vec3 perp = cross(oc, d);
  const double disc = a * radius * radius - dot(perp, perp);
  if (disc < 0) return false;
  const double b = dot(oc, d);
  const double c = dot(oc, oc) - radius * radius;
  const double q = -b - std::copysign(std::sqrt(disc), b);
  if (q == 0) return false;
  double t0 = c / q, t1 = q / a;
  if (t0 > t1) std::swap(t0, t1);
  if (t0 > tmin && t0 < tmax) { t_hit = t0; return true; }
  if (t1 > tmin && t1 < tmax) { t_hit = t1; return true; }
  return false;
}

// An Embree ray-hit record for origin + d*dir, d in (tmin, tmax), that hits every geometry (Debian's
// Embree has ray masks compiled in: all bits set means "hit everything").
inline RTCRayHit embree_ray(const Vec3& origin, const Vec3& dir, double tmin, double tmax) {
  RTCRayHit rh;
  rh.ray.org_x = static_cast<float>(origin.x);
  rh.ray.org_y = static_cast<float>(origin.y);
  rh.ray.org_z = static_cast<float>(origin.z);
  rh.ray.dir_x = static_cast<float>(dir.x);
  rh.ray.dir_y = static_cast<float>(dir.y);
  rh.ray.dir_z = static_cast<float>(dir.z);
  rh.ray.tnear = static_cast<float>(tmin);
  rh.ray.tfar = static_cast<float>(tmax);
  rh.ray.time = 0;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

class Geometry {
 public:
  explicit Geometry(const Scene& scene) : Geometry(scene, SphereMode::analytic) {}
  Geometry(const Scene& scene, SphereMode sphere_mode);
  ~Geometry();
  Geometry(const Geometry&) = delete;
  Geometry& operator=(const Geometry&) = delete;

  // Nearest hit along origin + d*dir for d in (tmin, tmax); dir need not be normalised.
  SurfaceHit intersect(const Vec3& origin, const Vec3& dir, double tmin = 0.0,
                       double tmax = std::numeric_limits<double>::infinity()) const;

  // The tracer's hot path (one call per ray, inline): the nearest hit along origin + d*dir for d > 0,
  // the same surface and distance as intersect() finds, without the point and normal (the caller has
  // per-surface data and derives what it needs).
  NearestHit nearest(const Vec3& origin, const Vec3& dir) const;

  RTCScene embree_scene() const { return scene_; }  // for the bare-Embree benchmark
  RTCDevice embree_device() const { return device_; }

  // Distance a new ray's origin is moved off the surface it leaves (along the normal of the side it
  // leaves into): a few hundred float ulps of the scene's largest coordinate, so Embree's single
  // precision never re-hits the surface just left, yet far below any feature of the scene.
  double ray_offset() const { return ray_offset_; }

  // Benchmark hook: while set, every intersect() appends its ray to *log (not thread-safe; one rank is
  // one thread). nullptr switches logging off.
  void set_ray_log(std::vector<LoggedRay>* log) const { ray_log_ = log; }

 private:
  SurfaceHit intersect_analytic_spheres(const Vec3& origin, const Vec3& dir, double tmin, double tmax) const;
  void log_ray(const Vec3& origin, const Vec3& dir) const;
  // One Embree mesh of the shapes of one ShapeKind among `all` (a kind's patches or lights).
  void add_shapes(const std::vector<Parallelogram>& all, SurfaceKind kind, ShapeKind shape);
  int scene_index(unsigned geom, unsigned prim) const {
    const int* table = index_table_[geom];
    return table ? table[prim] : static_cast<int>(prim);
  }
  void add_spheres();

  const Scene& source_;
  SphereMode sphere_mode_ = SphereMode::analytic;
  double ray_offset_ = 1e-5;
  mutable std::vector<LoggedRay>* ray_log_ = nullptr;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  const Sphere* analytic_spheres_ = nullptr;  // the scene's spheres when solved outside Embree, else none
  std::size_t analytic_sphere_count_ = 0;
  std::vector<SurfaceKind> kind_of_geom_;      // by Embree geomID
  std::vector<ShapePlane> patch_plane_, light_plane_;  // by index, for the hits recomputed in double
  std::vector<std::vector<int>> index_of_geom_;  // by geomID: scene index of each primID (empty: identity)
  std::vector<const int*> index_table_;        // by geomID: index_of_geom_'s data, nullptr for identity
  struct Lookup;  // per-surface normals
  std::unique_ptr<Lookup> lookup_;
};

inline NearestHit Geometry::nearest(const Vec3& origin, const Vec3& dir) const {
  if (ray_log_) log_ray(origin, dir);
  NearestHit hit;
  // The spheres first: a hit clips the Embree ray (as in intersect()).
  double tmax = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < analytic_sphere_count_; ++i) {
    double t;
    if (solve_sphere(analytic_spheres_[i].centre, analytic_spheres_[i].radius, origin, dir, 0.0, tmax, t)) {
      tmax = t;
      hit.kind = SurfaceKind::sphere;
      hit.index = static_cast<int>(i);
      hit.distance = t;
    }
  }
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh = embree_ray(origin, dir, 0.0, tmax);
  rtcIntersect1(scene_, &context, &rh);
  if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
    hit.kind = kind_of_geom_[rh.hit.geomID];
    hit.index = scene_index(rh.hit.geomID, rh.hit.primID);
    // Only which shape was hit comes from Embree; the rest is recomputed in double (ShapePlane).
    const ShapePlane* plane = hit.kind == SurfaceKind::patch   ? &patch_plane_[std::size_t(hit.index)]
                              : hit.kind == SurfaceKind::light ? &light_plane_[std::size_t(hit.index)]
                                                               : nullptr;
    if (!plane || !plane->solve(origin, dir, hit.distance, hit.s, hit.t)) {
      hit.distance = rh.ray.tfar;
      hit.s = rh.hit.u;
      hit.t = rh.hit.v;
    }
  }
  return hit;
}

// Enable flush-to-zero and denormals-are-zero, as Embree asks, in the calling thread.
void enable_ftz_daz();

}  // namespace hmcrad
