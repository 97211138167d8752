#include "hmcrad/geometry.hpp"

#include <xmmintrin.h>

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <stdexcept>
#include <string>

// Geometry choices (measured on this machine, see bench_throughput and docs/performance.md):
// - Parallelogram patches and lights are RTC_GEOMETRY_TYPE_QUAD meshes, one mesh per kind. Quads beat
//   triangle pairs by ~1.5x in Embree 3 and their hit (u, v) is the patch's own (s, t), so no
//   barycentric conversion is needed. Triangle patches and lights are RTC_GEOMETRY_TYPE_TRIANGLE meshes
//   with vertices (origin, origin + edge_u, origin + edge_v), whose barycentric hit (u, v) is again the
//   triangle's (s, t). A mesh's primID is the index into the scene's vector when the kind has only one
//   shape (no lookup on the hot path), else it goes through the mesh's index table.
// - Spheres are analytic and exact (no tessellation facets in the caustic). By default they are solved
//   in double outside Embree, before it, and the Embree ray's tfar is clipped at the sphere: on scene1
//   that traced 8.1 Mrays/s against 7.0 for the same sphere as Embree user geometry (whose callback is
//   entered for every ray crossing the sphere's box). With a handful of spheres per scene the loop over
//   them is cheaper than Embree's user-primitive dispatch; SphereMode::user_geometry stays for
//   comparison and for scenes with many spheres.
// - The scene is built with RTC_SCENE_FLAG_ROBUST: shared quad edges (room corners, the occluder on
//   the floor) must be watertight, or photons would leak out of the closed room.

namespace hmcrad {

struct Geometry::Lookup {
  std::vector<Vec3> patch_normal, light_normal;
};

namespace {

constexpr unsigned kInvalid = RTC_INVALID_GEOMETRY_ID;

// Embree's own words for its last error on this thread (its error codes alone say little).
thread_local std::string t_embree_message;

void embree_error(void* /*user*/, RTCError /*code*/, const char* message) noexcept {
  // Embree calls this from C; it must not throw. Geometry checks rtcGetDeviceError after building.
  try {
    t_embree_message = message ? message : "";
  } catch (...) {
    t_embree_message.clear();
  }
}

void check(RTCDevice device, const char* what) {
  const RTCError e = rtcGetDeviceError(device);
  if (e == RTC_ERROR_NONE) return;
  const std::string message = t_embree_message.empty() ? "" : ": " + t_embree_message;
  t_embree_message.clear();
  throw std::runtime_error("Embree error " + std::to_string(e) + " in " + what + message);
}

void sphere_bounds(const RTCBoundsFunctionArguments* args) {
  const auto* spheres = static_cast<const std::vector<Sphere>*>(args->geometryUserPtr);
  const Sphere& s = (*spheres)[args->primID];
  auto lo = [](double x) { return std::nextafter(static_cast<float>(x), -FLT_MAX); };
  auto hi = [](double x) { return std::nextafter(static_cast<float>(x), FLT_MAX); };
  RTCBounds* b = args->bounds_o;
  b->lower_x = lo(s.centre.x - s.radius);
  b->lower_y = lo(s.centre.y - s.radius);
  b->lower_z = lo(s.centre.z - s.radius);
  b->upper_x = hi(s.centre.x + s.radius);
  b->upper_y = hi(s.centre.y + s.radius);
  b->upper_z = hi(s.centre.z + s.radius);
}

void sphere_intersect(const RTCIntersectFunctionNArguments* args) {
  const auto* spheres = static_cast<const std::vector<Sphere>*>(args->geometryUserPtr);
  const Sphere& s = (*spheres)[args->primID];
  const unsigned N = args->N;
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, N);
  for (unsigned i = 0; i < N; ++i) {
    if (args->valid[i] != -1) continue;
    const Vec3 o(RTCRayN_org_x(ray, N, i), RTCRayN_org_y(ray, N, i), RTCRayN_org_z(ray, N, i));
    const Vec3 d(RTCRayN_dir_x(ray, N, i), RTCRayN_dir_y(ray, N, i), RTCRayN_dir_z(ray, N, i));
    double t;
    if (!solve_sphere(s.centre, s.radius, o, d, RTCRayN_tnear(ray, N, i), RTCRayN_tfar(ray, N, i), t)) continue;
    const Vec3 ng = o + d * t - s.centre;
    RTCRayN_tfar(ray, N, i) = static_cast<float>(t);
    RTCHitN_Ng_x(hit, N, i) = static_cast<float>(ng.x);
    RTCHitN_Ng_y(hit, N, i) = static_cast<float>(ng.y);
    RTCHitN_Ng_z(hit, N, i) = static_cast<float>(ng.z);
    RTCHitN_u(hit, N, i) = 0;
    RTCHitN_v(hit, N, i) = 0;
    RTCHitN_primID(hit, N, i) = args->primID;
    RTCHitN_geomID(hit, N, i) = args->geomID;
    RTCHitN_instID(hit, N, i, 0) = args->context->instID[0];
  }
}

void sphere_occluded(const RTCOccludedFunctionNArguments* args) {
  const auto* spheres = static_cast<const std::vector<Sphere>*>(args->geometryUserPtr);
  const Sphere& s = (*spheres)[args->primID];
  const unsigned N = args->N;
  for (unsigned i = 0; i < N; ++i) {
    if (args->valid[i] != -1) continue;
    const Vec3 o(RTCRayN_org_x(args->ray, N, i), RTCRayN_org_y(args->ray, N, i), RTCRayN_org_z(args->ray, N, i));
    const Vec3 d(RTCRayN_dir_x(args->ray, N, i), RTCRayN_dir_y(args->ray, N, i), RTCRayN_dir_z(args->ray, N, i));
    double t;
    if (solve_sphere(s.centre, s.radius, o, d, RTCRayN_tnear(args->ray, N, i), RTCRayN_tfar(args->ray, N, i), t))
      RTCRayN_tfar(args->ray, N, i) = -INFINITY;  // Embree's "occluded" marker
  }
}

// Largest absolute coordinate of anything in the scene (at least 1 m, so tiny scenes keep a sane offset).
double scene_extent(const Scene& scene) {
  double e = 1.0;
  auto grow = [&e](const Vec3& p) { e = std::max({e, std::abs(p.x), std::abs(p.y), std::abs(p.z)}); };
  auto grow_shape = [&](const Parallelogram& q) {
    grow(q.origin);
    grow(q.origin + q.edge_u);
    grow(q.origin + q.edge_v);
    grow(q.origin + q.edge_u + q.edge_v);
  };
  for (const Patch& p : scene.patches) grow_shape(p.shape);
  for (const Light& l : scene.lights) grow_shape(l.shape);
  for (const Sphere& s : scene.spheres) {
    grow(s.centre + Vec3(s.radius, s.radius, s.radius));
    grow(s.centre - Vec3(s.radius, s.radius, s.radius));
  }
  return e;
}

}  // namespace

