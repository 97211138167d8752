// The scene loader: the shipped scenes match SCENES.md exactly, every [run] key round-trips, and every
// kind of bad input is refused with a one-line "FILE:LINE:COLUMN: ..." message at the right place.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>

#include "hmcrad/errors.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad {
namespace {

const std::string kConfig = std::string(HMCRAD_SOURCE_DIR) + "/config/";

// ---- helpers --------------------------------------------------------------------------------------

struct Box3 {
  Vec3 lo, hi;
};

// The axis-aligned bounds of a parallelogram's four corners.
Box3 bounds(const Parallelogram& p) {
  Box3 b{p.origin, p.origin};
  for (const Vec3& c : {p.point(1, 0), p.point(0, 1), p.point(1, 1)}) {
    b.lo = {std::min(b.lo.x, c.x), std::min(b.lo.y, c.y), std::min(b.lo.z, c.z)};
    b.hi = {std::max(b.hi.x, c.x), std::max(b.hi.y, c.y), std::max(b.hi.z, c.z)};
  }
  return b;
}

void expect_near(const Vec3& a, const Vec3& b, const std::string& what) {
  EXPECT_NEAR(a.x, b.x, 1e-12) << what;
  EXPECT_NEAR(a.y, b.y, 1e-12) << what;
  EXPECT_NEAR(a.z, b.z, 1e-12) << what;
}

// An axis-aligned rectangle exactly covering [lo, hi] (flat in one axis), with the given front.
void expect_rectangle(const Parallelogram& p, const Vec3& lo, const Vec3& hi, const Vec3& normal,
                      const std::string& what) {
  const Box3 b = bounds(p);
  expect_near(b.lo, lo, what + " lo");
  expect_near(b.hi, hi, what + " hi");
  expect_near(p.normal(), normal, what + " normal");
  const Vec3 d = hi - lo;
  const double expected_area = (d.x == 0 ? 1 : d.x) * (d.y == 0 ? 1 : d.y) * (d.z == 0 ? 1 : d.z);
  EXPECT_NEAR(p.area(), expected_area, 1e-12) << what << " area (a skewed parallelogram would differ)";
}

const Patch& patch_named(const Scene& s, const std::string& name) {
  for (const Patch& p : s.patches)
    if (p.name == name) return p;
  ADD_FAILURE() << "no patch " << name;
  static const Patch none{};
  return none;
}

// The room shared by scene1 and scene2: 5 x 4 x 5 m, every front facing inwards.
void expect_room(const Scene& s) {
  const Rgb grey{0.5, 0.5, 0.5};
  struct Wall {
    const char* name;
    Vec3 lo, hi, normal;
    Rgb rho;
  };
  const Wall walls[] = {
      {"floor", {0, 0, 0}, {5, 0, 5}, {0, 1, 0}, {0.8, 0.8, 0.8}},
      {"ceiling", {0, 4, 0}, {5, 4, 5}, {0, -1, 0}, {0.8, 0.7, 0.2}},
      {"wall-x0", {0, 0, 0}, {0, 4, 5}, {1, 0, 0}, grey},
      {"wall-x5", {5, 0, 0}, {5, 4, 5}, {-1, 0, 0}, grey},
      {"wall-back", {0, 0, 0}, {5, 4, 0}, {0, 0, 1}, grey},
      {"wall-front", {0, 0, 5}, {5, 4, 5}, {0, 0, -1}, grey},
  };
  const Vec3 room_centre{2.5, 2, 2.5};
  for (const Wall& w : walls) {
    const Patch& p = patch_named(s, w.name);
    expect_rectangle(p.shape, w.lo, w.hi, w.normal, w.name);
    EXPECT_EQ(p.reflectance, w.rho) << w.name;
    EXPECT_GT(dot(p.shape.normal(), room_centre - p.shape.point(0.5, 0.5)), 0) << w.name << " faces into the room";
  }
}

void expect_camera(const Scene& s) {
  ASSERT_TRUE(s.camera.has_value());
  EXPECT_EQ(s.camera->eye, Vec3(2.5, 2.2, 4.95));
  EXPECT_EQ(s.camera->look_at, Vec3(2.5, 1.4, 0.0));
  EXPECT_EQ(s.camera->up, Vec3(0, 1, 0));
  EXPECT_EQ(s.camera->vfov_degrees, 65);
  EXPECT_EQ(s.camera->width, 640);
  EXPECT_EQ(s.camera->height, 512);
}

// A small valid scene to break one thing in: a floor and a light.
const std::string kFloor =
    "[[patch]]\n"
    "name = \"floor\"\n"
    "origin = [0, 0, 0]\n"
    "edge_u = [0, 0, 1]\n"
    "edge_v = [1, 0, 0]\n"
    "reflectance = [0.5, 0.5, 0.5]\n";
const std::string kLight =
    "[[light]]\n"
    "name = \"lamp\"\n"
    "origin = [0, 1, 0]\n"
    "edge_u = [1, 0, 0]\n"
    "edge_v = [0, 0, 1]\n"
    "power = [1, 1, 1]\n";

// The 1-based line and column where `needle` first occurs in `text` (+ `shift` columns).
std::pair<int, int> position_of(const std::string& text, const std::string& needle, int shift = 0) {
  const std::size_t at = text.find(needle);
  EXPECT_NE(at, std::string::npos) << "test bug: '" << needle << "' not in the text";
  int line = 1;
  std::size_t line_start = 0;
  for (std::size_t i = 0; i < at; ++i)
    if (text[i] == '\n') ++line, line_start = i + 1;
  return {line, static_cast<int>(at - line_start) + 1 + shift};
}

std::string error_of(const std::string& text) {
  try {
    parse_scene(text, "bad.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "accepted:\n" << text;
  return "";
}

// The message is one line, starts "bad.toml:LINE:COLUMN: " and contains `phrase`.
void expect_error_at(const std::string& text, int line, int column, const std::string& phrase) {
  const std::string message = error_of(text);
  const std::string where = "bad.toml:" + std::to_string(line) + ":" + std::to_string(column) + ": ";
  EXPECT_EQ(message.rfind(where, 0), 0u) << "expected at " << where << "\n got: " << message;
  EXPECT_NE(message.find(phrase), std::string::npos) << "expected '" << phrase << "'\n got: " << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
}

// The error sits at the first occurrence of `needle` (plus `shift` columns).
void expect_error(const std::string& text, const std::string& needle, const std::string& phrase, int shift = 0) {
  const auto [line, column] = position_of(text, needle, shift);
  expect_error_at(text, line, column, phrase);
}

// ---- the shipped scenes ---------------------------------------------------------------------------

TEST(SceneFiles, Scene1MatchesScenesMd) {
  const Scene s = load_scene(kConfig + "scene1.toml");
  EXPECT_EQ(s.path, kConfig + "scene1.toml");
  EXPECT_NE(s.text.find("[[box]]"), std::string::npos);
  ASSERT_EQ(s.patches.size(), 11u);  // 6 room surfaces + 5 box faces
  expect_room(s);

  ASSERT_EQ(s.lights.size(), 1u);
  expect_rectangle(s.lights[0].shape, {2, 3.99, 2}, {3, 3.99, 3}, {0, -1, 0}, "light");
  EXPECT_EQ(s.lights[0].power, Rgb(100, 100, 100));
  EXPECT_DOUBLE_EQ(s.total_power(), 300);

  ASSERT_EQ(s.spheres.size(), 1u);
  EXPECT_EQ(s.spheres[0].centre, Vec3(3.4, 1.3, 3.2));
  EXPECT_EQ(s.spheres[0].radius, 0.6);
  EXPECT_EQ(s.spheres[0].ior, 1.5);

  expect_camera(s);
  EXPECT_EQ(s.settings.photons, 1000000u);
  EXPECT_EQ(s.settings.seed, 1u);
  EXPECT_EQ(s.settings.method, "variance+multistage");
}

TEST(SceneFiles, Scene1OccluderHasFiveOutwardFaces) {
  const Scene s = load_scene(kConfig + "scene1.toml");
  const Rgb grey{0.5, 0.5, 0.5};
  int faces = 0;
  const Vec3 box_centre{1.5, 0.75, 1.5};
  for (const Patch& p : s.patches) {
    if (p.name.rfind("occluder.", 0) != 0) continue;
    ++faces;
    EXPECT_EQ(p.reflectance, grey) << p.name;
    EXPECT_LT(dot(p.shape.normal(), box_centre - p.shape.point(0.5, 0.5)), 0) << p.name << " faces outwards";
  }
  EXPECT_EQ(faces, 5);
  expect_rectangle(patch_named(s, "occluder.top").shape, {1, 1.5, 1}, {2, 1.5, 2}, {0, 1, 0}, "top");
  expect_rectangle(patch_named(s, "occluder.x-").shape, {1, 0, 1}, {1, 1.5, 2}, {-1, 0, 0}, "x-");
  expect_rectangle(patch_named(s, "occluder.x+").shape, {2, 0, 1}, {2, 1.5, 2}, {1, 0, 0}, "x+");
  expect_rectangle(patch_named(s, "occluder.z-").shape, {1, 0, 1}, {2, 1.5, 1}, {0, 0, -1}, "z-");
  expect_rectangle(patch_named(s, "occluder.z+").shape, {1, 0, 2}, {2, 1.5, 2}, {0, 0, 1}, "z+");
}

TEST(SceneFiles, Scene2MatchesScenesMd) {
  const Scene s = load_scene(kConfig + "scene2.toml");
  ASSERT_EQ(s.patches.size(), 6u);
  expect_room(s);
  EXPECT_TRUE(s.spheres.empty());
  ASSERT_EQ(s.lights.size(), 2u);
  expect_rectangle(s.lights[0].shape, {1, 3.99, 2}, {2, 3.99, 3}, {0, -1, 0}, "light A");
  expect_rectangle(s.lights[1].shape, {3, 3.99, 2}, {4, 3.99, 3}, {0, -1, 0}, "light B");
  EXPECT_EQ(s.lights[0].power, Rgb(120, 20, 10));
  EXPECT_EQ(s.lights[1].power, Rgb(10, 20, 120));
  EXPECT_DOUBLE_EQ(s.lights[0].power.sum(), s.lights[1].power.sum());
  EXPECT_DOUBLE_EQ(s.total_power(), 300);
  expect_camera(s);
  EXPECT_EQ(s.settings.photons, 1000000u);
  EXPECT_EQ(s.settings.seed, 1u);
  EXPECT_EQ(s.settings.method, "variance+multistage");
}

TEST(SceneFiles, OpenFloorMatchesScenesMd) {
  const Scene s = load_scene(kConfig + "open-floor.toml");
  ASSERT_EQ(s.patches.size(), 1u);
  expect_rectangle(s.patches[0].shape, {-2, 0, -2}, {2, 0, 2}, {0, 1, 0}, "floor");
  EXPECT_EQ(s.patches[0].reflectance, Rgb(0.5, 0.5, 0.5));
  ASSERT_EQ(s.lights.size(), 1u);
  expect_rectangle(s.lights[0].shape, {-0.5, 2, -0.5}, {0.5, 2, 0.5}, {0, -1, 0}, "light");
  EXPECT_EQ(s.lights[0].power, Rgb(100, 100, 100));
  EXPECT_DOUBLE_EQ(s.total_power(), 300);
  EXPECT_TRUE(s.spheres.empty());
  EXPECT_FALSE(s.camera.has_value());
  EXPECT_EQ(s.settings.method, "variance+multistage");
  EXPECT_EQ(s.settings.grid_depth, 5);
}

// ---- run settings ---------------------------------------------------------------------------------

TEST(RunSettingsKeys, DefaultsWithoutRunTable) {
  const Scene s = parse_scene(kFloor + kLight, "ok.toml");
  const RunSettings d;
  EXPECT_EQ(s.settings.photons, d.photons);
  EXPECT_EQ(s.settings.method, d.method);
  EXPECT_EQ(s.settings.stages, d.stages);
  EXPECT_EQ(s.settings.absorption, d.absorption);
  EXPECT_EQ(s.settings.roulette_weight, d.roulette_weight);
  EXPECT_FALSE(s.camera.has_value());
}

TEST(RunSettingsKeys, EveryKeyRoundTrips) {
  const std::string run =
      "[run]\n"
      "photons = 12345\n"
      "seed = 77\n"
      "method = \"variance\"\n"
      "grid_depth = 3\n"
      "max_depth = 9\n"
      "max_nodes = 5000\n"
      "roulette_weight = 0.25\n"
      "roulette = false\n"
      "absorption = \"pattanaik\"\n"
      "max_path_length = 64\n"
      "stages = [[300, 0.33], [1200, 0.16], [4800, 0.08]]\n"
      "confidence = 0.05\n"
      "retest_after_last_stage = false\n"
      "epoch_photons = 4096\n";
  const RunSettings s = parse_scene(run + kFloor + kLight, "ok.toml").settings;
  EXPECT_EQ(s.photons, 12345u);
  EXPECT_EQ(s.seed, 77u);
  EXPECT_EQ(s.method, "variance");
  EXPECT_EQ(s.grid_depth, 3);
  EXPECT_EQ(s.max_depth, 9);
  EXPECT_EQ(s.max_nodes, 5000u);
  EXPECT_EQ(s.roulette_weight, 0.25);
  EXPECT_FALSE(s.roulette);
  EXPECT_EQ(s.absorption, Absorption::pattanaik);
  EXPECT_EQ(s.max_path_length, 64);
  EXPECT_EQ(s.stages, (std::vector<Stage>{{300, 0.33}, {1200, 0.16}, {4800, 0.08}}));
  EXPECT_EQ(s.confidence, 0.05);
  EXPECT_FALSE(s.retest_after_last_stage);
  EXPECT_EQ(s.epoch_photons, 4096u);
}

TEST(RunSettingsKeys, IntegralFloatsAreIntegers) {
  EXPECT_EQ(parse_scene("[run]\nphotons = 1e6\n" + kFloor + kLight, "ok.toml").settings.photons, 1000000u);
  expect_error("[run]\nphotons = 1.5\n" + kFloor + kLight, "1.5", "expected an integer");
}

TEST(RunSettingsKeys, AbsorptionSuppressed) {
  EXPECT_EQ(parse_scene("[run]\nabsorption = \"suppressed\"\n" + kFloor + kLight, "ok.toml").settings.absorption,
            Absorption::suppressed);
}

// ---- bad input: one test per kind ---------------------------------------------------------------

TEST(BadInput, UnreadableFile) {
  const std::string path = kConfig + "no-such-scene.toml";
  try {
    load_scene(path);
    FAIL() << "loaded a missing file";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": cannot read", 0), 0u) << e.what();
  }
  EXPECT_THROW(load_scene(kConfig), InputError);  // a directory
}

TEST(BadInput, TomlSyntaxError) {
  // The array is never closed: the parser stops where it finds the next key instead of a ']'.
  expect_error_at("[run]\nseed = [1, 2\nphotons = 3\n" + kFloor + kLight, 3, 1, "TOML syntax error");
  expect_error_at("[run]\nseed == 1\n" + kFloor + kLight, 2, 7, "TOML syntax error");  // at the second =
}

TEST(BadInput, UnknownKeySuggestsTheClosest) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [0, 0, 1]\nreflectence = [0.5, 0.5, 0.5]\n";
  expect_error(text, "reflectence", "unknown key 'reflectence' in [[patch]]; did you mean 'reflectance'?");
}

