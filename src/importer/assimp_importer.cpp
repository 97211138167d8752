// Reading model files with assimp and checking everything it hands back: the mesh importer module.
// Built as a module of its own (hmcrad_assimp) and loaded by read_mesh_file (src/mesh.cpp) the first
// time a scene has a mesh: assimp is the largest library the program links, and loading and relocating
// it was a fifth of every run's start-up, meshes or not. The module uses only header-level parts of the
// library (MeshData, Vec3, InputError), so it carries no second copy of anything stateful.
//
// Post-processing flags, chosen so that the importer never silently repairs what the user should hear
// about (docs/meshes.md):
// - aiProcess_Triangulate: polygons become triangles (a fan of an n-gon, no vertex moved); needed, as
//   elements are triangles or merged charts of them.
// - aiProcess_ValidateDataStructure: assimp checks its own output (indices in range, counts consistent)
//   and fails the import with a message instead of handing over a broken structure.
// Deliberately not used: aiProcess_FindDegenerates and aiProcess_FindInvalidData (they drop or "fix"
// bad triangles and NaN vertices without a word; we report them), aiProcess_JoinIdenticalVertices and
// aiProcess_PreTransformVertices (charts weld by position themselves; node transforms are applied here,
// with the winding flipped under a mirroring transform), aiProcess_GenNormals (normals come from the
// winding: a patch's front is its geometric normal, not a shading normal).
// Importers repair some bad input on their own (a glTF face with an out-of-range index dropped, an OBJ
// material that no MTL defines invented) and only say so in their log: the log is read, and every
// error, and every warning that says data was dropped or ignored, fails the import with its message.
#include "hmcrad/mesh.hpp"
#include "hmcrad/mesh_importer.hpp"

#include <assimp/DefaultIOSystem.h>
#include <assimp/DefaultLogger.hpp>
#include <assimp/LogStream.hpp>
#include <assimp/Importer.hpp>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <algorithm>
#include <charconv>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>

#include "hmcrad/errors.hpp"

namespace hmcrad {

namespace {

// Node hierarchies deeper than this are taken as a cycle or a corrupt file.
constexpr int kMaxNodeDepth = 256;

std::string format(double x) {
  std::ostringstream out;
  out << x;
  return out.str();
}

double decimal(float x) { return file_decimal(x); }

Vec3 decimal(const aiVector3D& v) { return {decimal(v.x), decimal(v.y), decimal(v.z)}; }

std::string format(const Vec3& v) { return "(" + format(v.x) + ", " + format(v.y) + ", " + format(v.z) + ")"; }

// Assimp's default file system, recording every file an importer opens (the model and what it pulls
// in: an OBJ's MTL, a glTF's .bin), so the run can record their digests.
class RecordingIOSystem : public Assimp::DefaultIOSystem {
 public:
  Assimp::IOStream* Open(const char* file, const char* mode) override {
    Assimp::IOStream* stream = Assimp::DefaultIOSystem::Open(file, mode);
    if (stream) {
      const std::string path = std::filesystem::path(file).lexically_normal().string();
      if (std::find(opened.begin(), opened.end(), path) == opened.end()) opened.push_back(path);
    }
    return stream;
  }
  std::vector<std::string> opened;
};

// Collects what the importer logs while one file is read (assimp's logger is process-wide).
class ImportLog {
 public:
  ImportLog() {
    Assimp::DefaultLogger::create(nullptr, Assimp::Logger::NORMAL, 0);
    Assimp::DefaultLogger::get()->attachStream(new Stream(messages_), Assimp::Logger::Warn | Assimp::Logger::Err);
  }
  ~ImportLog() { Assimp::DefaultLogger::kill(); }  // deletes the stream
  ImportLog(const ImportLog&) = delete;
  ImportLog& operator=(const ImportLog&) = delete;

