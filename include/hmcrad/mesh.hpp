#pragma once
// Triangle meshes from model files (OBJ+MTL, PLY, glTF 2.0/GLB, STL, ... through assimp): reading and
// checking what the importer hands back, and the digest of every file it read. Turning the triangles
// into scene elements is chart.hpp's job; placing them in a scene is the [[mesh]] section of scene.cpp.
#include <charconv>
#include <cmath>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hmcrad/scene.hpp"
#include "hmcrad/vec3.hpp"

namespace hmcrad {

// A material as the file gives it. `diffuse` is MTL Kd or glTF baseColorFactor (textures are not
// read); `emission` is MTL Ke or glTF emissiveFactor, taken as exitance in W/m^2 per channel.
struct MeshMaterial {
  std::string name;
  std::optional<Rgb> diffuse;
  Rgb emission;
};

// One triangle in the file's own coordinates (node transforms applied), counter-clockwise seen from its
// front, as assimp and every format it reads define it.
struct MeshTriangle {
  Vec3 a, b, c;
  int material = 0;  // into MeshData::materials
};

struct MeshData {
  std::vector<MeshTriangle> triangles;
  std::vector<MeshMaterial> materials;
  std::vector<MeshFileDigest> files;  // the model file first
  std::uint64_t skipped_points_and_lines = 0;  // primitives that are not surfaces
  std::uint64_t skipped_degenerate = 0;        // zero-area triangles dropped (only with skip_degenerate)
};

// The most triangles one file may hold: far beyond any scene this program can refine, small enough that
// patch indices stay int32 and a corrupt count is caught before memory runs out.
inline constexpr std::size_t kMaxMeshTriangles = std::size_t(1) << 26;

// A float as the decimal number the file most likely wrote (the shortest that reads back as the same
// float): Kd 0.8 is 0.8, not 0.800000011920929, so a mesh scene matches its hand-written twin exactly.
// Every reader of model files converts the floats it has parsed this way.
inline double file_decimal(float x) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof text, x).ptr;
  double out = x;
  std::from_chars(text, end, out);
  return out;
}

// Edges whose cross product is below this fraction of |e1||e2| make a degenerate triangle (the same
// bound the scene reader applies to parallelograms).
inline constexpr double kDegenerateSine = 1e-9;
inline bool is_degenerate(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 e1 = b - a, e2 = c - a;
  return !(length(cross(e1, e2)) > kDegenerateSine * length(e1) * length(e2)) || length(e1) == 0 || length(e2) == 0;
}

// Reads and checks a model file. Throws InputError("FILE: what is wrong") on anything the importer
// rejects and on empty meshes, non-finite vertices, bad indices, degenerate triangles (unless
// `skip_degenerate`, which drops and counts them), absurd counts and material colours outside [0, 1].
struct MeshReadOptions {
  bool skip_degenerate = false;
};
MeshData read_mesh_file(const std::string& path, const MeshReadOptions& options = {});
// The same through assimp alone (read_mesh_file reads plain OBJ files itself: obj_reader.hpp).
MeshData import_mesh_file(const std::string& path, const MeshReadOptions& options = {});

// SHA-256 of a file's bytes, as 64 hex digits (OpenSSL). Throws InputError("FILE: ...") if unreadable.
std::string sha256_file(const std::string& path);

// Where a mesh goes: scaled about the file's origin, rotated about x, then y, then z (degrees,
// right-handed), then translated.
struct Placement {
  Vec3 scale{1, 1, 1};
  Vec3 rotation_degrees{0, 0, 0};
  Vec3 translation{0, 0, 0};
  Vec3 apply(const Vec3& p) const;
};

}  // namespace hmcrad
