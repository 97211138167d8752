// Meshes: charts (coplanar faces merged into one element), the [[mesh]] section, the importer's checks on
// the broken models of assimp's test set, and correctness of mesh scenes against their parallelogram
// twins and Lambert's closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "hmcrad/chart.hpp"
#include "hmcrad/errors.hpp"
#include "hmcrad/evaluate.hpp"
#include "hmcrad/geometry.hpp"
#include "hmcrad/mesh.hpp"
#include "hmcrad/transport.hpp"
#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

class FtzEnvironment : public ::testing::Environment {
  void SetUp() override { enable_ftz_daz(); }
};
const auto* const kFtz = ::testing::AddGlobalTestEnvironment(new FtzEnvironment);

// Debian's assimp-testmodels (scripts/install-deps.sh --test installs it).
const std::string kModels = "/usr/share/assimp/models/";

// A temporary folder for the test's files, removed at the end.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    path = std::filesystem::temp_directory_path() /
           ("hmcrad-mesh-" + std::to_string(::getpid()) + "-" + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string write(const std::string& name, const std::string& text) const {
    std::ofstream(path / name) << text;
    return (path / name).string();
  }
};

// An n x n grid of quads, each two triangles, over [x0, x0 + size] x [z0, z0 + size] at height y,
// facing +y, as OBJ text.
std::string grid_obj(int n, double x0, double z0, double size, double y = 0) {
  std::ostringstream o;
  o.precision(17);
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) o << "v " << x0 + size * i / n << " " << y << " " << z0 + size * j / n << "\n";
  auto id = [&](int i, int j) { return j * (n + 1) + i + 1; };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      // Counter-clockwise seen from +y: (i, j) -> (i, j+1) -> (i+1, j+1) (z before x).
      o << "f " << id(i, j) << " " << id(i, j + 1) << " " << id(i + 1, j + 1) << "\n";
      o << "f " << id(i, j) << " " << id(i + 1, j + 1) << " " << id(i + 1, j) << "\n";
    }
  return o.str();
}

std::vector<MeshTriangle> grid_triangles(int n, double size) {
  std::vector<MeshTriangle> out;
  auto p = [&](int i, int j) { return Vec3(size * i / n, 0, size * j / n); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      out.push_back({p(i, j), p(i, j + 1), p(i + 1, j + 1), 0});
      out.push_back({p(i, j), p(i + 1, j + 1), p(i + 1, j), 0});
    }
  return out;
}

// ---- charts -------------------------------------------------------------------------------------

TEST(Charts, TwoTrianglesAndAFineGridGiveTheSameParallelogram) {
  const std::vector<Chart> two = build_charts(grid_triangles(1, 4));
  const std::vector<Chart> fine = build_charts(grid_triangles(100, 4));
  ASSERT_EQ(two.size(), 1u);
  ASSERT_EQ(fine.size(), 1u);
  EXPECT_EQ(fine[0].faces, 20000u);
  EXPECT_EQ(two[0].shape.kind, ShapeKind::parallelogram);
  EXPECT_EQ(fine[0].shape.origin, two[0].shape.origin);
  EXPECT_EQ(fine[0].shape.edge_u, two[0].shape.edge_u);
  EXPECT_EQ(fine[0].shape.edge_v, two[0].shape.edge_v);
  EXPECT_DOUBLE_EQ(fine[0].shape.area(), 16.0);
  EXPECT_NEAR(fine[0].shape.normal().y, 1.0, 1e-15);  // the faces' front
}

TEST(Charts, MinusZeroWeldsWithPlusZero) {
  // Equal positions weld whatever the sign of a zero coordinate, as they compare equal (a weld by the
  // positions' bits would keep them apart, and the two triangles would stay two charts).
  std::vector<MeshTriangle> t = grid_triangles(1, 4);
  ASSERT_EQ(t[1].a, Vec3(0, 0, 0));
  t[1].a = Vec3(-0.0, 0, -0.0);
  const std::vector<Chart> charts = build_charts(t);
  ASSERT_EQ(charts.size(), 1u);
  EXPECT_EQ(charts[0].shape.kind, ShapeKind::parallelogram);
}

TEST(Charts, LShapeStaysTriangles) {
  std::vector<MeshTriangle> t = grid_triangles(2, 2);
  t.erase(t.begin() + 6, t.end());  // three of the four cells: an L
  const std::vector<Chart> charts = build_charts(t);
  ASSERT_EQ(charts.size(), 6u);
  for (const Chart& c : charts) EXPECT_TRUE(c.shape.is_triangle());
}