TEST(BadInput, UnknownKeyFarFromAllListsTheValidOnes) {
  expect_error(kFloor + kLight + "[camera]\neye = [0, 0, 1]\nlook_at = [0, 0, 0]\nzoom = 2\n", "zoom",
               "unknown key 'zoom' in [camera]; expected one of: eye, look_at, up, vfov, width, height");
}

TEST(BadInput, UnknownRunKey) {
  expect_error("[run]\nphoton = 10\n" + kFloor + kLight, "photon", "did you mean 'photons'?");
}

TEST(BadInput, UnknownTopLevelTable) {
  const std::string text = kFloor + kLight + "[camra]\neye = [0, 0, 1]\n";
  expect_error(text, "camra", "unknown top-level table 'camra'; did you mean 'camera'?");
}

TEST(BadInput, TopLevelKeyOutsideAnyTable) {
  expect_error("photons = 10\n" + kFloor + kLight, "photons", "unknown top-level key 'photons'; it belongs in [run]");
}

TEST(BadInput, SingleTableInsteadOfArrayOfTables) {
  expect_error(kFloor + "[light]\nname = \"l\"\n", "[light]", "write [[light]]");
}

TEST(BadInput, WrongTypeString) {
  expect_error(kLight +
                   "[[patch]]\nname = \"p\"\norigin = \"zero\"\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 1]\n"
                   "reflectance = [0.5, 0.5, 0.5]\n",
               "\"zero\"", "expected an array of 3 numbers");
}

