// Plain OBJ files without assimp (obj_reader.hpp). Every branch that meets something outside the subset
// returns nothing, and the file goes to assimp: the subset's rules are where this reader and assimp's
// are known to agree (ObjReaderTest compares them on every OBJ model the tests use).
#include "hmcrad/obj_reader.hpp"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <vector>

namespace hmcrad {

namespace {

// 10^-k as the nearest double, as the literals assimp scales its fraction digits by.
constexpr double kTenToMinus[16] = {0,     1e-1,  1e-2,  1e-3,  1e-4,  1e-5,  1e-6,  1e-7,
                                    1e-8,  1e-9,  1e-10, 1e-11, 1e-12, 1e-13, 1e-14, 1e-15};
constexpr int kFractionDigits = 15;  // assimp's limit: digits after these are skipped
constexpr int kIntegerDigits = 18;   // fits in uint64 without overflow, which assimp turns into 0

bool is_digit(char c) { return c >= '0' && c <= '9'; }

std::optional<std::string> read_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) return std::nullopt;  // a directory opens, with an absurd size
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const std::streamoff size = in ? std::streamoff(in.tellg()) : -1;
  if (size < 0) return std::nullopt;
  std::string text(std::size_t(size), '\0');
  in.seekg(0);
  in.read(text.data(), size);
  if (in.gcount() != size) return std::nullopt;
  return text;
}

// A line's whitespace-separated words (space or tab); at most kMaxWords, else `overflow`.
struct Words {
  static constexpr int kMaxWords = 8;
  std::string_view word[kMaxWords];
  int count = 0;
  bool overflow = false;
  explicit Words(std::string_view line) {
    std::size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i == line.size()) break;
      std::size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      if (count == kMaxWords) {
        overflow = true;
        return;
      }
      word[count++] = line.substr(i, j - i);
      i = j;
    }
  }
};

// A line "KEY NAME" with one space between, as the name lines must be: assimp reads a name to the end
// of its line, spaces and tabs included.
bool name_line(std::string_view line, const Words& w) {
  return !w.overflow && w.count == 2 && line.size() == w.word[0].size() + 1 + w.word[1].size() && line[w.word[0].size()] == ' ';
}

// Splits `text` into lines for `each(line)`, which returns false to give up. Lines end at "\n" (a
// "\r" before it is dropped); a lone "\r", a NUL, a line continued with "\", a byte-order mark or a line
// starting with whitespace gives up too (assimp's handling of them is not this subset's).
template <class Each>
bool for_each_line(std::string_view text, Each each) {
  if (text.size() >= 2 && ((unsigned char)text[0] >= 0xfe || (unsigned char)text[0] == 0xef)) return false;
  std::size_t start = 0;
  while (start < text.size()) {
    std::size_t end = text.find('\n', start);
    if (end == std::string_view::npos) end = text.size();
    std::string_view line = text.substr(start, end - start);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    start = end + 1;
    if (line.empty()) continue;
    if (line.find('\r') != std::string_view::npos || line.find('\0') != std::string_view::npos) return false;
    // Trailing whitespace too: assimp keeps it in a name (an mtllib's file is then not found).
    const char last = line.back();
    if (line.front() == ' ' || line.front() == '\t' || last == '\\' || last == ' ' || last == '\t') return false;
    if (line.front() == '#') continue;
    if (!each(line)) return false;
  }
  return true;
}

bool numbers(const Words& w, int first, int n, float* out) {
  if (w.overflow || w.count != first + n) return false;
  for (int i = 0; i < n; ++i) {
    const std::optional<float> x = parse_obj_number(w.word[first + i]);
    if (!x) return false;
    out[i] = *x;
  }
  return true;
}

