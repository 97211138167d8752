#pragma once
// Images of a solution, in the manner of pbrt: a camera makes eye rays, an integrator finds the
// radiance along each, a sampler places several rays in each pixel, and the film (hmcrad::Image) keeps
// their box-filtered mean.
//
// The radiance is what the view-independent solution says: a diffuse surface's front shows B / pi with
// B the solution's radiosity at the hit's (patch, s, t), constant per leaf or interpolated; a light's
// front shows its emitted radiance power / (area pi); back sides are black (the solution has nothing
// there). The glass spheres are the one view-dependent part: an eye ray hitting one is split into its
// reflected and refracted branches, Fresnel-weighted, down to a depth limit.
#include <cstdint>

#include "hmcrad/geometry.hpp"
#include "hmcrad/io/image.hpp"
#include "hmcrad/solution.hpp"

namespace hmcrad {

struct RenderOptions {
  int width = 0, height = 0;  // 0: the camera's size
  int spp = 4;                // samples per pixel, stratified
  bool interpolate = false;   // interpolated (T-vertex-free) radiosity instead of constant leaves
  bool show_mesh = false;     // darken leaf edges on directly seen surfaces (paper Figures 6, 7)
  int max_specular_depth = 8; // glass interactions along one path before it is cut (black)
  int threads = 0;            // 0: one per hardware thread
};

// The camera a scene without one gets: it looks at the centre of the scene's bounding box from above
// and in front (+z side, 30 degrees down, low enough to see the floor under a light hanging over it),
// far enough that the whole box fits the 45 degree vertical field of view; 640 x 512 pixels.
Camera default_camera(const Scene& scene);

// An eye ray and, for first hits, the change of its direction per pixel step in x and y (ray
// differentials), which the mesh overlay uses to measure distances in pixels.
struct Ray {
  Ray() = default;
  Ray(const Vec3& o, const Vec3& d) : origin(o), dir(d) {}
  Vec3 origin, dir;
  bool has_differentials = false;
  Vec3 ddir_dx, ddir_dy;
};

// A pinhole camera with a vertical field of view. Film coordinates are in pixels, (0, 0) the top-left
// corner of the image, (width, height) the bottom-right; a pixel (i, j) covers [i, i+1] x [j, j+1].
class PinholeCamera {
 public:
  // Throws InputError when eye == look_at, up is parallel to the view direction or the fov is not
  // within (0, 180).
  PinholeCamera(const Camera& camera, int width, int height);
  Ray generate_ray(double film_x, double film_y) const;
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  Vec3 eye_, forward_, right_, down_;  // right_/down_: direction change per pixel
  int width_, height_;
};

// Radiance along rays, from the solution and the scene's glass.
class RadiosityIntegrator {
 public:
  RadiosityIntegrator(const Solution& solution, const Geometry& geometry, const RenderOptions& options);
  Rgb radiance(const Ray& ray) const { return radiance(ray, 0, 1.0); }

 private:
  Rgb radiance(const Ray& ray, int depth, double throughput) const;
  Rgb diffuse(const SurfaceHit& hit) const;
  Rgb light(const SurfaceHit& hit, const Vec3& dir) const;
  Rgb glass(const SurfaceHit& hit, const Ray& ray, int depth, double throughput) const;
  double mesh_coverage(const SurfaceHit& hit, const Ray& ray) const;

  const Solution& solution_;
  const Geometry& geometry_;
  RenderOptions options_;
};

struct RenderStats {
  double seconds = 0;
  std::uint64_t samples = 0;
};

// Renders `camera` (its size replaced by options.width/height when those are > 0). Every pixel's
// sample positions depend only on the pixel, so the image does not depend on the thread count.
Image render(const Solution& solution, const Camera& camera, const RenderOptions& options,
             RenderStats* stats = nullptr);

}  // namespace hmcrad