void enable_ftz_daz() {
  // FTZ is bit 15 of MXCSR, DAZ bit 6; Embree asks for both in every tracing thread.
  _mm_setcsr(_mm_getcsr() | 0x8040u);
}

void Geometry::add_shapes(const std::vector<Parallelogram>& all, SurfaceKind kind, ShapeKind shape) {
  std::vector<int> index;  // scene index of each primitive
  for (std::size_t i = 0; i < all.size(); ++i)
    if (all[i].kind == shape) index.push_back(static_cast<int>(i));
  if (index.empty()) return;
  const bool quads = shape == ShapeKind::parallelogram;
  const unsigned corners = quads ? 4 : 3;
  RTCGeometry g = rtcNewGeometry(device_, quads ? RTC_GEOMETRY_TYPE_QUAD : RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                        3 * sizeof(float), corners * index.size()));
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0,
                                                             quads ? RTC_FORMAT_UINT4 : RTC_FORMAT_UINT3,
                                                             corners * sizeof(unsigned), index.size()));
  for (std::size_t i = 0; i < index.size(); ++i) {
    const Parallelogram& q = all[std::size_t(index[i])];
    // Quads: p0 = origin, p1 = origin + u, p2 = origin + u + v, p3 = origin + v: Embree's (u, v) run
    // along p1 - p0 and p3 - p0, i.e. they are the patch's (s, t). Triangles: p0 = origin,
    // p1 = origin + u, p2 = origin + v: Embree's barycentric (u, v) are the weights of p1 and p2, (s, t).
    const Vec3 p[4] = {q.origin, q.origin + q.edge_u, quads ? q.origin + q.edge_u + q.edge_v : q.origin + q.edge_v,
                       q.origin + q.edge_v};
    for (unsigned k = 0; k < corners; ++k) {
      v[3 * (corners * i + k) + 0] = static_cast<float>(p[k].x);
      v[3 * (corners * i + k) + 1] = static_cast<float>(p[k].y);
      v[3 * (corners * i + k) + 2] = static_cast<float>(p[k].z);
      idx[corners * i + k] = static_cast<unsigned>(corners * i + k);
    }
  }
  rtcSetGeometryMask(g, 0xFFFFFFFFu);
  rtcCommitGeometry(g);
  const unsigned id = rtcAttachGeometry(scene_, g);
  rtcReleaseGeometry(g);
  if (kind_of_geom_.size() <= id) {
    kind_of_geom_.resize(id + 1, SurfaceKind::none);
    index_of_geom_.resize(id + 1);
    index_table_.resize(id + 1, nullptr);
  }
  kind_of_geom_[id] = kind;
  // Identity (every shape of the kind is in this mesh, in order): primID is the index, no table.
  if (index.size() != all.size()) {
    index_of_geom_[id] = std::move(index);
    index_table_[id] = index_of_geom_[id].data();
  }
}

