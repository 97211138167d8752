#pragma once
// The Embree scene built from a Scene: patches and lights as quads (whose hit (u, v) is the patch's
// own (s, t)), spheres analytic. Answers nearest-hit queries in terms of the scene's objects.
#include <limits>
#include <memory>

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

class Geometry {
 public:
  explicit Geometry(const Scene& scene);
  ~Geometry();
  Geometry(const Geometry&) = delete;
  Geometry& operator=(const Geometry&) = delete;

  // Nearest hit along origin + d*dir for d in (tmin, tmax); dir need not be normalised.
  SurfaceHit intersect(const Vec3& origin, const Vec3& dir, double tmin = 0.0,
                       double tmax = std::numeric_limits<double>::infinity()) const;

  RTCScene embree_scene() const { return scene_; }  // for the bare-Embree benchmark

 private:
  const Scene& source_;
  RTCDevice device_ = nullptr;
  RTCScene scene_ = nullptr;
  struct Lookup;  // Embree geomID -> (kind, index)
  std::unique_ptr<Lookup> lookup_;
};

// Enable flush-to-zero and denormals-are-zero, as Embree asks, in the calling thread.
void enable_ftz_daz();

}  // namespace hmcrad
