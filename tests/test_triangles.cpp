// Triangle elements: triangle patches and lights in the tracer, triangle hierarchies in the forest
// (addressing, locate, split, validation) and the size-relative start depth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <unistd.h>
#include <random>
#include <vector>

#include "hmcrad/errors.hpp"
#include "hmcrad/evaluate.hpp"
#include "hmcrad/geometry.hpp"
#include "hmcrad/io/results.hpp"
#include "hmcrad/quadtree.hpp"
#include "hmcrad/refine.hpp"
#include "hmcrad/tally.hpp"
#include "hmcrad/transport.hpp"
#include "hmcrad/triangulate.hpp"
#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

class FtzEnvironment : public ::testing::Environment {
  void SetUp() override { enable_ftz_daz(); }
};
const auto* const kFtz = ::testing::AddGlobalTestEnvironment(new FtzEnvironment);

// The two triangles a parallelogram splits into along its (origin + u, origin + v) diagonal, both facing
// the same way: (o, u, v) and (o + u + v, -u, -v).
std::pair<Shape, Shape> halves(const Shape& q) {
  return {Shape{q.origin, q.edge_u, q.edge_v, ShapeKind::triangle},
          Shape{q.origin + q.edge_u + q.edge_v, -q.edge_u, -q.edge_v, ShapeKind::triangle}};
}

// The scene with every patch and light given as two triangles (lights keep their total power).
Scene triangulated(const Scene& quads) {
  Scene out = quads;
  out.patches.clear();
  out.lights.clear();
  for (const Patch& p : quads.patches) {
    const auto [a, b] = halves(p.shape);
    out.patches.push_back({p.name + ".a", a, p.reflectance});
    out.patches.push_back({p.name + ".b", b, p.reflectance});
  }
  for (const Light& l : quads.lights) {
    const auto [a, b] = halves(l.shape);
    out.lights.push_back({l.name + ".a", a, l.power * 0.5});
    out.lights.push_back({l.name + ".b", b, l.power * 0.5});
  }
  return out;
}

// ---- geometry and transport ------------------------------------------------------------------------

TEST(TriangleGeometry, HitGivesTheTrianglesOwnParameters) {
  Scene scene = fixtures::open_floor();
  scene.patches[0].shape.kind = ShapeKind::triangle;  // corners (-2,0,-2), origin + u, origin + v
  const Shape& tri = scene.patches[0].shape;
  const Geometry geometry(scene);
  for (const auto& [s, t] : std::vector<std::pair<double, double>>{{0.2, 0.3}, {0.7, 0.1}, {0.05, 0.9}}) {
    const Vec3 target = tri.point(s, t);
    const SurfaceHit h = geometry.intersect(target + Vec3(0, 1, 0), {0, -1, 0});
    ASSERT_EQ(h.kind, SurfaceKind::patch);
    EXPECT_NEAR(h.s, s, 1e-6);
    EXPECT_NEAR(h.t, t, 1e-6);
    const NearestHit n = geometry.nearest(target + Vec3(0, 1, 0), {0, -1, 0});
    EXPECT_EQ(n.kind, SurfaceKind::patch);
    EXPECT_NEAR(n.s, s, 1e-6);
    EXPECT_NEAR(n.t, t, 1e-6);
  }
  // Beyond the hypotenuse (s + t > 1) is off the triangle, though inside its parallelogram.
  EXPECT_EQ(geometry.intersect(tri.point(0.7, 0.6) + Vec3(0, 1, 0), {0, -1, 0}).kind, SurfaceKind::none);
}

TEST(TriangleGeometry, MixedQuadsAndTrianglesMapToTheirSceneIndices) {
  Scene scene = fixtures::scene2();
  scene = triangulated(scene);
  // Put the first room surface back as one parallelogram at index 0: the kinds are then mixed.
  scene.patches.erase(scene.patches.begin(), scene.patches.begin() + 2);
  scene.patches.insert(scene.patches.begin(), fixtures::scene2().patches[0]);
  const Geometry geometry(scene);
  for (int p = 0; p < int(scene.patches.size()); ++p) {
    const Shape& q = scene.patches[p].shape;
    const Vec3 target = q.point(0.3, 0.3);
    const SurfaceHit h = geometry.intersect(target + q.normal() * 0.5, -q.normal());
    ASSERT_EQ(h.kind, SurfaceKind::patch) << scene.patches[p].name;
    EXPECT_EQ(h.index, p) << scene.patches[p].name;
  }
}

