// The plain OBJ reader against assimp: the same MeshData to the bit on every OBJ file it accepts, and
// every file outside its subset left to assimp.
#include "hmcrad/obj_reader.hpp"

#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <vector>

#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

const std::string kModels = "/usr/share/assimp/models/OBJ/";

struct TempDir {
  std::filesystem::path path;
  TempDir() {
    char tmpl[] = "/tmp/hmcrad-obj-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return (path / name).string();
  }
};

std::uint64_t bits(double x) {
  std::uint64_t b;
  std::memcpy(&b, &x, sizeof b);
  return b;
}

void expect_same_bits(const Vec3& a, const Vec3& b, const std::string& what) {
  EXPECT_EQ(bits(a.x), bits(b.x)) << what;
  EXPECT_EQ(bits(a.y), bits(b.y)) << what;
  EXPECT_EQ(bits(a.z), bits(b.z)) << what;
}

// Reads `path` with both readers; the plain reader must accept it (or, with `plain_accepts` false, leave
// it to assimp) and agree with assimp on everything.
void expect_same_as_assimp(const std::string& path, bool plain_accepts = true, MeshReadOptions options = {}) {
  SCOPED_TRACE(path);
  const std::optional<MeshData> plain = read_plain_obj(path, options);
  ASSERT_EQ(plain.has_value(), plain_accepts);
  if (!plain) return;
  const MeshData reference = import_mesh_file(path, options);
  ASSERT_EQ(plain->triangles.size(), reference.triangles.size());
  for (std::size_t i = 0; i < reference.triangles.size(); ++i) {
    const MeshTriangle &p = plain->triangles[i], &r = reference.triangles[i];
    const std::string what = "triangle " + std::to_string(i);
    expect_same_bits(p.a, r.a, what);
    expect_same_bits(p.b, r.b, what);
    expect_same_bits(p.c, r.c, what);
    ASSERT_EQ(p.material, r.material) << what;
  }
  ASSERT_EQ(plain->materials.size(), reference.materials.size());
  for (std::size_t m = 0; m < reference.materials.size(); ++m) {
    const MeshMaterial &p = plain->materials[m], &r = reference.materials[m];
    EXPECT_EQ(p.name, r.name);
    ASSERT_EQ(p.diffuse.has_value(), r.diffuse.has_value()) << p.name;
    for (int ch = 0; ch < kChannels; ++ch) {
      if (p.diffuse) EXPECT_EQ(bits((*p.diffuse)[ch]), bits((*r.diffuse)[ch])) << p.name;
      EXPECT_EQ(bits(p.emission[ch]), bits(r.emission[ch])) << p.name;
    }
  }
  ASSERT_EQ(plain->files.size(), reference.files.size());
  for (std::size_t f = 0; f < reference.files.size(); ++f) EXPECT_EQ(plain->files[f].path, reference.files[f].path);
  EXPECT_EQ(plain->skipped_degenerate, reference.skipped_degenerate);
  EXPECT_EQ(plain->skipped_points_and_lines, reference.skipped_points_and_lines);
}

TEST(ObjReader, NumbersFollowAssimpsArithmetic) {
  // Short decimals are the nearest float; the integer and fraction parts are rounded apart, so a long
  // one can be a float away from it (1.0000001 is 1 + float(1e-7), not the float nearest 1.0000001).
  EXPECT_EQ(*parse_obj_number("0.5"), 0.5f);
  EXPECT_EQ(*parse_obj_number("-2.25"), -2.25f);
  EXPECT_EQ(*parse_obj_number("7."), 7.0f);
  EXPECT_EQ(*parse_obj_number("16777217.5"), float(16777217.0f) + 0.5f);
  EXPECT_EQ(*parse_obj_number("0.1234567890123456789"), float(123456789012345.0 * 1e-15));
  for (const char* bad : {"", "-", ".", "+3", ".25", "-.5", "1e5", "1.5e-3", "nan", "inf", "1,5", "1.5x", "0x10", "1234567890123456789"})
    EXPECT_FALSE(parse_obj_number(bad).has_value()) << bad;
}