TEST(BadInput, WrongTypeTwoNumbers) {
  expect_error(kLight +
                   "[[patch]]\nname = \"p\"\norigin = [0, 0]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, 1]\n"
                   "reflectance = [0.5, 0.5, 0.5]\n",
               "[0, 0]", "origin in [[patch]] 'p': expected an array of 3 numbers, got an array of 2 elements");
}

TEST(BadInput, WrongTypeName) {
  expect_error(kFloor + "[[light]]\nname = 3\n", "3\n", "name in [[light]]: expected a string");
}

TEST(BadInput, MissingRequiredField) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\n"
                           "reflectance = [0.5, 0.5, 0.5]\n";
  expect_error(text, "[[patch]]", "missing required key 'edge_v' in [[patch]] 'p'");
}

TEST(BadInput, MissingName) {
  expect_error(kLight + "[[sphere]]\ncentre = [0, 0, 0]\nradius = 1\n", "[[sphere]]",
               "missing required key 'name' in [[sphere]]");
}

TEST(BadInput, ReflectanceNegative) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [0, 0, 1]\nreflectance = [0.5, -0.1, 0.5]\n";
  expect_error(text, "-0.1", "reflectance in [[patch]] 'p': each channel must be in [0, 1], got -0.1");
}

TEST(BadInput, ReflectanceNaN) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [0, 0, 1]\nreflectance = [0.5, 0.5, nan]\n";
  expect_error(text, "nan]", "must be in [0, 1], got nan");
}