void Geometry::add_spheres() {
  if (source_.spheres.empty() || sphere_mode_ != SphereMode::user_geometry) return;
  RTCGeometry g = rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER);
  rtcSetGeometryUserPrimitiveCount(g, static_cast<unsigned>(source_.spheres.size()));
  // The callbacks read the Scene's spheres in double; the Scene outlives the Geometry (source_).
  rtcSetGeometryUserData(g, const_cast<std::vector<Sphere>*>(&source_.spheres));
  rtcSetGeometryBoundsFunction(g, sphere_bounds, nullptr);
  rtcSetGeometryIntersectFunction(g, sphere_intersect);
  rtcSetGeometryOccludedFunction(g, sphere_occluded);
  rtcSetGeometryMask(g, 0xFFFFFFFFu);
  rtcCommitGeometry(g);
  const unsigned id = rtcAttachGeometry(scene_, g);
  rtcReleaseGeometry(g);
  if (kind_of_geom_.size() <= id) {
    kind_of_geom_.resize(id + 1, SurfaceKind::none);
    index_of_geom_.resize(id + 1);
    index_table_.resize(id + 1, nullptr);
  }
  kind_of_geom_[id] = SurfaceKind::sphere;
}

Geometry::Geometry(const Scene& scene, SphereMode sphere_mode)
    : source_(scene), sphere_mode_(sphere_mode), lookup_(std::make_unique<Lookup>()) {
  // One rank is one process with one tracing thread: no Embree worker threads, no pinning (pinning put
  // two ranks on one core, see MEASURED.md).
  // HMCRAD_EMBREE_CONFIG is appended to Embree's device configuration, e.g. "isa=avx2" or
  // "isa=sse4.2" to use the kernels of another CPU type: results do not depend on them
  // (tests/e2e/rank_identity.sh checks), only speed does. Threads are the run's, not Embree's.
  std::string config = "threads=1,set_affinity=0";
  if (const char* extra = std::getenv("HMCRAD_EMBREE_CONFIG"); extra && *extra) config += std::string(",") + extra;
  device_ = rtcNewDevice(config.c_str());
  if (!device_) throw std::runtime_error("Embree: rtcNewDevice failed (error " + std::to_string(rtcGetDeviceError(nullptr)) + ")");
  rtcSetDeviceErrorFunction(device_, embree_error, nullptr);
  scene_ = rtcNewScene(device_);
  rtcSetSceneFlags(scene_, RTC_SCENE_FLAG_ROBUST);
  rtcSetSceneBuildQuality(scene_, RTC_BUILD_QUALITY_HIGH);

  std::vector<Parallelogram> shapes;
  for (const Patch& p : scene.patches) {
    shapes.push_back(p.shape);
    lookup_->patch_normal.push_back(p.shape.normal());
    patch_plane_.push_back(ShapePlane::of(p.shape));
  }
  add_shapes(shapes, SurfaceKind::patch, ShapeKind::parallelogram);
  add_shapes(shapes, SurfaceKind::patch, ShapeKind::triangle);
  shapes.clear();
  for (const Light& l : scene.lights) {
    shapes.push_back(l.shape);
    lookup_->light_normal.push_back(l.shape.normal());
    light_plane_.push_back(ShapePlane::of(l.shape));
  }
  add_shapes(shapes, SurfaceKind::light, ShapeKind::parallelogram);
  add_shapes(shapes, SurfaceKind::light, ShapeKind::triangle);
  add_spheres();
  if (sphere_mode_ == SphereMode::analytic && !scene.spheres.empty()) {
    analytic_spheres_ = scene.spheres.data();
    analytic_sphere_count_ = scene.spheres.size();
  }
  rtcCommitScene(scene_);
  check(device_, "building the scene");

  // 2^-16 of the extent is ~128 float ulps of the largest coordinate (0.08 mm in a 5 m room).
  ray_offset_ = std::ldexp(scene_extent(scene), -16);
}