TEST(ObjReader, CoordinatesAreTheDecimalsOfAssimpsFloats) {
  // The shortcut for short decimals against printing the float (file_decimal), on random numbers of 1
  // to 10 significant digits, in every position of the point, signed and not, with trailing zeros.
  std::mt19937_64 rng(11);
  std::uniform_int_distribution<int> digits(1, 10), coin(0, 1);
  for (int i = 0; i < 200000; ++i) {
    std::string text = coin(rng) ? "-" : "";
    const int n = digits(rng), point = std::uniform_int_distribution<int>(0, n)(rng);
    for (int d = 0; d < n; ++d) {
      if (d == point) text += d == 0 ? "0." : ".";
      text += char('0' + std::uniform_int_distribution<int>(0, 9)(rng));
    }
    const std::optional<double> fast = parse_obj_coordinate(text);
    ASSERT_TRUE(fast.has_value()) << text;
    ASSERT_EQ(bits(*fast), bits(file_decimal(*parse_obj_number(text)))) << text;
  }
}

TEST(ObjReader, SameAsAssimpOnTheOffice) {
  // scripts/make-office.py's 10^5 triangles: the file this reader is for.
  const TempDir dir;
  const std::string command = "python3 " + fixtures::source_path("scripts/make-office.py") + " " + dir.path.string() + " > /dev/null";
  ASSERT_EQ(std::system(command.c_str()), 0) << command;
  expect_same_as_assimp((dir.path / "meshes/office.obj").string());
}

TEST(ObjReader, LeavesTheShippedQuadsToAssimp) {
  // Assimp splits a quad along the diagonal from its concave corner, if any: its own arithmetic, not
  // reproduced here.
  for (const char* file : {"config/meshes/room.obj", "config/meshes/scene1-room.obj"})
    expect_same_as_assimp(fixtures::source_path(file), false);
  expect_same_as_assimp(fixtures::source_path("config/meshes/floor-2.obj"));  // two triangles
}

TEST(ObjReader, SameAsAssimpOnTheAssimpModelsItAccepts) {
  if (!std::filesystem::exists(kModels)) GTEST_FAIL() << kModels << " is missing: install assimp-testmodels";
  // WusonOBJ: no MTL (DefaultMaterial), v/t/n corners; spider: degenerate faces, skipped and counted.
  expect_same_as_assimp(kModels + "WusonOBJ.obj");
  MeshReadOptions skip;
  skip.skip_degenerate = true;
  expect_same_as_assimp(kModels + "spider.obj", true, skip);
  expect_same_as_assimp(kModels + "spider.obj", false);  // assimp's path names the degenerate face
  // Quads and polygons, points and lines, vertex colours, 'usemtl' before 'mtllib', materials without
  // Kd, UTF-16, names with spaces, a repeated object name: outside the subset.
  for (const char* file : {"box.obj", "box_UTF16BE.obj", "box_longline.obj", "box_mat_with_spaces.obj",
                           "box_without_lineending.obj", "concave_polygon.obj", "cube_mtllib_after_g.obj",
                           "cube_usemtl.obj", "cube_with_vertexcolors.obj", "cube_with_vertexcolors_uni.obj",
                           "empty_mat.obj", "multiple_spaces.obj", "number_formats.obj", "point_cloud.obj",
                           "regr01.obj", "regr_3429812.obj", "space_in_material_name.obj", "testline.obj",
                           "testmixed.obj", "testpoints.obj"})
    if (read_plain_obj(kModels + file, {}))
      expect_same_as_assimp(kModels + file);
}