TEST(Charts, ATriangleOfTrianglesBecomesOneTriangle) {
  // A triangle split at its edge midpoints into four.
  const Vec3 a(0, 0, 0), b(0, 0, 2), c(2, 0, 0), ab = (a + b) / 2, bc = (b + c) / 2, ca = (c + a) / 2;
  const std::vector<Chart> charts = build_charts({{a, ab, ca, 0}, {ab, b, bc, 0}, {ca, bc, c, 0}, {ab, bc, ca, 0}});
  ASSERT_EQ(charts.size(), 1u);
  EXPECT_TRUE(charts[0].shape.is_triangle());
  EXPECT_DOUBLE_EQ(charts[0].shape.area(), 2.0);
}

TEST(Charts, MaterialsFoldsAndHolesAreNotMerged) {
  std::vector<MeshTriangle> two_materials = grid_triangles(1, 1);
  two_materials[1].material = 1;
  EXPECT_EQ(build_charts(two_materials).size(), 2u);

  std::vector<MeshTriangle> folded = grid_triangles(1, 1);
  folded[1].c.y = 0.01;  // the second triangle tilts out of the plane
  EXPECT_EQ(build_charts(folded).size(), 2u);

  std::vector<MeshTriangle> ring = grid_triangles(3, 3);
  ring.erase(ring.begin() + 8, ring.begin() + 10);  // the centre cell: a square with a hole
  const std::vector<Chart> charts = build_charts(ring);
  EXPECT_EQ(charts.size(), 16u);

  std::vector<MeshTriangle> flipped = grid_triangles(1, 1);
  std::swap(flipped[1].b, flipped[1].c);  // inconsistent winding: one face shows its back
  EXPECT_EQ(build_charts(flipped).size(), 2u);
}

TEST(Charts, BoxFacesMergePerFace) {
  // scene1's OBJ: 6 room walls, 5 occluder faces and the lamp, each a quad of two triangles.
  const Scene scene = load_scene(fixtures::source_path("config/scene1-mesh.toml"));
  EXPECT_EQ(scene.patches.size(), 11u);
  EXPECT_EQ(scene.lights.size(), 1u);
  for (const Patch& p : scene.patches) EXPECT_EQ(p.shape.kind, ShapeKind::parallelogram) << p.name;
}

// ---- placement and the [[mesh]] section -----------------------------------------------------------

TEST(Placement, ScaleThenRotateXYZThenTranslate) {
  Placement p;
  p.scale = {2, 2, 2};
  p.rotation_degrees = {0, 90, 0};  // about y: x -> -z
  p.translation = {1, 0, 0};
  EXPECT_EQ(p.apply({1, 0, 0}), Vec3(1, 0, -2));  // quarter turns are exact
  p.rotation_degrees = {0, 0, 30};
  const Vec3 q = p.apply({1, 0, 0});
  EXPECT_NEAR(q.x, 1 + 2 * std::cos(kPi / 6), 1e-15);
  EXPECT_NEAR(q.y, 2 * std::sin(kPi / 6), 1e-15);
}

const char* kLight = R"(
[[light]]
name = "lamp"
origin = [0, 2, 0]
edge_u = [1, 0, 0]
edge_v = [0, 0, 1]
power = [10, 10, 10]
)";

TEST(MeshSection, PlacesAndDigestsTheFile) {
  TempDir dir;
  const std::string obj = dir.write("floor.obj", grid_obj(10, 0, 0, 1));
  const std::string scene_file = dir.write("s.toml", std::string(kLight) + R"(
[[mesh]]
name = "floor"
file = "floor.obj"
scale = 3
rotate = [0, 90, 0]
translate = [0, 1, 0]
reflectance = [0.25, 0.5, 0.75]
)");
  const Scene scene = load_scene(scene_file);
  ASSERT_EQ(scene.patches.size(), 1u);
  EXPECT_EQ(scene.patches[0].name, "floor.0");
  EXPECT_EQ(scene.patches[0].reflectance, Rgb(0.25, 0.5, 0.75));
  EXPECT_DOUBLE_EQ(scene.patches[0].shape.area(), 9.0);
  EXPECT_EQ(scene.patches[0].shape.origin.y, 1.0);
  ASSERT_EQ(scene.mesh_files.size(), 1u);
  EXPECT_EQ(scene.mesh_files[0].path, std::filesystem::path(obj).lexically_normal().string());
  EXPECT_EQ(scene.mesh_files[0].sha256.size(), 64u);
  // The digest follows the content.
  const std::string before = scene.mesh_files[0].sha256;
  dir.write("floor.obj", grid_obj(11, 0, 0, 1));
  EXPECT_NE(load_scene(scene_file).mesh_files[0].sha256, before);
}