TEST(BadInput, ReflectanceAboveOne) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [0, 0, 1]\nreflectance = [1.2, 0.5, 0.5]\n";
  expect_error(text, "1.2", "must be in [0, 1], got 1.2");
}

TEST(BadInput, BoxReflectanceAboveOne) {
  expect_error(kLight + "[[box]]\nname = \"b\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nreflectance = [0.5, 2, 0.5]\n",
               "2, 0.5]", "reflectance in [[box]] 'b'");
}

TEST(BadInput, ZeroAreaPatch) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, 0, 0]\nedge_u = [0, 0, 0]\n"
                           "edge_v = [0, 0, 1]\nreflectance = [0.5, 0.5, 0.5]\n";
  expect_error(text, "[0, 0, 0]\nedge_v", "edge_u in [[patch]] 'p': has zero length");
}

TEST(BadInput, DegeneratePatch) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [-2, 0, 0]\nreflectance = [0.5, 0.5, 0.5]\n";
  expect_error(text, "[-2, 0, 0]", "edge_v in [[patch]] 'p': is parallel to edge_u");
}

TEST(BadInput, DegenerateLight) {
  const std::string text = kFloor +
                           "[[light]]\nname = \"l\"\norigin = [0, 1, 0]\nedge_u = [1, 0, 1]\n"
                           "edge_v = [2, 0, 2]\npower = [1, 1, 1]\n";
  expect_error(text, "[2, 0, 2]", "edge_v in [[light]] 'l': is parallel to edge_u");
}