Geometry::~Geometry() {
  if (scene_) rtcReleaseScene(scene_);
  if (device_) rtcReleaseDevice(device_);
}

SurfaceHit Geometry::intersect_analytic_spheres(const Vec3& origin, const Vec3& dir, double tmin, double tmax) const {
  SurfaceHit best;
  for (std::size_t i = 0; i < source_.spheres.size(); ++i) {
    const Sphere& s = source_.spheres[i];
    double t;
    if (solve_sphere(s.centre, s.radius, origin, dir, tmin, tmax, t)) {
      tmax = t;
      best.kind = SurfaceKind::sphere;
      best.index = static_cast<int>(i);
      best.distance = t;
    }
  }
  return best;
}

void Geometry::log_ray(const Vec3& origin, const Vec3& dir) const {
  ray_log_->push_back({{static_cast<float>(origin.x), static_cast<float>(origin.y), static_cast<float>(origin.z)},
                       {static_cast<float>(dir.x), static_cast<float>(dir.y), static_cast<float>(dir.z)}});
}

SurfaceHit Geometry::intersect(const Vec3& origin, const Vec3& dir, double tmin, double tmax) const {
  if (ray_log_) log_ray(origin, dir);
  SurfaceHit result;
  if (sphere_mode_ == SphereMode::analytic && !source_.spheres.empty()) {
    result = intersect_analytic_spheres(origin, dir, tmin, tmax);
    tmax = std::min(tmax, result.distance);
  }

  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh = embree_ray(origin, dir, tmin, tmax);
  rtcIntersect1(scene_, &context, &rh);

  double s = rh.hit.u, t = rh.hit.v;
  if (rh.hit.geomID != kInvalid) {
    result.kind = kind_of_geom_[rh.hit.geomID];
    result.index = scene_index(rh.hit.geomID, rh.hit.primID);
    result.distance = rh.ray.tfar;
    // As in nearest(): only the shape comes from Embree.
    if (result.kind == SurfaceKind::patch || result.kind == SurfaceKind::light) {
      const ShapePlane& plane = result.kind == SurfaceKind::patch ? patch_plane_[std::size_t(result.index)]
                                                                  : light_plane_[std::size_t(result.index)];
      double d;
      if (plane.solve(origin, dir, d, s, t)) result.distance = d;
    }
  }
  switch (result.kind) {
    case SurfaceKind::patch:
    case SurfaceKind::light: {
      const bool is_patch = result.kind == SurfaceKind::patch;
      const Parallelogram& q = is_patch ? source_.patches[result.index].shape : source_.lights[result.index].shape;
      // The point comes from (s, t) in double, so it lies on the patch exactly (clamped into it),
      // whatever the float error of Embree's distance.
      result.s = s;
      result.t = t;
      q.clamp(result.s, result.t);
      result.point = q.point(result.s, result.t);
      result.normal = is_patch ? lookup_->patch_normal[result.index] : lookup_->light_normal[result.index];
      break;
    }
    case SurfaceKind::sphere: {
      const Sphere& s = source_.spheres[result.index];
      // Project onto the sphere so the next ray starts a known distance off it.
      const Vec3 radial = normalize(origin + dir * result.distance - s.centre);
      result.point = s.centre + radial * s.radius;
      result.normal = radial;
      break;
    }
    case SurfaceKind::none:
      break;
  }
  return result;
}

}  // namespace hmcrad
