#pragma once
// Scene description: diffuse patches (parallelograms; boxes and meshes are expanded into patches), one-sided
// area lights, smooth dielectric spheres, a camera, and the run settings. Loaded from TOML.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmcrad/settings.hpp"
#include "hmcrad/vec3.hpp"

namespace hmcrad {

// An element shape: the parallelogram origin + s*edge_u + t*edge_v, s,t in [0,1], or (kind triangle)
// the triangle with corners origin, origin + edge_u, origin + edge_v: s,t >= 0, s + t <= 1. Both use
// the same (s, t) and the same point(); the front face is the side cross(edge_u, edge_v) points to.
enum class ShapeKind : std::uint8_t { parallelogram = 0, triangle = 1 };

struct Shape {
  Vec3 origin, edge_u, edge_v;
  ShapeKind kind = ShapeKind::parallelogram;

  Vec3 point(double s, double t) const { return origin + edge_u * s + edge_v * t; }
  Vec3 normal() const { return normalize(cross(edge_u, edge_v)); }
  double area() const { return length(cross(edge_u, edge_v)) * (kind == ShapeKind::triangle ? 0.5 : 1.0); }
  bool is_triangle() const { return kind == ShapeKind::triangle; }
  // Moves (s, t) onto the shape: each into [0, 1], and for a triangle onto s + t <= 1 (scaled back
  // towards the origin corner). Hits come from Embree in float and may lie a rounding error outside.
  void clamp(double& s, double& t) const {
    s = !(s >= 0.0) ? 0.0 : (s > 1.0 ? 1.0 : s);  // NaN -> 0
    t = !(t >= 0.0) ? 0.0 : (t > 1.0 ? 1.0 : t);
    if (kind == ShapeKind::triangle && s + t > 1.0) {
      const double k = 1.0 / (s + t);
      s *= k;
      t = 1.0 - s;
    }
  }
};
// Most code predates triangles and names the shape by its first kind.
using Parallelogram = Shape;

// A Lambertian surface that tallies hits: the unit the quad-trees are built on.
struct Patch {
  std::string name;
  Parallelogram shape;
  Rgb reflectance;
};

// A one-sided Lambertian emitter; it absorbs whatever hits it, on either side.
struct Light {
  std::string name;
  Parallelogram shape;
  Rgb power;  // total emitted flux per channel, W
};

// A clear smooth dielectric sphere (glass): Fresnel decides reflection or refraction.
struct Sphere {
  std::string name;
  Vec3 centre;
  double radius = 1;
  double ior = 1.5;
};

struct Camera {
  Vec3 eye{0, 0, 0}, look_at{0, 0, -1}, up{0, 1, 0};
  double vfov_degrees = 60;
  int width = 640, height = 512;
};

// A file a [[mesh]] read (the model and what the importer pulled in: an OBJ's MTL, a glTF's .bin) and
// its SHA-256: results record them, and a resume refuses a file that has changed since.
struct MeshFileDigest {
  std::string path;    // as opened: the scene file's folder joined with the name the scene gives
  std::string sha256;  // 64 lower-case hex digits
  bool operator==(const MeshFileDigest&) const = default;
};

struct Scene {
  std::string path;  // the file it came from ("" when built in code)
  std::string text;  // the file's text, stored in results
  std::vector<Patch> patches;
  std::vector<Light> lights;
  std::vector<Sphere> spheres;
  std::vector<MeshFileDigest> mesh_files;  // every file the [[mesh]] entries read, in file order
  std::optional<Camera> camera;
  RunSettings settings;

  double total_power() const;  // sum over lights and channels, W
};

// Load and validate a scene; throws InputError("FILE:LINE:COLUMN: ...") on any bad input.
Scene load_scene(const std::string& path);
Scene parse_scene(const std::string& text, const std::string& path);

// Append the faces of an axis-aligned box as outward-facing patches; `omit` names faces to leave out
// ("bottom", "top", "x-", "x+", "z-", "z+").
void add_box(Scene& scene, const std::string& name, const Vec3& lo, const Vec3& hi, const Rgb& reflectance,
             const std::vector<std::string>& omit);

}  // namespace hmcrad