TEST(TriangleShape, ClampMovesPointsOntoTheTriangle) {
  const Shape tri{{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, ShapeKind::triangle};
  double s = 0.7, t = 0.5;
  tri.clamp(s, t);
  EXPECT_LE(s + t, 1.0);
  EXPECT_NEAR(s / t, 0.7 / 0.5, 1e-12);
  s = -0.1, t = 2;
  tri.clamp(s, t);
  EXPECT_EQ(s, 0.0);
  EXPECT_EQ(t, 1.0);
  EXPECT_DOUBLE_EQ(tri.area(), 0.5);
}

// Per-photon flux onto each of a scene's surfaces (patch index / group), for means and standard errors.
struct FluxSink : HitSink {
  std::vector<int> group;    // patch -> surface
  std::vector<Rgb> photon;   // this photon's flux per surface
  void record(const Hit& hit) override { photon[std::size_t(group[std::size_t(hit.patch)])] += hit.weight; }
};

struct SurfaceFlux {
  std::vector<Rgb> mean, std_error;  // per surface, relative weight per photon
  TraceStats stats;
};

SurfaceFlux surface_flux(const Scene& scene, const std::vector<int>& group, int surfaces, int photons) {
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  FluxSink sink;
  sink.group = group;
  std::vector<Rgb> sum(static_cast<std::size_t>(surfaces)), sum_sq(static_cast<std::size_t>(surfaces));
  SurfaceFlux out;
  for (int i = 0; i < photons; ++i) {
    sink.photon.assign(std::size_t(surfaces), Rgb{});
    tracer.trace(std::uint64_t(i), sink, out.stats);
    for (int k = 0; k < surfaces; ++k) {
      // In watts per unit of emitted power: relative weight times watts_per_weight over total power.
      const Rgb w = sink.photon[std::size_t(k)] * (tracer.watts_per_weight() / scene.total_power());
      sum[std::size_t(k)] += w;
      sum_sq[std::size_t(k)] += w * w;
    }
  }
  for (int k = 0; k < surfaces; ++k) {
    const Rgb m = sum[std::size_t(k)] * (1.0 / photons);
    Rgb se;
    for (int c = 0; c < kChannels; ++c)
      se[c] = std::sqrt(std::max(0.0, sum_sq[std::size_t(k)][c] / photons - m[c] * m[c]) / (photons - 1));
    out.mean.push_back(m);
    out.std_error.push_back(se);
  }
  return out;
}

// Scene2 with its room and lights as triangle pairs receives the same flux on every surface as the
// parallelogram scene2: emission uniform over each triangle light, hits on triangles, tallies by patch.
// The two runs are independent estimates (different light choices make different paths), so each
// difference is compared with 4.5 combined standard errors (18 comparisons: a false alarm with
// probability ~1e-4 for correct code; a triangle light emitting from its wrong half, or hits lost on
// the diagonals, shifts a surface's flux by many standard errors at 60,000 photons).
TEST(TriangleTransport, TriangulatedScene2ReceivesTheSameFluxAsScene2) {
  const Scene quads = fixtures::scene2();
  const Scene tris = triangulated(quads);
  const int surfaces = int(quads.patches.size());
  std::vector<int> identity, paired;
  for (int k = 0; k < surfaces; ++k) identity.push_back(k), paired.push_back(k), paired.push_back(k);
  constexpr int kPhotons = 60000;
  const SurfaceFlux a = surface_flux(quads, identity, surfaces, kPhotons);
  const SurfaceFlux b = surface_flux(tris, paired, surfaces, kPhotons);
  EXPECT_EQ(b.stats.escaped_photons, 0u) << "photons leaked through the triangles' shared edges";
  for (int k = 0; k < surfaces; ++k)
    for (int c = 0; c < kChannels; ++c) {
      const double se = std::hypot(a.std_error[k][c], b.std_error[k][c]);
      ASSERT_GT(se, 0);
      EXPECT_LT(std::abs(a.mean[k][c] - b.mean[k][c]), 4.5 * se)
          << quads.patches[k].name << " channel " << c << ": " << a.mean[k][c] << " vs " << b.mean[k][c];
    }
}

// With roulette off every photon's weight is split exactly between surfaces and lights.
TEST(TriangleTransport, EnergyBalancesExactlyPerPhotonWithoutRoulette) {
  Scene scene = triangulated(fixtures::scene1());
  scene.settings.roulette = false;
  scene.settings.max_path_length = 60;
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  fixtures::NullSink sink;
  TraceStats stats;
  for (int i = 0; i < 2000; ++i) tracer.trace(std::uint64_t(i), sink, stats);
  const Rgb out = stats.absorbed_surfaces + stats.absorbed_lights + stats.escaped + stats.capped;
  for (int c = 0; c < kChannels; ++c) EXPECT_NEAR(out[c], stats.emitted[c], 1e-9 * stats.emitted[c]);
  EXPECT_EQ(stats.escaped_photons, 0u);
}

// Emission is uniform over a triangle light. A floor 1 cm below the light catches each photon within
// about a centimetre of where it left (and a photon hits this floor at most once), so the hits' light
// coordinates (s, t) are the emission points': uniform over the triangle, their means are 1/3 each
// (standard deviation sqrt(1/18) per coordinate; 5 standard errors of the mean plus 0.005 for the
// centimetre of spread), and almost none lie beyond the hypotenuse.
TEST(TriangleTransport, EmissionIsUniformOverTheTriangle) {
  Scene scene = fixtures::open_floor();
  Shape& light = scene.lights[0].shape;  // 1 x 1 m at y = 2, facing down
  light.kind = ShapeKind::triangle;
  scene.patches[0].shape.origin.y = 1.99;
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  fixtures::RecordingSink sink;
  TraceStats stats;
  constexpr int kPhotons = 20000;
  for (int i = 0; i < kPhotons; ++i) tracer.trace(std::uint64_t(i), sink, stats);
  double sum_s = 0, sum_t = 0;
  int n = 0, beyond = 0;
  for (const Hit& h : sink.hits) {
    const Vec3 r = scene.patches[0].shape.point(h.s, h.t) - light.origin;
    const double s = dot(r, light.edge_u) / dot(light.edge_u, light.edge_u);
    const double t = dot(r, light.edge_v) / dot(light.edge_v, light.edge_v);
    sum_s += s, sum_t += t, ++n;
    if (s + t > 1.05) ++beyond;
  }
  ASSERT_GT(n, kPhotons * 9 / 10);
  const double tolerance = 5 * std::sqrt(1.0 / 18 / n) + 0.005;
  EXPECT_NEAR(sum_s / n, 1.0 / 3, tolerance);
  EXPECT_NEAR(sum_t / n, 1.0 / 3, tolerance);
  EXPECT_LT(beyond, n / 100);
}

// ---- error metric and closed form on triangles -----------------------------------------------------

// The error metric samples a triangle patch at the centroids of its triangle cells: the area mean of
// the linear field 1 + s over the triangle is 4/3 (the centroid rule is exact for linear fields; the
// square's midpoints would give 1.5), and a field 10% higher everywhere is off by its RMS.
TEST(TriangleError, SamplesCoverTheTriangleOnly) {
  Scene scene = fixtures::open_floor();
  scene.patches[0].shape.kind = ShapeKind::triangle;
  const RadiosityField reference = [](int, double s, double) { return Rgb(1, 1, 1) * (1 + s); };
  const ReferenceSamples samples(scene, reference, 5);
  for (int c = 0; c < kChannels; ++c) EXPECT_NEAR(samples.mean_radiosity()[c], 4.0 / 3, 1e-12);
  const RadiosityField higher = [](int, double s, double) { return Rgb(1, 1, 1) * (1.1 * (1 + s)); };
  // RMS of 0.1 (1 + s) over the triangle: E[(1 + s)^2] = 1 + 2/3 + 1/6 = 11/6 (the centroid rule's
  // error on this quadratic at depth 5 is below 1e-4 of it).
  EXPECT_NEAR(samples.error(higher).combined, 0.1 * std::sqrt(11.0 / 6) / (4.0 / 3), 1e-4);
}

// Lambert's closed form for a triangle light: the two halves of a parallelogram light, each with half
// its power, give the parallelogram's irradiance at any point below.
TEST(TriangleError, ClosedFormOfTwoHalvesIsTheParallelograms) {
  const Scene quad = fixtures::open_floor();
  const Scene tris = triangulated(quad);
  for (const Vec3& p : {Vec3(0, 0, 0), Vec3(1.3, 0, -0.7), Vec3(-1.9, 0, 1.9)}) {
    const Rgb whole = closed_form_irradiance(quad.lights[0], p, {0, 1, 0});
    const Rgb halves = closed_form_irradiance(tris.lights[0], p, {0, 1, 0}) + closed_form_irradiance(tris.lights[1], p, {0, 1, 0});
    for (int c = 0; c < kChannels; ++c) EXPECT_NEAR(halves[c], whole[c], 1e-12 * whole[c]);
    EXPECT_GT(closed_form_irradiance(tris.lights[0], p, {0, 1, 0})[0], 0);
  }
}

// ---- scene files -----------------------------------------------------------------------------------

TEST(TriangleScene, ShapeKeyMakesTrianglePatchesAndLights) {
  const std::string text = R"(
[[patch]]
name = "floor"
origin = [0, 0, 0]
edge_u = [0, 0, 2]
edge_v = [2, 0, 0]
shape = "triangle"
reflectance = [0.5, 0.5, 0.5]

[[light]]
name = "lamp"
origin = [0, 2, 0]
edge_u = [1, 0, 0]
edge_v = [0, 0, 1]
shape = "triangle"
power = [10, 10, 10]
)";
  const Scene scene = parse_scene(text, "tri.toml");
  EXPECT_TRUE(scene.patches[0].shape.is_triangle());
  EXPECT_TRUE(scene.lights[0].shape.is_triangle());
  EXPECT_DOUBLE_EQ(scene.patches[0].shape.area(), 2.0);
  std::string bad = text;
  bad.replace(bad.find("shape = \"triangle\""), 18, "shape = \"triangel\"");
  try {
    parse_scene(bad, "tri.toml");
    FAIL() << "accepted an unknown shape";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tri.toml:7:9: shape in [[patch]] 'floor': unknown shape 'triangel'; did you mean 'triangle'?"),
              std::string::npos)
        << e.what();
  }
}