TEST(BadInput, NonFiniteCoordinate) {
  const std::string text = kLight +
                           "[[patch]]\nname = \"p\"\norigin = [0, inf, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [0, 0, 1]\nreflectance = [0.5, 0.5, 0.5]\n";
  expect_error(text, "inf", "origin in [[patch]] 'p': must be a finite number, got inf");
}

TEST(BadInput, LightZeroPower) {
  const std::string text = kFloor +
                           "[[light]]\nname = \"l\"\norigin = [0, 1, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [0, 0, 1]\npower = [0, 0, 0]\n";
  expect_error(text, "power = [0", "power in [[light]] 'l': is zero in every channel", 8);
}

TEST(BadInput, LightNegativePower) {
  const std::string text = kFloor +
                           "[[light]]\nname = \"l\"\norigin = [0, 1, 0]\nedge_u = [1, 0, 0]\n"
                           "edge_v = [0, 0, 1]\npower = [10, -1, 10]\n";
  expect_error(text, "-1", "power in [[light]] 'l': must not be negative, got -1");
}

TEST(BadInput, NoLight) {
  expect_error_at("# only a floor\n" + kFloor, 1, 1, "no light; add a [[light]]");
  expect_error_at("", 1, 1, "add a [[light]]");
}

TEST(BadInput, NoSurface) { expect_error_at(kLight, 1, 1, "add a [[patch]], a [[box]] or a [[mesh]]"); }