TEST(MeshSection, Sha256OfKnownText) {
  TempDir dir;
  // sha256("abc"), FIPS 180-2 appendix B.1.
  EXPECT_EQ(sha256_file(dir.write("abc", "abc")), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(MeshSection, MaterialsFromTheFileAndOverrides) {
  const std::string base = std::string(kLight) + "[[mesh]]\nname = \"room\"\nfile = \"" +
                           fixtures::source_path("config/meshes/scene1-room.obj") + "\"\n";
  const Scene from_file = parse_scene(base, "s.toml");
  EXPECT_EQ(from_file.patches[0].reflectance, Rgb(0.8, 0.8, 0.8));  // Kd of "white", the floor
  EXPECT_EQ(from_file.patches[1].reflectance, Rgb(0.8, 0.7, 0.2));  // "yellow", the ceiling
  ASSERT_EQ(from_file.lights.size(), 2u);                          // the scene's lamp, the MTL's emitter
  EXPECT_NEAR(from_file.lights[1].power[0], 100.0, 1e-9);         // Ke 100 W/m^2 over 1 m^2
  EXPECT_EQ(from_file.mesh_files.size(), 2u);                      // the OBJ and its MTL

  const Scene overridden = parse_scene(base + "materials = { yellow = [0.1, 0.2, 0.3] }\n", "s.toml");
  EXPECT_EQ(overridden.patches.size(), from_file.patches.size());
  EXPECT_EQ(overridden.patches[0].reflectance, Rgb(0.8, 0.8, 0.8));
  EXPECT_EQ(overridden.patches[1].reflectance, Rgb(0.1, 0.2, 0.3));
}

TEST(MeshSection, LightMeshSharesItsPowerByArea) {
  TempDir dir;
  dir.write("floor.obj", grid_obj(1, 0, 0, 3));
  // Two panels facing down: 1 m^2 and 2 m^2.
  dir.write("panel.obj", "v 0 3 0\nv 1 3 0\nv 1 3 1\nv 0 3 1\nf 1 2 3 4\nv 0 3 2\nv 2 3 2\nv 2 3 3\nv 0 3 3\nf 5 6 7 8\n");
  const Scene scene = load_scene(dir.write("s.toml", R"(
[[mesh]]
name = "floor"
file = "floor.obj"
reflectance = [0.5, 0.5, 0.5]
[[mesh]]
name = "panel"
file = "panel.obj"
light = true
power = [60, 30, 0]
)"));
  ASSERT_EQ(scene.lights.size(), 2u);
  EXPECT_NEAR(scene.lights[0].power[0], 20, 1e-12);
  EXPECT_NEAR(scene.lights[1].power[0], 40, 1e-12);
  EXPECT_NEAR(scene.lights[1].power[1], 20, 1e-12);
  EXPECT_LT(scene.lights[0].shape.normal().y, 0);
  EXPECT_EQ(scene.mesh_files.size(), 2u);
}

void expect_scene_error(const std::string& text, const std::string& fragment) {
  try {
    parse_scene(text, "s.toml");
    FAIL() << "no error; expected one containing: " << fragment;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << "one line: " << e.what();
  }
}

const std::string kRoom = std::string(kLight) + "[[mesh]]\nname = \"room\"\nfile = \"" +
                          fixtures::source_path("config/meshes/scene1-room.obj") + "\"\n";

TEST(BadMeshSection, UnknownMaterialSuggestsTheClosest) {
  expect_scene_error(kRoom + "materials = { yelow = [0.1, 0.2, 0.3] }\n",
                     "s.toml:11:15: materials in [[mesh]] 'room': the mesh file has no material 'yelow'; did you mean 'yellow'?");
}

TEST(BadMeshSection, PowerWithoutLight) { expect_scene_error(kRoom + "power = [1, 1, 1]\n", "s.toml:11:9: power in [[mesh]] 'room': only a mesh with light = true"); }
TEST(BadMeshSection, LightWithoutPower) { expect_scene_error(kRoom + "light = true\n", "light in [[mesh]] 'room': a light mesh needs power"); }
TEST(BadMeshSection, NonPositiveScale) { expect_scene_error(kRoom + "scale = [1, -1, 1]\n", "scale in [[mesh]] 'room': must be positive"); }
TEST(BadMeshSection, UnknownKey) { expect_scene_error(kRoom + "translat = [0, 0, 0]\n", "unknown key 'translat' in [[mesh]]; did you mean 'translate'?"); }
TEST(BadMeshSection, MissingFile) { expect_scene_error(std::string(kLight) + "[[mesh]]\nname = \"m\"\nfile = \"nope.obj\"\n", "nope.obj: cannot read the mesh file: No such file or directory"); }
TEST(BadMeshSection, NoReflectanceAnywhere) {
  expect_scene_error(std::string(kLight) + "[[mesh]]\nname = \"w\"\nfile = \"" + kModels + "OBJ/WusonOBJ.obj\"\n",
                     "material 'DefaultMaterial' of " + kModels + "OBJ/WusonOBJ.obj has no diffuse colour; give reflectance");
}
TEST(BadMeshSection, DuplicateElementName) {
  expect_scene_error(kRoom + "[[patch]]\nname = \"room.3\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 1]\nreflectance = [0.5, 0.5, 0.5]\n",
                     "duplicate name 'room.3'");
}

// ---- the importer's checks: assimp's broken test models ------------------------------------------

void expect_mesh_error(const std::string& model, const std::string& fragment, MeshReadOptions options = {}) {
  const std::string path = kModels + model;
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is missing: install assimp-testmodels (scripts/install-deps.sh --test)";
  try {
    read_mesh_file(path, options);
    FAIL() << path << ": read without error; expected one containing: " << fragment;
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(path + ": ", 0), 0u) << "names the file first: " << what;
    EXPECT_NE(what.find(fragment), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }
}

TEST(BadModels, EmptyFiles) {
  expect_mesh_error("invalid/empty.obj", "cannot import");
  expect_mesh_error("invalid/empty.ply", "cannot import");
  expect_mesh_error("invalid/empty.3ds", "cannot import");
  expect_mesh_error("invalid/empty.off", "cannot import");
}
TEST(BadModels, ObjIndexOutOfRange) { expect_mesh_error("invalid/malformed.obj", "Invalid face index"); }
TEST(BadModels, ObjEmptyFace) { expect_mesh_error("invalid/malformed2.obj", "had to repair the file (Obj: Ignoring empty face)"); }
TEST(BadModels, ObjMaterialNothingDefinesHasNoColour) {
  // The importer invents a grey material for "usemtl Default" without an MTL: it is not the file's.
  expect_scene_error(std::string(kLight) + "[[mesh]]\nname = \"b\"\nfile = \"" + kModels + "OBJ/box.obj\"\n",
                     "material 'Default' of " + kModels + "OBJ/box.obj has no diffuse colour");
  EXPECT_NO_THROW(parse_scene(std::string(kLight) + "[[mesh]]\nname = \"b\"\nfile = \"" + kModels +
                                  "OBJ/box.obj\"\nreflectance = [0.5, 0.5, 0.5]\n",
                              "s.toml"));
}
TEST(BadModels, AbsurdFaceCount) { expect_mesh_error("invalid/OutOfMemory.off", "vertices but the file has only 309 bytes; the file is corrupt"); }
TEST(BadModels, GltfIndexOutOfRange) {
  expect_mesh_error("glTF2/IndexOutOfRange/IndexOutOfRange.gltf", "out-of-range indices");
  expect_mesh_error("glTF2/IndexOutOfRange/AllIndicesOutOfRange.gltf", "cannot import");
}
TEST(BadModels, GltfMissingBin) { expect_mesh_error("glTF2/MissingBin/BoxTextured.gltf", "could not open referenced file"); }
TEST(BadModels, GltfIncorrectVertexArrays) { expect_mesh_error("glTF2/IncorrectVertexArrays/Cube.gltf", "Some vertices were dropped"); }
TEST(BadModels, GltfInfiniteVertex) { expect_mesh_error("glTF2/BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "vertex 0 is not finite (-inf"); }
TEST(BadModels, GltfSchemaAndTypeFailures) {
  expect_mesh_error("glTF2/SchemaFailures/sceneWrongType.gltf", "was not of type");
  for (const char* f : {"badArray", "badNumber", "badObject", "badString", "badUint"})
    expect_mesh_error(std::string("glTF2/wrongTypes/") + f + ".gltf", "was not of type");
}
TEST(BadModels, PointsOnly) {
  expect_mesh_error("PLY/pond.0.ply", "cannot import: Validation failed: Mesh  contains no faces");
  expect_mesh_error("PLY/points.ply", "cannot import: Validation failed: Mesh  contains no faces");
  expect_mesh_error("OBJ/testpoints.obj", "has no triangles (only 24 points or lines)");
  TempDir dir;
  const std::string lines = dir.write("lines.obj", "o wire\nv 0 0 0\nv 1 0 0\nv 1 1 0\nl 1 2\nl 2 3\n");
  try {
    read_mesh_file(lines);
    FAIL() << "a file of lines read without error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), lines + ": has no triangles (only 2 points or lines); a mesh must have surfaces");
  }
}
TEST(BadModels, DegenerateTrianglesAreReportedOrSkippedOnRequest) {
  expect_mesh_error("OBJ/spider.obj", "face 0 is degenerate (zero area");
  MeshReadOptions skip;
  skip.skip_degenerate = true;
  const MeshData spider = read_mesh_file(kModels + "OBJ/spider.obj", skip);
  EXPECT_GT(spider.skipped_degenerate, 0u);
  EXPECT_GT(spider.triangles.size(), 1000u);
}

TEST(GoodModels, RealModelsReadWithTheirMaterials) {
  const MeshData wuson = read_mesh_file(kModels + "OBJ/WusonOBJ.obj");
  EXPECT_EQ(wuson.triangles.size(), 3732u);
  const MeshData ply = read_mesh_file(kModels + "PLY/Wuson.ply");
  EXPECT_EQ(ply.triangles.size(), 3732u);
  MeshReadOptions skip;
  skip.skip_degenerate = true;
  const MeshData engine = read_mesh_file(kModels + "glTF2/2CylinderEngine-glTF-Binary/2CylinderEngine.glb", skip);
  EXPECT_GT(engine.triangles.size(), 100000u);
  bool coloured = false;
  for (const MeshMaterial& m : engine.materials) coloured |= m.diffuse.has_value();
  EXPECT_TRUE(coloured) << "glTF base colours are read";
}

// ---- correctness on mesh scenes -----------------------------------------------------------------

// Per-surface flux (W) and its standard error, from per-photon sums: a photon may hit a surface more
// than once, so its total on the surface is the sample.
struct SurfaceFlux {
  std::vector<double> flux, se;
};

struct PerPhotonSink : HitSink {
  std::vector<double> now;
  void record(const Hit& hit) override { now[hit.patch] += hit.weight.sum(); }
};

SurfaceFlux surface_flux(const Scene& scene, std::uint64_t seed, int photons) {
  Scene s = scene;
  s.settings.seed = seed;
  const Geometry geometry(s);
  const Tracer tracer(s, geometry);
  const std::size_t n = s.patches.size();
  PerPhotonSink sink;
  sink.now.assign(n, 0);
  std::vector<double> sum(n, 0), sum_sq(n, 0);
  for (int i = 0; i < photons; ++i) {
    TraceStats stats;
    tracer.trace(i, sink, stats);
    for (std::size_t p = 0; p < n; ++p) {
      sum[p] += sink.now[p];
      sum_sq[p] += sink.now[p] * sink.now[p];
      sink.now[p] = 0;
    }
  }
  SurfaceFlux out;
  const double w = tracer.watts_per_weight() / photons;
  for (std::size_t p = 0; p < n; ++p) {
    out.flux.push_back(sum[p] * w);
    out.se.push_back(std::sqrt((sum_sq[p] - sum[p] * sum[p] / photons) / (photons - 1.0)) * tracer.watts_per_weight() /
                     std::sqrt(double(photons)));
  }
  return out;
}

// The patch of `other` covering the same point set (corners) with the same front.
int matching_patch(const Patch& p, const Scene& other) {
  auto corners = [](const Shape& q) {
    std::set<std::array<double, 3>> c;
    for (const Vec3& v : {q.origin, q.origin + q.edge_u, q.origin + q.edge_v, q.origin + q.edge_u + q.edge_v})
      c.insert({v.x, v.y, v.z});
    return c;
  };
  for (std::size_t i = 0; i < other.patches.size(); ++i)
    if (corners(other.patches[i].shape) == corners(p.shape) && length(other.patches[i].shape.normal() - p.shape.normal()) < 1e-12)
      return static_cast<int>(i);
  return -1;
}

// scene1 from an OBJ against the parallelogram scene1, with independent seeds: each surface's flux
// agrees within 4 combined standard errors (a false alarm about once in 16,000 surfaces).
TEST(MeshCorrectness, Scene1AsObjMatchesTheParallelogramScene) {
  const Scene parallelograms = load_scene(fixtures::source_path("config/scene1.toml"));
  const Scene mesh = load_scene(fixtures::source_path("config/scene1-mesh.toml"));
  ASSERT_EQ(mesh.patches.size(), parallelograms.patches.size());
  ASSERT_NEAR(mesh.total_power(), parallelograms.total_power(), 1e-9);
  const int photons = 200000;
  const SurfaceFlux a = surface_flux(parallelograms, 1, photons), b = surface_flux(mesh, 2, photons);
  for (std::size_t p = 0; p < parallelograms.patches.size(); ++p) {
    const int q = matching_patch(parallelograms.patches[p], mesh);
    ASSERT_GE(q, 0) << parallelograms.patches[p].name << " has no twin in the mesh scene";
    const double se = std::hypot(a.se[p], b.se[q]);
    EXPECT_NEAR(b.flux[q], a.flux[p], 4 * se) << parallelograms.patches[p].name;
  }
}

// Energy balance on the closed mesh room with roulette: the mean per-photon difference emitted minus
// accounted is zero within 5 standard errors (as tests/test_transport.cpp does for scene1).
TEST(MeshCorrectness, EnergyBalanceOnTheClosedMeshRoom) {
  const Scene scene = load_scene(fixtures::source_path("config/scene1-mesh.toml"));
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  fixtures::NullSink sink;
  const int photons = 200000;
  double sum = 0, sum_sq = 0;
  std::uint64_t escaped = 0;
  for (int i = 0; i < photons; ++i) {
    TraceStats one;
    tracer.trace(i, sink, one);
    const double d = (one.emitted - (one.absorbed_surfaces + one.absorbed_lights + one.escaped + one.capped)).sum();
    sum += d;
    sum_sq += d * d;
    escaped += one.escaped_photons;
  }
  EXPECT_EQ(escaped, 0u) << "the mesh room is watertight";
  const double mean = sum / photons, var = (sum_sq - sum * sum / photons) / (photons - 1);
  EXPECT_LT(std::abs(mean), 5 * std::sqrt(var / photons));
}

// open-floor with the floor as a 50 x 50 grid (5,000 triangles) against Lambert's closed form: the
// flux onto the floor within 4 standard errors (a photon hits the floor at most once, so the per-photon
// floor weight is 0 or the emission weight and the standard error follows from the sums).
TEST(MeshCorrectness, TessellatedOpenFloorMatchesLambert) {
  TempDir dir;
  dir.write("floor.obj", grid_obj(50, -2, -2, 4));
  const Scene scene = load_scene(dir.write("s.toml", R"(
[[mesh]]
name = "floor"
file = "floor.obj"
reflectance = [0.5, 0.5, 0.5]
[[light]]
name = "light"
origin = [-0.5, 2, -0.5]
edge_u = [1, 0, 0]
edge_v = [0, 0, 1]
power = [100, 100, 100]
)"));
  ASSERT_EQ(scene.patches.size(), 1u);
  const int photons = 400000;
  const SurfaceFlux measured = surface_flux(scene, 1, photons);
  // The closed form integrated over the floor with the midpoint rule on 200 x 200 cells (its own
  // error, about 1e-5 relative, is far below the noise).
  const Patch& floor = scene.patches[0];
  double exact = 0;
  const int cells = 200;
  for (int j = 0; j < cells; ++j)
    for (int i = 0; i < cells; ++i)
      exact += closed_form_irradiance(scene.lights[0], floor.shape.point((i + 0.5) / cells, (j + 0.5) / cells),
                                      floor.shape.normal())
                   .sum() *
               floor.shape.area() / (cells * cells);
  std::cout << "tessellated open-floor: flux " << measured.flux[0] << " W, closed form " << exact << " W, z = "
            << (measured.flux[0] - exact) / measured.se[0] << "\n";
  EXPECT_NEAR(measured.flux[0], exact, 4 * measured.se[0]);
}

}  // namespace
}  // namespace hmcrad