// ---- forest ------------------------------------------------------------------------------------------

// A forest with one square and one triangle patch, split at random to depth `depth`.
Forest random_forest(std::uint32_t seed, int max_depth, int splits) {
  Forest f = Forest::adaptive({Cell::square, Cell::triangle}, max_depth, {0, 0});
  std::mt19937 rng(seed);
  for (int k = 0; k < splits; ++k) {
    std::vector<NodeId> splittable;
    for (NodeId id : f.current_nodes())
      if (f.node(id).has_children()) splittable.push_back(id);
    if (splittable.empty()) break;
    f.split(splittable[rng() % splittable.size()], std::uint64_t(k));
  }
  return f;
}

TEST(TriangleForest, ChildrenTileTheirParentWithTheSameOrientationRule) {
  const Forest f = random_forest(7, 6, 300);
  for (NodeId id = 0; id < NodeId(f.size()); ++id) {
    const Node& n = f.node(id);
    if (!n.has_children() || !n.is_triangle()) continue;
    // Every child's corners are midpoints or corners of the parent: the child's local corner (a, b)
    // maps into the parent at the parent's local (a/2, b/2) plus the child's offset.
    double corner_s[3], corner_t[3];
    const double local[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    for (int c = 0; c < 4; ++c) {
      const Node& ch = f.node(n.first_child + c);
      for (int k = 0; k < 3; ++k) ch.patch_point(local[k][0], local[k][1], corner_s[k], corner_t[k]);
      // The child's centroid lies in the parent and in no sibling.
      const double cs = (corner_s[0] + corner_s[1] + corner_s[2]) / 3, ct = (corner_t[0] + corner_t[1] + corner_t[2]) / 3;
      EXPECT_TRUE(n.contains(cs, ct));
      for (int o = 0; o < 4; ++o) EXPECT_EQ(f.node(n.first_child + o).contains(cs, ct), o == c) << id << " " << c << " " << o;
      // Children 0-2 sit at the parent's corners, same orientation; child 3 is the middle, flipped.
      double ps, pt;
      if (c < 3) {
        n.patch_point(local[c][0], local[c][1], ps, pt);
        EXPECT_NEAR(corner_s[c], ps, 1e-15);
        EXPECT_NEAR(corner_t[c], pt, 1e-15);
        EXPECT_EQ(ch.cell, n.cell);
      } else {
        EXPECT_NE(ch.cell, n.cell);
      }
    }
  }
}

TEST(TriangleForest, LocateFindsTheLeafContainingThePointAndTallySinkAgrees) {
  const Forest f = random_forest(11, 8, 400);
  EpochTally tally;
  tally.reset(f.size());
  TallySink sink(f, tally);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 20000; ++k) {
    double s = u(rng), t = u(rng);
    const int patch = k % 2;
    if (patch == 1 && s + t > 1) s = 1 - s, t = 1 - t;
    const NodeId id = f.locate(patch, s, t);
    ASSERT_EQ(f.node(id).patch, patch);
    EXPECT_FALSE(f.node(id).has_children());
    EXPECT_TRUE(f.node(id).contains(s, t)) << "patch " << patch << " (" << s << ", " << t << ") -> " << id;
    EXPECT_EQ(sink.locate(patch, s, t), id);
  }
  // Corners and edges, and points outside the triangle clamped onto it.
  for (const auto& [s, t] : std::vector<std::pair<double, double>>{{0, 0}, {1, 0}, {0, 1}, {0.5, 0.5}, {0.9, 0.9}, {-1, 2}}) {
    const NodeId id = f.locate(1, s, t);
    EXPECT_FALSE(f.node(id).has_children());
    EXPECT_EQ(sink.locate(1, s, t), id);
    // Forest::locate's clamp: s into [0, 1], then t into [0, 1 - s].
    const double cs = std::clamp(s, 0.0, 1.0), ct = std::clamp(t, 0.0, 1.0 - cs);
    EXPECT_TRUE(f.node(id).contains(cs, ct)) << s << " " << t;
  }
}

