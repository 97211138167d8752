// Mesh files: the importer module is loaded on first use (mesh_importer.hpp); digests and placement.
#include "hmcrad/mesh.hpp"

#include <dlfcn.h>

#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "hmcrad/digest.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/mesh_importer.hpp"
#include "hmcrad/obj_reader.hpp"

namespace hmcrad {

namespace {

// Where the importer module may be: HMCRAD_IMPORTER (a full path), else next to the program (the build
// tree's executable), one directory up (the build tree's tests), or in the installed library directory
// relative to the installed program.
std::vector<std::filesystem::path> importer_candidates() {
  if (const char* chosen = std::getenv("HMCRAD_IMPORTER"); chosen && *chosen) return {chosen};
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) return {kImporterModule};  // the loader's own search path
  const std::filesystem::path dir = exe.parent_path();
  return {dir / kImporterModule, dir.parent_path() / kImporterModule,
          (dir / HMCRAD_IMPORTER_FROM_BINDIR / kImporterModule).lexically_normal()};
}

ImportMeshFunction load_importer() {
  std::string tried;
  for (const std::filesystem::path& candidate : importer_candidates()) {
    if (void* module = dlopen(candidate.c_str(), RTLD_NOW | RTLD_LOCAL)) {
      if (void* entry = dlsym(module, kImportMeshSymbol)) return reinterpret_cast<ImportMeshFunction>(entry);
      tried += std::string(tried.empty() ? "" : "; ") + candidate.string() + ": no " + kImportMeshSymbol;
      continue;
    }
    if (std::filesystem::exists(candidate)) tried += std::string(tried.empty() ? "" : "; ") + dlerror();
  }
  if (const char* chosen = std::getenv("HMCRAD_IMPORTER"); chosen && *chosen && tried.empty())
    tried = std::string("HMCRAD_IMPORTER names ") + chosen + ", which does not exist";
  throw InputError(std::string("cannot load the mesh importer ") + kImporterModule + " (" +
                   (tried.empty() ? "not found next to the program or in its library directory" : tried) +
                   "); reinstall hmcrad, or set HMCRAD_IMPORTER to the module's path");
}

bool has_obj_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".obj";
}

// The readers list the files they read; each gets its digest here, whichever reader it was.
MeshData with_digests(MeshData data) {
  for (MeshFileDigest& file : data.files) file.sha256 = sha256_file(file.path);
  return data;
}

}  // namespace

MeshData read_mesh_file(const std::string& path, const MeshReadOptions& options) {
  // Plain OBJ files, the large scenes' usual format, are read here in one pass; anything else, and any
  // OBJ file outside that subset or with something wrong, by assimp (obj_reader.hpp).
  if (has_obj_extension(path))
    if (std::optional<MeshData> plain = read_plain_obj(path, options)) return with_digests(std::move(*plain));
  return import_mesh_file(path, options);
}

MeshData import_mesh_file(const std::string& path, const MeshReadOptions& options) {
  ImportMeshFunction import = nullptr;
  try {
    static const ImportMeshFunction loaded = load_importer();  // once: dlopen is not free
    import = loaded;
  } catch (const InputError& e) {
    throw InputError(path + ": " + e.what());
  }
  MeshData out;
  std::string error;
  if (!import(path.c_str(), &options, &out, &error)) throw InputError(error);
  return with_digests(std::move(out));
}

std::string sha256_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot read the mesh file: " + std::strerror(errno));
  try {
    return sha256_hex(in);
  } catch (const std::runtime_error& e) {
    throw InputError(path + ": cannot read the mesh file: " + e.what());
  }
}

Vec3 Placement::apply(const Vec3& p) const {
  Vec3 q(p.x * scale.x, p.y * scale.y, p.z * scale.z);
  const auto rotate = [](Vec3 v, int axis, double degrees) {
    // Quarter turns are exact (cos(pi/2) is not 0 in floating point), so a floor stays exactly flat.
    double c = std::cos(degrees * kPi / 180), s = std::sin(degrees * kPi / 180);
    if (std::fmod(degrees, 90) == 0) {
      const int quarter = ((static_cast<int>(degrees / 90) % 4) + 4) % 4;
      c = quarter == 0 ? 1 : quarter == 2 ? -1 : 0;
      s = quarter == 1 ? 1 : quarter == 3 ? -1 : 0;
    }
    switch (axis) {
      case 0: return Vec3(v.x, c * v.y - s * v.z, s * v.y + c * v.z);
      case 1: return Vec3(c * v.x + s * v.z, v.y, -s * v.x + c * v.z);
      default: return Vec3(c * v.x - s * v.y, s * v.x + c * v.y, v.z);
    }
  };
  q = rotate(q, 0, rotation_degrees.x);
  q = rotate(q, 1, rotation_degrees.y);
  q = rotate(q, 2, rotation_degrees.z);
  return q + translation;
}

}  // namespace hmcrad