// An OBJ index (1-based, or negative: relative to the `count` read so far) as a 0-based one; -1 if it
// is malformed or 0 or before the first element.
std::int64_t index(std::string_view s, std::int64_t count) {
  const bool negative = !s.empty() && s.front() == '-';
  if (negative) s.remove_prefix(1);
  if (s.empty() || s.size() > 9 || s.front() == '0') return -1;  // assimp misreads "04" as two indices
  std::int64_t v = 0;
  for (char c : s) {
    if (!is_digit(c)) return -1;
    v = v * 10 + (c - '0');
  }
  if (v == 0) return -1;
  return negative ? (count - v >= 0 ? count - v : -1) : v - 1;
}

struct Material {
  std::string name;
  float kd[3];
  float ke[3] = {0, 0, 0};
  bool has_kd = false;
};

// The MTL subset: newmtl, Kd and Ke (read), Ka, Ks, Tf, Ns, Ni, d, Tr and illum (not used here; only
// checked to be numbers), map_* with one file name (textures, not read). Every property after a newmtl; names unique; reflectances in [0, 1].
std::optional<std::vector<Material>> read_mtl(std::string_view text) {
  std::vector<Material> out;
  const bool ok = for_each_line(text, [&](std::string_view line) {
    const Words w(line);
    if (w.overflow || w.count == 0) return false;
    const std::string_view key = w.word[0];
    if (key == "newmtl") {
      if (!name_line(line, w)) return false;
      for (const Material& m : out)
        if (m.name == w.word[1]) return false;
      out.push_back({std::string(w.word[1]), {0, 0, 0}});
      return true;
    }
    if (out.empty()) return false;
    Material& m = out.back();
    float v[3];
    if (key == "Kd") {
      if (!numbers(w, 1, 3, m.kd) || m.has_kd) return false;
      m.has_kd = true;
      return m.kd[0] <= 1 && m.kd[1] <= 1 && m.kd[2] <= 1 && m.kd[0] >= 0 && m.kd[1] >= 0 && m.kd[2] >= 0;
    }
    if (key == "Ke") return numbers(w, 1, 3, m.ke) && m.ke[0] >= 0 && m.ke[1] >= 0 && m.ke[2] >= 0;
    if (key == "Ka" || key == "Ks" || key == "Tf") return numbers(w, 1, 3, v);
    if (key == "Ns" || key == "Ni" || key == "d" || key == "Tr") return numbers(w, 1, 1, v);
    if (key.substr(0, 4) == "map_") return w.count == 2;  // textures, not read
    if (key == "illum") return w.count == 2 && w.word[1].find_first_not_of("0123456789") == std::string_view::npos;
    return false;
  });
  if (!ok) return std::nullopt;
  for (const Material& m : out)
    if (!m.has_kd) return std::nullopt;
  return out;
}

struct Face {
  std::int64_t v[3], t[3], n[3];  // 0-based; -1 where the corners give none
  int material;
};

// A corner "v", "v/t", "v//n" or "v/t/n"; its form is 0-3 in that order, -1 if malformed.
int corner(std::string_view s, std::int64_t counts[3], std::int64_t& v, std::int64_t& t, std::int64_t& n) {
  const std::size_t a = s.find('/');
  v = index(s.substr(0, a), counts[0]);
  t = n = -1;
  if (v < 0) return -1;
  if (a == std::string_view::npos) return 0;
  const std::size_t b = s.find('/', a + 1);
  const std::string_view ts = s.substr(a + 1, b == std::string_view::npos ? std::string_view::npos : b - a - 1);
  if (b == std::string_view::npos) return (t = index(ts, counts[1])) < 0 ? -1 : 1;
  n = index(s.substr(b + 1), counts[2]);
  if (n < 0) return -1;
  if (ts.empty()) return 2;
  return (t = index(ts, counts[1])) < 0 ? -1 : 3;
}