TEST(TriangleForest, FromNodesAcceptsSplitTrianglesAndRejectsAWrongCell) {
  const Forest f = random_forest(5, 6, 200);
  const Forest copy = Forest::from_nodes(f.nodes(), 2, 6);
  EXPECT_EQ(copy.nodes(), f.nodes());
  // Child 3 of the triangle root made unflipped: the matching-quadrant check names it.
  const NodeId root = f.root(1);
  std::vector<Node> bad = f.nodes();
  bad[std::size_t(f.node(root).first_child + 3)].cell = Cell::triangle;
  try {
    Forest::from_nodes(bad, 2, 6);
    FAIL() << "accepted a child with the wrong cell";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("matching quadrant"), std::string::npos) << e.what();
  }
  // A triangle cell beyond the diagonal.
  bad = f.nodes();
  for (Node& n : bad)
    if (n.patch == 1 && n.depth == 1 && n.cell == Cell::triangle && n.ix == 1) n.iy = 1;
  EXPECT_THROW(Forest::from_nodes(bad, 2, 6), std::runtime_error);
  // A flipped root.
  bad = f.nodes();
  bad[std::size_t(root)].cell = Cell::triangle_flipped;
  EXPECT_THROW(Forest::from_nodes(bad, 2, 6), std::runtime_error);
}

