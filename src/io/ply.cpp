#include "hmcrad/io/ply.hpp"

#include <array>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "hmcrad/io/image.hpp"

namespace hmcrad {

// ---- the mesh -------------------------------------------------------------------------------------

namespace {

void add_interpolated(SurfaceMesh& mesh, const Patch& patch, const PatchTriangulation& tri) {
  const auto base = static_cast<std::uint32_t>(mesh.positions.size());
  for (const TriVertex& v : tri.vertices()) {
    mesh.positions.push_back(patch.shape.point(v.s, v.t));
    mesh.radiosity.push_back(patch.reflectance * v.value);
  }
  for (const Triangle& t : tri.triangles()) mesh.faces.push_back({base + t.v[0], base + t.v[1], base + t.v[2]});
}

void add_constant(SurfaceMesh& mesh, const Patch& patch, const PatchTriangulation& tri) {
  for (const Leaf& leaf : tri.leaves()) {
    const double size = std::ldexp(1.0, -leaf.depth);
    const double s0 = leaf.ix * size, t0 = leaf.iy * size, s1 = s0 + size, t1 = t0 + size;
    const auto base = static_cast<std::uint32_t>(mesh.positions.size());
    if (leaf.cell != Cell::square) {
      // A triangle leaf's corners (docs/results-format.md, /leaves/cell), counter-clockwise in (s, t).
      const bool up = leaf.cell == Cell::triangle;
      using St = std::pair<double, double>;
      const std::array<St, 3> corners = up ? std::array<St, 3>{St{s0, t0}, St{s1, t0}, St{s0, t1}}
                                           : std::array<St, 3>{St{s1, t1}, St{s0, t1}, St{s1, t0}};
      for (const auto& [s, t] : corners) {
        mesh.positions.push_back(patch.shape.point(s, t));
        mesh.radiosity.push_back(patch.reflectance * leaf.value);
      }
      mesh.faces.push_back({base, base + 1, base + 2});
      continue;
    }
    // Counter-clockwise in (s, t), so the faces' normals are the patch's front.
    for (const auto& [s, t] : {std::pair{s0, t0}, {s1, t0}, {s1, t1}, {s0, t1}}) {
      mesh.positions.push_back(patch.shape.point(s, t));
      mesh.radiosity.push_back(patch.reflectance * leaf.value);
    }
    mesh.faces.push_back({base, base + 1, base + 2});
    mesh.faces.push_back({base, base + 2, base + 3});
  }
}

}  // namespace

SurfaceMesh surface_mesh(const Solution& solution, bool interpolate, const std::optional<double>& exposure_stops,
                         ToneCurve curve) {
  SurfaceMesh mesh;
  const Scene& scene = solution.scene();
  for (int p = 0; p < int(scene.patches.size()); ++p) {
    if (interpolate)
      add_interpolated(mesh, scene.patches[p], solution.triangulation(p));
    else
      add_constant(mesh, scene.patches[p], solution.triangulation(p));
  }
  // Colours show radiance (B / pi), as the rendered previews do, so one --exposure means the same.
  std::vector<Rgb> radiance;
  radiance.reserve(mesh.radiosity.size());
  for (const Rgb& b : mesh.radiosity) radiance.push_back(b / kPi);
  const DisplayMapping mapping = DisplayMapping::choose(exposure_stops, radiance, curve);
  for (const Rgb& l : radiance) {
    mesh.colour.push_back(mapping.encode(l));
    mesh.display.push_back({mapping.display(l[0]), mapping.display(l[1]), mapping.display(l[2])});
  }
  return mesh;
}

// ---- writing --------------------------------------------------------------------------------------

namespace {

std::string header(const SurfaceMesh& mesh, bool ascii) {
  std::ostringstream h;
  h << "ply\nformat " << (ascii ? "ascii" : "binary_little_endian") << " 1.0\n"
    << "comment hmcrad radiosity solution: radiosity_* in W/m^2, red/green/blue a display colour\n"
    << "element vertex " << mesh.positions.size() << "\n"
    << "property float x\nproperty float y\nproperty float z\n"
    << "property float radiosity_r\nproperty float radiosity_g\nproperty float radiosity_b\n"
    << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
    << "element face " << mesh.faces.size() << "\n"
    << "property list uchar int vertex_indices\n"
    << "end_header\n";
  return h.str();
}

// Little-endian bytes of a 4-byte value whatever the host's byte order.
template <class T>
void put_le(std::string& out, T value) {
  static_assert(sizeof(T) == 4);
  std::uint32_t bits;
  std::memcpy(&bits, &value, 4);
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((bits >> (8 * i)) & 0xFFu));
}

std::string binary_body(const SurfaceMesh& mesh) {
  std::string out;
  out.reserve(mesh.positions.size() * 27 + mesh.faces.size() * 13);
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    for (int k = 0; k < 3; ++k) put_le(out, static_cast<float>(mesh.positions[i][k]));
    for (int c = 0; c < 3; ++c) put_le(out, static_cast<float>(mesh.radiosity[i][c]));
    for (int c = 0; c < 3; ++c) out.push_back(static_cast<char>(mesh.colour[i][c]));
  }
  for (const auto& f : mesh.faces) {
    out.push_back(3);
    for (std::uint32_t v : f) put_le(out, static_cast<std::int32_t>(v));
  }
  return out;
}