// A number's parts as assimp reads them: the integer digits, and the first 15 fraction digits as an
// integer with their count (`skipped` if there were more).
struct NumberParts {
  bool negative = false, skipped = false;
  std::uint64_t whole = 0, fraction = 0;
  int digits = 0, kept = 0;
  float value() const {
    float f = float(whole);
    if (kept) f += float(double(fraction) * kTenToMinus[kept]);
    return negative ? -f : f;
  }
};

bool parse(std::string_view s, NumberParts& n) {
  // A digit first, after an optional minus: assimp counts a line's numbers by their first character,
  // and one starting with '.' or '+' is not counted (the line is then refused or read short).
  std::size_t i = 0;
  n.negative = i < s.size() && s[i] == '-';
  if (n.negative) ++i;
  if (i == s.size() || !is_digit(s[i])) return false;
  for (; i < s.size() && is_digit(s[i]); ++i, ++n.digits) {
    if (n.digits == kIntegerDigits) return false;
    n.whole = n.whole * 10 + std::uint64_t(s[i] - '0');
  }
  if (i < s.size() && s[i] == '.') {
    ++i;
    for (; i < s.size() && is_digit(s[i]); ++i) {
      if (n.kept == kFractionDigits) {
        n.skipped = true;
        continue;
      }
      n.fraction = n.fraction * 10 + std::uint64_t(s[i] - '0'), ++n.kept;
    }
    if (n.kept == 0 && n.digits == 0) return false;
  } else if (n.digits == 0) {
    return false;
  }
  return i == s.size();
}

}  // namespace

std::optional<float> parse_obj_number(std::string_view text) {
  NumberParts n;
  if (!parse(text, n)) return std::nullopt;
  return n.value();
}

std::optional<double> parse_obj_coordinate(std::string_view text) {
  NumberParts n;
  if (!parse(text, n)) return std::nullopt;
  const float x = n.value();
  // The decimal as written, N / 10^k, with N < 10^6 (at most 6 significant digits): float(N) / 10^k is
  // then its nearest float (both operands exact, one rounding), and where that is x, the shortest
  // decimal of x is this one (two decimals of 6 significant digits are more than a float's spacing
  // apart, so no other rounds to x), whose nearest double is double(N) / 10^k. file_decimal's
  // to_chars and from_chars were most of the reading time.
  constexpr float kTenToF[7] = {1, 1e1f, 1e2f, 1e3f, 1e4f, 1e5f, 1e6f};
  constexpr double kTenTo[7] = {1, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6};
  constexpr std::uint64_t kSixDigits = 1000000;
  if (!n.skipped && n.kept <= 6 && n.whole < kSixDigits) {
    const std::uint64_t N = n.whole * std::uint64_t(kTenTo[n.kept]) + n.fraction;
    if (N < kSixDigits) {
      const float nearest = float(N) / kTenToF[n.kept];
      if ((n.negative ? -nearest : nearest) == x) {
        const double d = double(N) / kTenTo[n.kept];
        return n.negative ? -d : d;
      }
    }
  }
  return file_decimal(x);
}

