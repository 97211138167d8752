#include "hmcrad/io/gltf.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <system_error>

namespace hmcrad {

namespace {

// glTF is little-endian; these append host values as such.
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xFFu));
}
void put_f32(std::string& out, float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  put_u32(out, bits);
}
void pad(std::string& s, char with) {
  while (s.size() % 4) s.push_back(with);
}

// One float VEC3 attribute: its bytes go to `bin`, its buffer view and accessor to the JSON lists.
struct Layout {
  std::string bin;
  std::ostringstream views, accessors;
  int count = 0;

  int add(const std::string& bytes, int target, const std::string& accessor_fields) {
    if (count) {
      views << ",";
      accessors << ",";
    }
    views << R"({"buffer":0,"byteOffset":)" << bin.size() << R"(,"byteLength":)" << bytes.size()
          << R"(,"target":)" << target << "}";
    accessors << R"({"bufferView":)" << count << "," << accessor_fields << "}";
    bin += bytes;
    pad(bin, '\0');
    return count++;
  }
};

std::string vec3_bytes(const std::vector<Vec3>& v) {
  std::string b;
  for (const Vec3& p : v) put_f32(b, float(p.x)), put_f32(b, float(p.y)), put_f32(b, float(p.z));
  return b;
}
std::string rgb_bytes(const std::vector<Rgb>& v) {
  std::string b;
  for (const Rgb& c : v) put_f32(b, float(c[0])), put_f32(b, float(c[1])), put_f32(b, float(c[2]));
  return b;
}

// POSITION needs its bounds (glTF 2.0, 3.6.2.5), of the float values as stored.
std::string bounds_fields(const std::vector<Vec3>& v) {
  float lo[3], hi[3];
  std::fill(lo, lo + 3, std::numeric_limits<float>::max());
  std::fill(hi, hi + 3, std::numeric_limits<float>::lowest());
  for (const Vec3& p : v) {
    const float c[3] = {float(p.x), float(p.y), float(p.z)};
    for (int i = 0; i < 3; ++i) lo[i] = std::min(lo[i], c[i]), hi[i] = std::max(hi[i], c[i]);
  }
  std::ostringstream s;
  s.precision(9);
  s << R"("min":[)" << lo[0] << "," << lo[1] << "," << lo[2] << R"(],"max":[)" << hi[0] << "," << hi[1] << ","
    << hi[2] << "]";
  return s.str();
}

std::string glb(const SurfaceMesh& mesh, const std::string& generator) {
  if (mesh.positions.empty() || mesh.faces.empty()) throw std::runtime_error("the mesh is empty");
  constexpr int kArrayBuffer = 34962, kElementArrayBuffer = 34963, kFloat = 5126, kUnsignedInt = 5125;
  const std::size_t n = mesh.positions.size();
  Layout L;
  const std::string vec3 = R"("componentType":)" + std::to_string(kFloat) + R"(,"count":)" + std::to_string(n) +
                           R"(,"type":"VEC3")";
  const int position = L.add(vec3_bytes(mesh.positions), kArrayBuffer, vec3 + "," + bounds_fields(mesh.positions));
  const int colour = L.add(rgb_bytes(mesh.display), kArrayBuffer, vec3);
  const int radiosity = L.add(rgb_bytes(mesh.radiosity), kArrayBuffer, vec3);
  std::string index_bytes;
  for (const auto& f : mesh.faces)
    for (std::uint32_t v : f) put_u32(index_bytes, v);
  const int indices = L.add(index_bytes, kElementArrayBuffer,
                            R"("componentType":)" + std::to_string(kUnsignedInt) + R"(,"count":)" +
                                std::to_string(3 * mesh.faces.size()) + R"(,"type":"SCALAR")");

  std::ostringstream j;
  j << R"({"asset":{"version":"2.0","generator":")" << generator << R"("},)"
    << R"("extensionsUsed":["KHR_materials_unlit"],"scene":0,"scenes":[{"nodes":[0]}],)"
    << R"("nodes":[{"mesh":0,"name":"radiosity solution"}],)"
    << R"("materials":[{"name":"vertex colours","pbrMetallicRoughness":{"baseColorFactor":[1,1,1,1],)"
    << R"("metallicFactor":0,"roughnessFactor":1},"doubleSided":false,"extensions":{"KHR_materials_unlit":{}}}],)"
    << R"("meshes":[{"name":"surfaces","primitives":[{"attributes":{"POSITION":)" << position << R"(,"COLOR_0":)"
    << colour << R"(,"_RADIOSITY":)" << radiosity << R"(},"indices":)" << indices
    << R"(,"material":0,"mode":4}],"extras":{"_RADIOSITY":"linear radiosity, W/m^2 per channel",)"
    << R"("COLOR_0":"tone-mapped display colour of the radiance B / pi","units":"metres"}}],)"
    << R"("buffers":[{"byteLength":)" << L.bin.size() << R"(}],)"
    << R"("bufferViews":[)" << L.views.str() << R"(],"accessors":[)" << L.accessors.str() << "]}";
  std::string json = j.str();
  pad(json, ' ');

  std::string out;
  put_u32(out, 0x46546C67);  // "glTF"
  put_u32(out, 2);
  put_u32(out, std::uint32_t(12 + 8 + json.size() + 8 + L.bin.size()));
  put_u32(out, std::uint32_t(json.size()));
  put_u32(out, 0x4E4F534A);  // "JSON"
  out += json;
  put_u32(out, std::uint32_t(L.bin.size()));
  put_u32(out, 0x004E4942);  // "BIN\0"
  out += L.bin;
  return out;
}

}  // namespace

void write_glb(const std::string& path, const SurfaceMesh& mesh, const std::string& generator) {
  std::string bytes;
  try {
    bytes = glb(mesh, generator);
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": " + e.what());
  }
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    f.write(bytes.data(), std::streamsize(bytes.size()));
    if (!f) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw std::runtime_error(path + ": cannot write (is the folder writable?)");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot move the finished file into place (" + ec.message() + ")");
  }
}

}  // namespace hmcrad