std::string ascii_body(const SurfaceMesh& mesh) {
  std::string out;
  char buf[256];
  // %.9g round-trips a float exactly.
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    const Vec3& p = mesh.positions[i];
    const Rgb& b = mesh.radiosity[i];
    std::snprintf(buf, sizeof buf, "%.9g %.9g %.9g %.9g %.9g %.9g %u %u %u\n", double(float(p.x)), double(float(p.y)),
                  double(float(p.z)), double(float(b[0])), double(float(b[1])), double(float(b[2])),
                  unsigned(mesh.colour[i][0]), unsigned(mesh.colour[i][1]), unsigned(mesh.colour[i][2]));
    out += buf;
  }
  for (const auto& f : mesh.faces) {
    std::snprintf(buf, sizeof buf, "3 %u %u %u\n", f[0], f[1], f[2]);
    out += buf;
  }
  return out;
}

}  // namespace

void write_ply(const std::string& path, const SurfaceMesh& mesh, bool ascii) {
  if (mesh.radiosity.size() != mesh.positions.size() || mesh.colour.size() != mesh.positions.size())
    throw std::runtime_error(path + ": mesh arrays disagree in length");
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << header(mesh, ascii) << (ascii ? ascii_body(mesh) : binary_body(mesh));
    out.close();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw std::runtime_error(path + ": cannot write the PLY file");
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::filesystem::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot move the finished file into place");
  }
}

// ---- reading --------------------------------------------------------------------------------------

namespace {

struct Reader {
  std::string path;
  std::string data;
  std::size_t pos = 0;

  [[noreturn]] void fail(const std::string& what) const { throw std::runtime_error(path + ": " + what); }
  std::string line() {
    const std::size_t end = data.find('\n', pos);
    if (end == std::string::npos) fail("truncated header");
    std::string l = data.substr(pos, end - pos);
    pos = end + 1;
    if (!l.empty() && l.back() == '\r') l.pop_back();
    return l;
  }
  void expect(const std::string& want) {
    const std::string got = line();
    if (got != want) fail("expected '" + want + "' in the header, found '" + got + "'");
  }
  std::size_t element(const std::string& name) {
    std::istringstream in(line());
    std::string word, got;
    std::size_t count = 0;
    if (!(in >> word >> got >> count) || word != "element" || got != name) fail("expected 'element " + name + " N'");
    return count;
  }
  template <class T>
  T get_le() {
    if (pos + 4 > data.size()) fail("truncated binary body");
    std::uint32_t bits = 0;
    for (int i = 0; i < 4; ++i) bits |= std::uint32_t(std::uint8_t(data[pos + i])) << (8 * i);
    pos += 4;
    T v;
    std::memcpy(&v, &bits, 4);
    return v;
  }
  std::uint8_t get_byte() {
    if (pos >= data.size()) fail("truncated binary body");
    return std::uint8_t(data[pos++]);
  }
};

void read_binary(Reader& r, SurfaceMesh& mesh) {
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    for (int k = 0; k < 3; ++k) (k == 0 ? mesh.positions[i].x : k == 1 ? mesh.positions[i].y : mesh.positions[i].z) = r.get_le<float>();
    for (int c = 0; c < 3; ++c) mesh.radiosity[i][c] = r.get_le<float>();
    for (int c = 0; c < 3; ++c) mesh.colour[i][c] = r.get_byte();
  }
  for (auto& f : mesh.faces) {
    if (r.get_byte() != 3) r.fail("a face is not a triangle");
    for (auto& v : f) v = static_cast<std::uint32_t>(r.get_le<std::int32_t>());
  }
  if (r.pos != r.data.size()) r.fail("data after the last face");
}

void read_ascii(Reader& r, SurfaceMesh& mesh) {
  std::istringstream in(r.data.substr(r.pos));
  for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
    // Read as float, the stored type, so both formats give the same values.
    float v[6];
    unsigned c0, c1, c2;
    if (!(in >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5] >> c0 >> c1 >> c2) || c0 > 255 || c1 > 255 || c2 > 255)
      r.fail("bad vertex " + std::to_string(i));
    mesh.positions[i] = {v[0], v[1], v[2]};
    mesh.radiosity[i] = {v[3], v[4], v[5]};
    mesh.colour[i] = {std::uint8_t(c0), std::uint8_t(c1), std::uint8_t(c2)};
  }
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    unsigned n;
    if (!(in >> n >> mesh.faces[i][0] >> mesh.faces[i][1] >> mesh.faces[i][2]) || n != 3) r.fail("bad face " + std::to_string(i));
  }
  std::string rest;
  if (in >> rest) r.fail("data after the last face");
}

}  // namespace

SurfaceMesh read_ply(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot open");
  Reader r{path, std::string(std::istreambuf_iterator<char>(in), {})};
  r.expect("ply");
  const std::string format = r.line();
  const bool ascii = format == "format ascii 1.0";
  if (!ascii && format != "format binary_little_endian 1.0") r.fail("unsupported '" + format + "'");
  for (std::size_t before = r.pos;; before = r.pos)
    if (r.line().rfind("comment", 0) != 0) {
      r.pos = before;  // not a comment: read it again as the vertex element
      break;
    }
  SurfaceMesh mesh;
  const std::size_t vertices = r.element("vertex");
  for (const char* p : {"float x", "float y", "float z", "float radiosity_r", "float radiosity_g", "float radiosity_b",
                        "uchar red", "uchar green", "uchar blue"})
    r.expect(std::string("property ") + p);
  const std::size_t faces = r.element("face");
  r.expect("property list uchar int vertex_indices");
  r.expect("end_header");
  mesh.positions.resize(vertices);
  mesh.radiosity.resize(vertices);
  mesh.colour.resize(vertices);
  mesh.faces.resize(faces);
  if (ascii)
    read_ascii(r, mesh);
  else
    read_binary(r, mesh);
  for (const auto& f : mesh.faces)
    for (std::uint32_t v : f)
      if (v >= vertices) r.fail("a face refers to vertex " + std::to_string(v) + " of " + std::to_string(vertices));
  return mesh;
}

}  // namespace hmcrad