TEST(ObjReader, SameAsAssimpOnGeneratedFiles) {
  // Random coordinates with 1 to 19 fraction digits (past assimp's 15), each corner form in a file of
  // its own, negative indices, vertices after the faces that use them, groups, objects, smoothing
  // lines, materials switched back and forth, comments, CRLF line ends.
  const TempDir dir;
  dir.write("m.mtl",
            "# materials\nnewmtl a\nKd 0.8 0.2 0.1\nKs 0.5 0.5 0.5\nNs 10\nillum 2\n\nnewmtl b\nKd 0.3 0.3 0.3\n"
            "Ke 12.5 10 0.333333333333333333\nd 1\nnewmtl c\nKd 0.123456789 1 0\n");
  for (int form = 0; form < 4; ++form) {
    SCOPED_TRACE("corner form " + std::to_string(form));
    std::mt19937_64 rng(7 + form);
    std::uniform_real_distribution<double> u(-1000, 1000);
    std::uniform_int_distribution<int> digits(1, 19);
    std::ostringstream obj;
    obj << "# generated\nmtllib m.mtl\nusemtl a\n";
    const int n = 2000;
    int written = 0;
    const auto corner = [&](int v, bool relative) {
      const std::string i = relative ? std::to_string(v - written - 1) : std::to_string(v);
      const std::string t = relative ? "-1" : "1";
      return form == 0 ? i : form == 1 ? i + "/" + t : form == 2 ? i + "//" + t : i + "/" + t + "/" + t;
    };
    for (int i = 0; i < n; ++i) {
      if (i % 500 == 0) obj << (i % 1000 ? "g group" : "o object") << i << "\ns " << (i % 3) << "\n";
      if (i % 7 == 0) obj << "usemtl " << "abc"[i % 3] << "\n";
      for (int v = 0; v < 3; ++v) {
        obj.precision(digits(rng));
        obj << std::fixed << "v " << u(rng) << " " << u(rng) << " " << u(rng) << (i % 11 == 0 ? "\r\n" : "\n");
        obj << "vt 0.5 0.5\nvn 0 1 0\n";
        ++written;
      }
      const int b = written - 2;  // the 1-based index of this triangle's first vertex
      const bool relative = i % 2;
      obj << "f " << corner(b, relative) << (i % 4 == 3 ? "\t" : " ") << corner(b + 1, relative) << "  "
          << corner(b + 2, relative) << "\n";
    }
    obj << "f " << corner(1, false) << " " << corner(2, false) << " " << corner(written + 1, false)
        << "\nv 1.5 2.5 3.5\n";  // a face naming a vertex defined after it
    expect_same_as_assimp(dir.write("generated.obj", obj.str()));
  }
  expect_same_as_assimp(dir.write("plain.obj", "v 0 0 0\nv 1 0 0\nv 0 0 1\nf 1 3 2\n"));  // no o, no usemtl
}

TEST(ObjReader, LeavesWhatIsOutsideTheSubsetOrWrongToAssimp) {
  const TempDir dir;
  dir.write("m.mtl", "newmtl a\nKd 0.5 0.5 0.5\n");
  const std::string tri = "v 0 0 0\nv 1 0 0\nv 0 0 1\n";
  for (const std::string& text : std::vector<std::string>{
           tri + "f 1 2 3 4\n",                          // a quad (assimp chooses its diagonal)
           tri + "l 1 2\nf 1 2 3\n",                      // a line
           tri + "f 1 2 4\n",                             // an index out of range
           tri + "f 1 2 0\n",                             // index 0
           tri + "f 1/1 2/1 3/1\n",                       // a texture index with no vt
           tri + "f 1 2/1 3\n",                           // mixed corner forms
           tri + "vt 0 0\nf 1 2 3\nf 1/1 2/1 3/1\n",       // faces of two corner forms
           tri + "f 01 2 3\n",                            // a leading zero (assimp reads two indices)
           tri + "f 1/1 2/1 3/1\nvt 0 0\n",               // a texture coordinate after its face
           "v .5 0 0\n" + tri + "f 2 3 4\n",             // a number starting with '.'
           "mtllib m.mtl \n" + tri + "f 1 2 3\n",         // trailing whitespace (assimp keeps it in the name)
           "mtllib m.mtl\n" + tri + "f 1 2 3\nusemtl a\nf 1 2 3\n",  // a face before the first usemtl
           "v 0 0 0 1\n" + tri + "f 2 3 4\n",             // four coordinates
           "v 1e-3 0 0\n" + tri + "f 2 3 4\n",            // an exponent
           tri + "usemtl a\nf 1 2 3\n",                   // usemtl before any mtllib
           "mtllib m.mtl\n" + tri + "usemtl zz\nf 1 2 3\n",  // a material the MTL does not define
           "mtllib nope.mtl\n" + tri + "f 1 2 3\n",        // a missing MTL
           tri + "o a\nf 1 2 3\no b\nf 1 2 3\no a\nf 1 2 3\n",  // a repeated object name
           tri + "f 1 2 3 # comment\n",                    // a comment after a face
           " " + tri + "f 1 2 3\n",                        // leading whitespace
           tri + "f 1 2 \\\n3\n",                          // a continued line
           tri + "vp 0.5\nf 1 2 3\n",                      // an unknown keyword
           tri,                                            // no faces
           std::string("v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),  // degenerate (assimp's path names it)
       }) {
    const std::string path = dir.write("t.obj", text);
    EXPECT_FALSE(read_plain_obj(path, {}).has_value()) << text;
  }
  dir.write("bad.mtl", "newmtl a\nKd 1.5 0.5 0.5\n");  // a reflectance above 1: assimp's path says so
  EXPECT_FALSE(read_plain_obj(dir.write("t.obj", "mtllib bad.mtl\n" + tri + "f 1 2 3\n"), {}).has_value());
}

}  // namespace
}  // namespace hmcrad