  // The first message that reports a repair: every error, and warnings about dropped or ignored data.
  // Other warnings (such as 3-D texture coordinates reverted to 2-D) concern nothing this program reads.
  // Two OBJ "errors" are exceptions: a "usemtl" naming a material no MTL defines (the importer invents
  // a grey material, then treated as having no colour: see invented_materials), and faces before any
  // "o" or "g" line (they go into a default object; grouping is nothing this program reads).
  std::string first_repair() const {
    static const char* kRepairs[] = {"dropped", "ignor", "out of range", "out-of-range", "invalid", "not compatible"};
    for (const std::string& m : messages_) {
      if (!invented_material(m).empty() || m.find("No object detected to attach a new mesh instance") != std::string::npos)
        continue;
      if (m.rfind("Error", 0) == 0) return strip(m);
      for (const char* word : kRepairs)
        if (lower(m).find(word) != std::string::npos) return strip(m);
    }
    return "";
  }

  std::vector<std::string> invented_materials() const {
    std::vector<std::string> out;
    for (const std::string& m : messages_)
      if (std::string name = invented_material(m); !name.empty()) out.push_back(name);
    return out;
  }

 private:
  static std::string invented_material(const std::string& m) {
    static const std::string kStart = "OBJ: failed to locate material ", kEnd = ", creating new material";
    const std::size_t a = m.find(kStart), b = m.find(kEnd);
    return a == std::string::npos || b == std::string::npos || b < a ? "" : m.substr(a + kStart.size(), b - a - kStart.size());
  }
  class Stream : public Assimp::LogStream {
   public:
    explicit Stream(std::vector<std::string>& out) : out_(out) {}
    void write(const char* message) override { out_.emplace_back(message); }