TEST(TriangleForest, UniformTriangleGridHasFourToTheDepthLeavesOfEqualArea) {
  const Forest f = Forest::uniform({Cell::triangle, Cell::square}, 3);
  std::vector<NodeId> leaves = f.current_nodes();
  ASSERT_EQ(leaves.size(), 2u * 64u);
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<int> count(f.size(), 0);
  constexpr int kSamples = 64000;
  for (int k = 0; k < kSamples; ++k) {
    double s = u(rng), t = u(rng);
    if (s + t > 1) s = 1 - s, t = 1 - t;
    ++count[std::size_t(f.locate(0, s, t))];
  }
  // Equal areas: each of the 64 leaves gets 1000 of the uniform samples, +- 5 binomial sigma (~31).
  for (NodeId id : leaves)
    if (f.node(id).patch == 0) EXPECT_NEAR(count[std::size_t(id)], kSamples / 64, 5 * std::sqrt(kSamples / 64.0));
  EXPECT_NO_THROW(Forest::from_nodes(f.nodes(), 2, 3));
}

// A checkpoint of a triangle scene keeps every node's cell; a forest whose shapes contradict the
// scene (a triangle patch read with a square tree) is refused, naming the patch.
TEST(TriangleForest, CheckpointKeepsCellsAndRefusesAMismatchedScene) {
  const Scene scene = parse_scene(
      "[[patch]]\nname = \"q\"\norigin = [0, 0, 0]\nedge_u = [1, 0, 0]\nedge_v = [0, 0, -1]\nreflectance = [0.5, 0.5, 0.5]\n"
      "[[patch]]\nname = \"t\"\norigin = [0, 0, 0]\nedge_u = [0, 0, -1]\nedge_v = [-1, 0, 0]\nshape = \"triangle\"\n"
      "reflectance = [0.5, 0.5, 0.5]\n"
      "[[light]]\nname = \"l\"\norigin = [0, 1, 0]\nedge_u = [0.1, 0, 0]\nedge_v = [0, 0, 0.1]\npower = [1, 1, 1]\n",
      "two.toml");
  const std::string dir = std::filesystem::temp_directory_path() / ("hmcrad-tri-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  RunMeta meta;
  meta.method = "variance+multistage";
  RunState state;
  state.forest = random_forest(13, 6, 100);
  state.statistics.resize(state.forest.size());  // the root's, empty: no photons yet
  write_run_file(dir + "/ck.h5", true, scene, meta, state);
  const RunFile back = read_run_file(dir + "/ck.h5");
  EXPECT_EQ(back.state.forest.nodes(), state.forest.nodes());
  // The same forest with the patches' shapes swapped in the scene.
  Scene swapped = scene;
  std::swap(swapped.patches[0].shape.kind, swapped.patches[1].shape.kind);
  std::string text = scene.text;
  text.replace(text.find("shape = \"triangle\"\n"), 19, "");
  text.insert(text.find("reflectance"), "shape = \"triangle\"\n");
  swapped.text = text;
  write_run_file(dir + "/bad.h5", true, swapped, meta, state);
  try {
    read_run_file(dir + "/bad.h5");
    FAIL() << "read a square tree for a triangle patch";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("patch 'q'"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

// ---- triangulation of triangle hierarchies ------------------------------------------------------------

// The current leaves of the triangle patch of a random forest, valued by f at their centroids.
template <class F>
std::vector<Leaf> random_triangle_leaves(std::uint32_t seed, int splits, F f) {
  const Forest forest = random_forest(seed, 9, splits);
  std::vector<Rgb> value(forest.size());
  for (NodeId id : forest.current_nodes()) {
    const Node& n = forest.node(id);
    double s, t;
    n.patch_point(1.0 / 3, 1.0 / 3, s, t);
    value[std::size_t(id)] = f(s, t);
  }
  return patch_leaves(forest, 1, value);
}

double orientation(const TriVertex& a, const TriVertex& b, const TriVertex& c) {
  return (b.s - a.s) * (c.t - a.t) - (b.t - a.t) * (c.s - a.s);
}

const auto kLinear = [](double s, double t) { return Rgb(0.25 + 2 * s - 3 * t, -1 + 0.5 * s + 4 * t, 7 * s); };

// Coverage, no overlap, no T-vertices: the triangles have positive area summing to the patch's 1/2;
// every edge inside the patch is shared by exactly two triangles, in opposite directions, and every edge
// on the patch's boundary belongs to one; no vertex lies inside any triangle's edge.
TEST(TriangleTriangulation, ConformingTilingOfTheTriangle) {
  for (std::uint32_t seed : {1u, 2u, 3u}) {
    const PatchTriangulation tri(random_triangle_leaves(seed, 120, kLinear));
    ASSERT_TRUE(tri.is_triangle());
    const auto& v = tri.vertices();
    double area = 0;
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> directed;
    for (const Triangle& t : tri.triangles()) {
      const double a = orientation(v[t.v[0]], v[t.v[1]], v[t.v[2]]);
      ASSERT_GT(a, 0) << "a triangle is not counter-clockwise";
      area += a / 2;
      for (int k = 0; k < 3; ++k) ++directed[{t.v[k], t.v[(k + 1) % 3]}];
    }
    EXPECT_NEAR(area, 0.5, 1e-12);
    auto on_boundary = [&](std::uint32_t a, std::uint32_t b) {
      return (v[a].t == 0 && v[b].t == 0) || (v[a].s == 0 && v[b].s == 0) || (v[a].s + v[a].t == 1 && v[b].s + v[b].t == 1);
    };
    for (const auto& [edge, count] : directed) {
      EXPECT_EQ(count, 1) << "edge used twice in one direction: overlap";
      const bool twin = directed.count({edge.second, edge.first}) == 1;
      EXPECT_EQ(twin, !on_boundary(edge.first, edge.second)) << edge.first << "-" << edge.second;
    }
    // No T-vertices: no vertex strictly inside an edge.
    for (const auto& [edge, count] : directed) {
      const TriVertex &a = v[edge.first], &b = v[edge.second];
      for (const TriVertex& p : v) {
        if (orientation(a, b, p) != 0) continue;
        const double along = (p.s - a.s) * (b.s - a.s) + (p.t - a.t) * (b.t - a.t);
        const double length2 = (b.s - a.s) * (b.s - a.s) + (b.t - a.t) * (b.t - a.t);
        EXPECT_FALSE(along > 0 && along < length2) << "T-vertex at (" << p.s << ", " << p.t << ")";
      }
    }
  }
}

// Lookup: a point's leaf contains it, its triangle contains it (barycentric weights >= 0, summing to 1),
// constant() is the leaf's value, and the interpolant is continuous: at points on a triangle edge, both
// triangles sharing the edge give the same value.
TEST(TriangleTriangulation, LocateConstantAndContinuity) {
  const std::vector<Leaf> leaves = random_triangle_leaves(4, 150, kLinear);
  const PatchTriangulation tri(leaves);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0, 1);
  for (int k = 0; k < 5000; ++k) {
    double s = u(rng), t = u(rng);
    if (s + t > 1) s = 1 - s, t = 1 - t;
    const TriangleLocation at = tri.locate(s, t);
    const Leaf& leaf = tri.leaves()[at.leaf];
    Node cell;
    cell.depth = leaf.depth, cell.ix = leaf.ix, cell.iy = leaf.iy, cell.cell = leaf.cell;
    EXPECT_TRUE(cell.contains(s, t));
    EXPECT_GE(std::min({at.bary[0], at.bary[1], at.bary[2]}), -1e-12);
    EXPECT_NEAR(at.bary[0] + at.bary[1] + at.bary[2], 1.0, 1e-12);
    EXPECT_EQ(tri.constant(s, t), leaf.value);
  }
  // Continuity across every interior edge.
  const auto& v = tri.vertices();
  auto value_in = [&](const Triangle& t, double s, double tt) {
    const TriVertex &p0 = v[t.v[0]], &p1 = v[t.v[1]], &p2 = v[t.v[2]];
    const double area = orientation(p0, p1, p2);
    TriVertex q;
    q.s = s, q.t = tt;
    return p0.value * (orientation(q, p1, p2) / area) + p1.value * (orientation(p0, q, p2) / area) +
           p2.value * (orientation(p0, p1, q) / area);
  };
  std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> owner;
  for (std::uint32_t i = 0; i < tri.triangles().size(); ++i)
    for (int k = 0; k < 3; ++k) owner[{tri.triangles()[i].v[k], tri.triangles()[i].v[(k + 1) % 3]}] = i;
  int shared = 0;
  for (const auto& [edge, i] : owner) {
    const auto twin = owner.find({edge.second, edge.first});
    if (twin == owner.end()) continue;
    const double s = 0.3 * v[edge.first].s + 0.7 * v[edge.second].s, t = 0.3 * v[edge.first].t + 0.7 * v[edge.second].t;
    const Rgb a = value_in(tri.triangles()[i], s, t), b = value_in(tri.triangles()[twin->second], s, t);
    for (int c = 0; c < kChannels; ++c) EXPECT_NEAR(a[c], b[c], 1e-9);
    ++shared;
  }
  EXPECT_GT(shared, 300);
}

// A linear field sampled at the centroids is reproduced exactly wherever every vertex of the point's
// triangle is a centroid or a corner surrounded by leaves (not on the patch boundary); everywhere the
// interpolant stays within the range of the leaf values.
TEST(TriangleTriangulation, ReproducesLinearFunctionsAwayFromTheBoundary) {
  const PatchTriangulation tri(random_triangle_leaves(6, 200, kLinear));
  const auto& v = tri.vertices();
  auto on_boundary = [&](std::uint32_t i) { return v[i].s == 0 || v[i].t == 0 || v[i].s + v[i].t == 1; };
  Rgb lo = tri.leaves()[0].value, hi = lo;
  for (const Leaf& l : tri.leaves())
    for (int c = 0; c < kChannels; ++c) lo[c] = std::min(lo[c], l.value[c]), hi[c] = std::max(hi[c], l.value[c]);
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(0, 1);
  int interior = 0;
  for (int k = 0; k < 5000; ++k) {
    double s = u(rng), t = u(rng);
    if (s + t > 1) s = 1 - s, t = 1 - t;
    const Rgb got = tri.interpolate(s, t);
    for (int c = 0; c < kChannels; ++c) {
      EXPECT_GE(got[c], lo[c] - 1e-12);
      EXPECT_LE(got[c], hi[c] + 1e-12);
    }
    const TriangleLocation at = tri.locate(s, t);
    const auto& tv = tri.triangles()[at.triangle].v;
    if (on_boundary(tv[0]) || on_boundary(tv[1]) || on_boundary(tv[2])) continue;
    ++interior;
    const Rgb want = kLinear(s, t);
    for (int c = 0; c < kChannels; ++c) EXPECT_NEAR(got[c], want[c], 1e-9) << "(" << s << ", " << t << ")";
  }
  EXPECT_GT(interior, 1000);
}

TEST(TriangleTriangulation, SingleLeafAndBadLeaves) {
  const PatchTriangulation one({Leaf{0, 0, 0, Rgb(1, 2, 3), Cell::triangle}});
  EXPECT_EQ(one.triangles().size(), 3u);
  EXPECT_EQ(one.interpolate(0.2, 0.2), Rgb(1, 2, 3));
  // A gap (a missing child), an overlap, squares mixed in, a cell outside the triangle.
  std::vector<Leaf> four;
  for (int c = 0; c < 4; ++c) {
    const ChildCell cc = child_cell(Cell::triangle, 0, 0, c);
    four.push_back({1, cc.ix, cc.iy, Rgb(1, 1, 1), cc.cell});
  }
  EXPECT_NO_THROW(PatchTriangulation{four});
  EXPECT_THROW(PatchTriangulation(std::vector<Leaf>(four.begin(), four.end() - 1)), std::invalid_argument);
  std::vector<Leaf> overlap = four;
  overlap.push_back(four[0]);
  EXPECT_THROW(PatchTriangulation{overlap}, std::invalid_argument);
  std::vector<Leaf> mixed = four;
  mixed[0].cell = Cell::square;
  EXPECT_THROW(PatchTriangulation{mixed}, std::invalid_argument);
  std::vector<Leaf> outside = four;
  outside[3].ix = 1, outside[3].iy = 1;
  EXPECT_THROW(PatchTriangulation{outside}, std::invalid_argument);
}

// ---- start depth ----------------------------------------------------------------------------------

TEST(StartDepth, LargestPatchAtMinDepthSmallerPatchesCoarser) {
  // Floor 25, walls 20 (cells 1.25 against 1.5625: closest at the same depth), a 1.5 m^2 box face
  // (16.7 times smaller: two levels up), a 0.25 m^2 face (100 times: three levels up, capped at 0).
  EXPECT_EQ(start_depths({25, 20, 1.5, 0.25}, 2), (std::vector<int>{2, 2, 0, 0}));
  EXPECT_EQ(start_depths({25, 20, 1.5, 0.25}, 4), (std::vector<int>{4, 4, 2, 1}));
  EXPECT_EQ(start_depths({1, 1}, 3), (std::vector<int>{3, 3}));
  EXPECT_EQ(start_depths({4, 1}, 0), (std::vector<int>{0, 0}));
  EXPECT_TRUE(start_depths({}, 2).empty());
}

// A room of many small boxes (as in a furnished scene): the small faces start as one cell each, so the
// forest starts with a few leaves per patch instead of 4^min_depth.
TEST(StartDepth, ManySmallBoxesStartCoarse) {
  std::vector<double> areas = {400};  // a 20 x 20 m floor
  for (int b = 0; b < 400; ++b)
    for (int f = 0; f < 5; ++f) areas.push_back(0.25);  // 0.5 m box faces
  std::vector<Cell> roots(areas.size(), Cell::square);
  const Forest f = Forest::adaptive(roots, 12, start_depths(areas, 2));
  EXPECT_EQ(f.current_nodes().size(), 16u + 2000u);  // was 16 * 2001 = 32,016
}

}  // namespace
}  // namespace hmcrad