std::optional<MeshData> read_plain_obj(const std::string& path, const MeshReadOptions& options) {
  const std::optional<std::string> text = read_file(path);
  if (!text) return std::nullopt;
  std::vector<Vec3> vertices;
  std::int64_t counts[3] = {0, 0, 0};  // v, vt, vn so far
  std::vector<Face> faces;
  std::vector<Material> materials;
  std::string mtl_path;
  std::vector<std::string> objects;
  int material = 0;  // assimp's DefaultMaterial until a usemtl
  int form = -1;      // the faces' corner form (corner()), once the first is read
  const bool ok = for_each_line(*text, [&](std::string_view line) {
    const Words w(line);
    if (w.overflow || w.count == 0) return false;
    const std::string_view key = w.word[0];
    float p[3];
    if (key == "v") {
      if (w.count != 4) return false;
      double c[3];
      for (int k = 0; k < 3; ++k) {
        const std::optional<double> x = parse_obj_coordinate(w.word[1 + k]);
        if (!x) return false;
        c[k] = *x;
      }
      vertices.push_back({c[0], c[1], c[2]});
      ++counts[0];
      return true;
    }
    if (key == "f") {
      if (w.count != 4) return false;
      Face face{};
      face.material = material;
      // One corner form in the whole file: assimp's meshes do not take faces with and without texture
      // coordinates or normals together.
      // Texture coordinates and normals must come before the faces that name them (assimp then reads
      // the face without them); positions may come after.
      for (int k = 0; k < 3; ++k) {
        const int f = corner(w.word[1 + k], counts, face.v[k], face.t[k], face.n[k]);
        if (f < 0 || (form != -1 && f != form) || face.t[k] >= counts[1] || face.n[k] >= counts[2]) return false;
        form = f;
      }
      faces.push_back(face);
      return true;
    }
    if (key == "vt") {
      ++counts[1];
      return numbers(w, 1, 2, p) || numbers(w, 1, 3, p);
    }
    if (key == "vn") {
      ++counts[2];
      return numbers(w, 1, 3, p);
    }
    if (key == "usemtl") {
      if (!name_line(line, w)) return false;
      for (std::size_t m = 0; m < materials.size(); ++m)
        if (materials[m].name == w.word[1]) {
          material = int(m) + 1;
          return true;
        }
      return false;  // no MTL read yet, or a name it does not define: assimp invents a material
    }
    if (key == "mtllib") {
      if (!name_line(line, w) || !mtl_path.empty()) return false;
      mtl_path = (std::filesystem::path(path).parent_path() / std::string(w.word[1])).lexically_normal().string();
      const std::optional<std::string> mtl = read_file(mtl_path);
      if (!mtl) return false;
      std::optional<std::vector<Material>> read = read_mtl(*mtl);
      if (!read) return false;
      materials = std::move(*read);
      return true;
    }
    if (key == "o") {
      // Assimp puts the faces after a repeated object name into the first object of that name.
      if (!name_line(line, w)) return false;
      for (const std::string& o : objects)
        if (o == w.word[1]) return false;
      objects.emplace_back(w.word[1]);
      return true;
    }
    if (key == "g" || key == "s") return name_line(line, w);
    return false;
  });
  // With an MTL, assimp gives the faces before the first usemtl the MTL's last material, even those
  // before the mtllib line: not followed here.
  if (!ok || faces.empty() || (!mtl_path.empty() && faces.front().material == 0)) return std::nullopt;

  MeshData out;
  out.materials.push_back({"DefaultMaterial", std::nullopt, Rgb()});
  for (const Material& m : materials)
    out.materials.push_back({m.name, Rgb(file_decimal(m.kd[0]), file_decimal(m.kd[1]), file_decimal(m.kd[2])),
                             Rgb(file_decimal(m.ke[0]), file_decimal(m.ke[1]), file_decimal(m.ke[2]))});
  if (faces.size() > kMaxMeshTriangles) return std::nullopt;
  out.triangles.reserve(faces.size());
  for (const Face& f : faces) {
    for (int k = 0; k < 3; ++k)
      if (f.v[k] >= counts[0] || f.t[k] >= counts[1] || f.n[k] >= counts[2]) return std::nullopt;
    const Vec3 &a = vertices[f.v[0]], &b = vertices[f.v[1]], &c = vertices[f.v[2]];
    if (is_degenerate(a, b, c)) {
      if (!options.skip_degenerate) return std::nullopt;  // assimp's path names the face
      ++out.skipped_degenerate;
      continue;
    }
    out.triangles.push_back({a, b, c, f.material});
  }
  if (out.triangles.empty()) return std::nullopt;
  out.files.push_back({std::filesystem::path(path).lexically_normal().string(), ""});
  if (!mtl_path.empty()) out.files.push_back({mtl_path, ""});
  return out;
}

}  // namespace hmcrad