   private:
    std::vector<std::string>& out_;
  };
  static std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }
  // "Warn,  T0: text\n" -> "text"
  static std::string strip(const std::string& m) {
    const std::size_t colon = m.find(": ");
    std::string s = colon == std::string::npos ? m : m.substr(colon + 2);
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }
  std::vector<std::string> messages_;
};

// The file's messages must stay one line.
std::string one_line(std::string s) {
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

class Reader {
 public:
  Reader(std::string file, const MeshReadOptions& options) : file_(std::move(file)), options_(options) {}

  [[noreturn]] void fail(const std::string& what) const { throw InputError(file_ + ": " + what); }

  MeshData read() {
    std::error_code ec;
    if (!std::filesystem::exists(file_, ec)) fail("cannot read the mesh file: No such file or directory");
    if (std::filesystem::is_directory(file_, ec)) fail("cannot read the mesh file: it is a directory");
    check_header_counts();
    Assimp::Importer importer;
    auto* io = new RecordingIOSystem;  // owned by the importer
    importer.SetIOHandler(io);
    const aiScene* scene = nullptr;
    std::string repair;
    {
      const ImportLog log;
      try {
        scene = importer.ReadFile(file_, aiProcess_Triangulate | aiProcess_ValidateDataStructure);
      } catch (const std::bad_alloc&) {
        fail("the importer ran out of memory (a corrupt or absurd element count?)");
      }
      repair = log.first_repair();
      invented_ = log.invented_materials();
    }
    if (!scene) fail("cannot import: " + one_line(importer.GetErrorString()));
    if (!repair.empty()) fail("the importer had to repair the file (" + one_line(repair) + "); fix the model");
    if (scene->mFlags & AI_SCENE_FLAGS_INCOMPLETE)
      fail("the importer read it only in part (incomplete scene); check the file with a model viewer");
    MeshData out;
    materials(*scene, out);
    if (!scene->mRootNode) fail("has no node hierarchy, so no mesh is placed");
    node(*scene, *scene->mRootNode, aiMatrix4x4(), 0, out);
    if (out.triangles.empty()) {
      std::string what = "has no triangles";
      if (out.skipped_points_and_lines) what += " (only " + std::to_string(out.skipped_points_and_lines) + " points or lines)";
      if (skipped_degenerate_) what += " (all " + std::to_string(skipped_degenerate_) + " are degenerate)";
      fail(what + "; a mesh must have surfaces");
    }
    out.skipped_degenerate = skipped_degenerate_;
    // The files read, model first; read_mesh_file adds their digests.
    for (const std::string& path : io->opened) out.files.push_back({path, ""});
    if (out.files.empty() || out.files.front().path != std::filesystem::path(file_).lexically_normal().string())
      out.files.insert(out.files.begin(), {std::filesystem::path(file_).lexically_normal().string(), ""});
    return out;
  }

 private:
  // OFF and PLY headers state their element counts, and their importers reserve memory for them
  // before reading: a corrupt count of 10^15 faces kept assimp busy for minutes. Every element takes at
  // least one byte, so a count above the file's size is refused before the importer sees it.
  void check_header_counts() const {
    std::ifstream in(file_, std::ios::binary);
    std::string head(4096, '\0');
    in.read(head.data(), static_cast<std::streamsize>(head.size()));
    head.resize(static_cast<std::size_t>(in.gcount()));
    const auto bytes = static_cast<double>(std::filesystem::file_size(file_));
    std::istringstream words(head);
    std::string word;
    words >> word;
    std::vector<std::pair<std::string, double>> counts;
    if (word.size() >= 3 && word.compare(word.size() - 3, 3, "OFF") == 0) {  // OFF, COFF, NOFF, STOFF, ...
      double v = 0, f = 0;
      if (words >> v >> f) counts = {{"vertices", v}, {"faces", f}};
    } else if (word == "ply") {
      std::string line;
      while (std::getline(words, line) && line.rfind("end_header", 0) != 0) {
        std::istringstream fields(line);
        std::string keyword, name;
        double n = 0;
        if (fields >> keyword >> name >> n && keyword == "element") counts.push_back({name, n});
      }
    }
    for (const auto& [what, n] : counts)
      if (n > bytes)
        fail("the header claims " + format(n) + " " + what + " but the file has only " + format(bytes) +
             " bytes; the file is corrupt");
  }

  void materials(const aiScene& scene, MeshData& out) const {
    for (unsigned m = 0; m < scene.mNumMaterials; ++m) {
      const aiMaterial& mat = *scene.mMaterials[m];
      MeshMaterial mm;
      aiString name;
      mm.name = mat.Get(AI_MATKEY_NAME, name) == AI_SUCCESS ? name.C_Str() : "material " + std::to_string(m);
      const std::string what = "material '" + mm.name + "'";
      aiColor4D c;
      // glTF's base colour, else the classic diffuse (MTL Kd, PLY/STL defaults). Assimp invents a grey
      // DefaultMaterial for files that have none: that is not the file's reflectance, so it stays empty.
      const bool invented = mm.name == AI_DEFAULT_MATERIAL_NAME ||
                            std::find(invented_.begin(), invented_.end(), mm.name) != invented_.end();
      if (!invented && (mat.Get(AI_MATKEY_BASE_COLOR, c) == AI_SUCCESS || mat.Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS))
        mm.diffuse = colour(c, what + " diffuse colour", true);
      if (mat.Get(AI_MATKEY_COLOR_EMISSIVE, c) == AI_SUCCESS) mm.emission = colour(c, what + " emissive colour", false);
      out.materials.push_back(mm);
    }
  }

  Rgb colour(const aiColor4D& c, const std::string& what, bool reflectance) const {
    const Rgb rgb(decimal(c.r), decimal(c.g), decimal(c.b));
    for (int ch = 0; ch < kChannels; ++ch) {
      if (!std::isfinite(rgb[ch])) fail(what + " is not finite");
      if (rgb[ch] < 0) fail(what + " is negative (" + format(rgb[ch]) + ")");
      if (reflectance && rgb[ch] > 1)
        fail(what + " is " + format(rgb[ch]) + ", above 1; a reflectance must be in [0, 1] (override it in [[mesh]])");
    }
    return rgb;
  }

  void node(const aiScene& scene, const aiNode& n, const aiMatrix4x4& parent, int depth, MeshData& out) {
    if (depth > kMaxNodeDepth) fail("node hierarchy deeper than " + std::to_string(kMaxNodeDepth) + " (a cycle?)");
    const aiMatrix4x4 transform = parent * n.mTransformation;
    for (unsigned i = 0; i < n.mNumMeshes; ++i) {
      if (n.mMeshes[i] >= scene.mNumMeshes) fail("node '" + std::string(n.mName.C_Str()) + "' names a mesh that does not exist");
      mesh(*scene.mMeshes[n.mMeshes[i]], transform, scene.mNumMaterials, out);
    }
    for (unsigned i = 0; i < n.mNumChildren; ++i) node(scene, *n.mChildren[i], transform, depth + 1, out);
  }

  // In double, from the file's decimals; identity node transforms (most OBJ, PLY) change nothing.
  static Vec3 transformed(const aiMatrix4x4& t, const aiVector3D& v) {
    const Vec3 p = decimal(v);
    if (t.IsIdentity()) return p;
    return {t.a1 * p.x + t.a2 * p.y + t.a3 * p.z + t.a4, t.b1 * p.x + t.b2 * p.y + t.b3 * p.z + t.b4,
            t.c1 * p.x + t.c2 * p.y + t.c3 * p.z + t.c4};
  }

  void mesh(const aiMesh& m, const aiMatrix4x4& transform, unsigned material_count, MeshData& out) {
    const std::string what = "mesh '" + std::string(m.mName.C_Str()) + "'";
    if (m.mMaterialIndex >= material_count) fail(what + " uses material " + std::to_string(m.mMaterialIndex) + " of " + std::to_string(material_count));
    // Each vertex placed once, not at each of the faces that use it: its decimals (to_chars and
    // from_chars) were most of this function's time.
    std::vector<Vec3> placed(m.mNumVertices);
    for (unsigned v = 0; v < m.mNumVertices; ++v) {
      const aiVector3D& p = m.mVertices[v];
      if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z)))
        fail(what + " vertex " + std::to_string(v) + " is not finite " + format(Vec3(p.x, p.y, p.z)));
      placed[v] = transformed(transform, p);
    }
    // A mirroring transform turns counter-clockwise into clockwise: swap two corners to keep the front.
    const bool mirrored = transform.Determinant() < 0;
    for (unsigned f = 0; f < m.mNumFaces; ++f) {
      const aiFace& face = m.mFaces[f];
      if (face.mNumIndices < 3) {
        ++out.skipped_points_and_lines;
        continue;
      }
      if (face.mNumIndices != 3) fail(what + " face " + std::to_string(f) + " has " + std::to_string(face.mNumIndices) + " corners after triangulation");
      Vec3 corner[3];
      for (int k = 0; k < 3; ++k) {
        const unsigned index = face.mIndices[k];
        if (index >= m.mNumVertices)
          fail(what + " face " + std::to_string(f) + " uses vertex " + std::to_string(index) + " of " + std::to_string(m.mNumVertices));
        corner[k] = placed[index];
        if (!is_finite(corner[k])) fail(what + " face " + std::to_string(f) + " is not finite after its node's transform");
      }
      if (mirrored) std::swap(corner[1], corner[2]);
      if (is_degenerate(corner[0], corner[1], corner[2])) {
        if (options_.skip_degenerate) { ++skipped_degenerate_; continue; }
        fail(what + " face " + std::to_string(f) + " is degenerate (zero area, corners " + format(corner[0]) + " " +
             format(corner[1]) + " " + format(corner[2]) + "); fix the model, or set skip_degenerate = true in [[mesh]]");
      }
      if (out.triangles.size() >= kMaxMeshTriangles)
        fail("has more than " + std::to_string(kMaxMeshTriangles) + " triangles, more than this program handles");
      out.triangles.push_back({corner[0], corner[1], corner[2], static_cast<int>(m.mMaterialIndex)});
    }
  }

  std::string file_;
  MeshReadOptions options_;
  std::vector<std::string> invented_;  // materials the importer made up for names nothing defines
  std::uint64_t skipped_degenerate_ = 0;
};

}  // namespace

}  // namespace hmcrad

// The module's one entry point (mesh_importer.hpp). Nothing is thrown across it: an InputError's message,
// or any other failure's, comes back in `error`.
extern "C" HMCRAD_IMPORTER_EXPORT bool hmcrad_import_mesh(const char* path, const hmcrad::MeshReadOptions* options,
                                                          hmcrad::MeshData* out, std::string* error) {
  try {
    *out = hmcrad::Reader(path, *options).read();
    return true;
  } catch (const std::exception& e) {
    *error = e.what();
  } catch (...) {
    *error = std::string(path) + ": the mesh importer failed";
  }
  return false;
}