TEST(BadInput, SphereNonPositiveRadius) {
  expect_error(kFloor + kLight + "[[sphere]]\nname = \"s\"\ncentre = [0, 0, 0]\nradius = 0\n", "0\n",
               "radius in [[sphere]] 's': must be positive, got 0", 0);
}

TEST(BadInput, SphereNegativeRadius) {
  expect_error(kFloor + kLight + "[[sphere]]\nname = \"s\"\ncentre = [0, 0, 0]\nradius = -0.5\n", "-0.5",
               "must be positive, got -0.5");
}

TEST(BadInput, SphereIorBelowOne) {
  expect_error(kFloor + kLight + "[[sphere]]\nname = \"s\"\ncentre = [0, 0, 0]\nradius = 1\nior = 0.9\n", "0.9",
               "ior in [[sphere]] 's': index of refraction must be at least 1, got 0.9");
}

TEST(BadInput, BoxMinNotBelowMax) {
  expect_error(kLight + "[[box]]\nname = \"b\"\nmin = [0, 0, 0]\nmax = [1, 0, 1]\nreflectance = [0.5, 0.5, 0.5]\n",
               "[1, 0, 1]", "max in [[box]] 'b': must exceed min on every axis, but y max 0 <= min 0");
}

TEST(BadInput, BoxUnknownFace) {
  expect_error(kLight +
                   "[[box]]\nname = \"b\"\nmin = [0, 0, 0]\nmax = [1, 1, 1]\nreflectance = [0.5, 0.5, 0.5]\n"
                   "omit = [\"botom\"]\n",
               "\"botom\"", "unknown face 'botom'; did you mean 'bottom'?");
}

TEST(BadInput, DuplicateName) {
  // The second floor's name, after 6 lines of floor and 6 of light.
  expect_error_at(kFloor + kLight + kFloor, 14, 8, "duplicate name 'floor' (already used at line 2)");
}

TEST(BadInput, CameraBadFieldOfView) {
  expect_error(kFloor + kLight + "[camera]\neye = [0, 0, 1]\nlook_at = [0, 0, 0]\nvfov = 180\n", "180",
               "vfov in [camera]: vertical field of view must be between 0 and 180 degrees");
}

TEST(BadInput, CameraBadWidth) {
  expect_error(kFloor + kLight + "[camera]\neye = [0, 0, 1]\nlook_at = [0, 0, 0]\nwidth = 0\n", "0\n",
               "width in [camera] must be in 1..65536, got 0");
}

TEST(BadInput, CameraEyeEqualsLookAt) {
  expect_error(kFloor + kLight + "[camera]\neye = [1, 2, 3]\nlook_at = [1, 2, 3]\n",
               "look_at = ", "look_at in [camera]: equals eye", 10);
}

TEST(BadInput, CameraUpParallelToView) {
  expect_error(kFloor + kLight + "[camera]\neye = [0, 0, 0]\nlook_at = [0, -1, 0]\nup = [0, 1, 0]\n",
               "up = ", "up in [camera]: must not be zero or parallel", 5);
}

TEST(BadInput, CameraMissingEye) {
  expect_error(kFloor + kLight + "[camera]\nlook_at = [0, 0, 0]\n", "[camera]",
               "missing required key 'eye' in [camera]");
}

TEST(BadInput, RunPhotonsZero) {
  expect_error("[run]\nphotons = 0\n" + kFloor + kLight, "0\n", "photons in [run]: must be in 1..1000000000000000, got 0");
}

TEST(BadInput, RunNegativeSeed) {
  expect_error("[run]\nseed = -3\n" + kFloor + kLight, "-3", "seed in [run]: must be at least 0");
}

TEST(BadInput, RunDepthOutOfRange) {
  expect_error("[run]\nmax_depth = 21\n" + kFloor + kLight, "21", "max_depth in [run]: must be in 0..20, got 21");
  expect_error("[run]\ngrid_depth = -1\n" + kFloor + kLight, "-1", "grid_depth in [run]: must be in 0..12, got -1");
}

TEST(BadInput, RunMethodNotAString) {
  expect_error("[run]\nmethod = 3\n" + kFloor + kLight, "3\n", "method in [run]: expected a string");
}

TEST(BadInput, RunConfidenceOutOfRange) {
  expect_error("[run]\nconfidence = 1.0\n" + kFloor + kLight, "1.0", "confidence in [run]: must be in (0, 1), got 1");
}

TEST(BadInput, RunRouletteWeightOutOfRange) {
  expect_error("[run]\nroulette_weight = 0\n" + kFloor + kLight, "0\n", "roulette_weight in [run]: must be in (0, 1]");
}

TEST(BadInput, RunRouletteNotBoolean) {
  expect_error("[run]\nroulette = \"yes\"\n" + kFloor + kLight, "\"yes\"", "expected true or false");
}

TEST(BadInput, RunUnknownAbsorption) {
  expect_error("[run]\nabsorption = \"patanaik\"\n" + kFloor + kLight, "\"patanaik\"",
               "unknown value 'patanaik'; did you mean 'pattanaik'?");
}

TEST(BadInput, RunStagesNotIncreasing) {
  expect_error("[run]\nstages = [[300, 0.3], [300, 0.2]]\n" + kFloor + kLight, "300, 0.2", "must increase strictly");
}

TEST(BadInput, RunStageThresholdNotPositive) {
  expect_error("[run]\nstages = [[300, 0.0]]\n" + kFloor + kLight, "0.0", "stage threshold in [run]: must be positive");
}

TEST(BadInput, RunStageHitsZero) {
  expect_error("[run]\nstages = [[0, 0.5]]\n" + kFloor + kLight, "0, 0.5", "stage hits in [run] must be at least 1");
}

TEST(BadInput, RunStageNotAPair) {
  expect_error("[run]\nstages = [[300, 0.3, 1]]\n" + kFloor + kLight, "[300", "must be a [hits, threshold] pair");
}

// ---- add_box directly -----------------------------------------------------------------------------

TEST(AddBox, SixOutwardFacesWithNothingOmitted) {
  Scene s;
  add_box(s, "b", {-1, 0, 2}, {1, 3, 5}, {0.1, 0.2, 0.3}, {});
  ASSERT_EQ(s.patches.size(), 6u);
  const Vec3 centre{0, 1.5, 3.5};
  double area = 0;
  for (const Patch& p : s.patches) {
    EXPECT_LT(dot(p.shape.normal(), centre - p.shape.point(0.5, 0.5)), 0) << p.name;
    area += p.shape.area();
  }
  EXPECT_DOUBLE_EQ(area, 2 * (2 * 3 + 3 * 3 + 2 * 3));
  EXPECT_EQ(s.patches[0].name, "b.bottom");
}

TEST(AddBox, RejectsBadArguments) {
  Scene s;
  EXPECT_THROW(add_box(s, "b", {0, 0, 0}, {1, 1, 1}, {}, {"side"}), std::invalid_argument);
  EXPECT_THROW(add_box(s, "b", {0, 0, 0}, {0, 1, 1}, {}, {}), std::invalid_argument);
}

}  // namespace
}  // namespace hmcrad
