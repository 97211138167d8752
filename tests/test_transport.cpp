// Geometry queries, emission weights, energy bookkeeping, determinism and the uniform grid.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <set>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/tally.hpp"
#include "hmcrad/transport.hpp"
#include "hmcrad/uniform_grid.hpp"
#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

using fixtures::NullSink;
using fixtures::RecordingSink;

class FtzEnvironment : public ::testing::Environment {
  void SetUp() override { enable_ftz_daz(); }
};
const auto* const kFtz = ::testing::AddGlobalTestEnvironment(new FtzEnvironment);

// ---- geometry -----------------------------------------------------------------------------------

TEST(Geometry, QuadHitGivesPatchParametersPointAndFrontNormal) {
  const Scene scene = fixtures::open_floor();
  const Geometry geometry(scene);
  const Parallelogram& floor = scene.patches[0].shape;
  const SurfaceHit h = geometry.intersect({0.7, 1.0, -1.1}, {0, -1, 0});
  ASSERT_EQ(h.kind, SurfaceKind::patch);
  EXPECT_EQ(h.index, 0);
  EXPECT_NEAR(h.distance, 1.0, 1e-6);
  // The point from (s, t) is the hit point, so (s, t) are the patch's own parameters.
  const Vec3 p = floor.point(h.s, h.t);
  EXPECT_NEAR(p.x, 0.7, 1e-6);
  EXPECT_NEAR(p.y, 0.0, 1e-12);
  EXPECT_NEAR(p.z, -1.1, 1e-6);
  EXPECT_EQ(h.point, p);
  EXPECT_NEAR(h.normal.y, 1.0, 1e-15);
  EXPECT_NEAR(length(h.normal), 1.0, 1e-15);
}

TEST(Geometry, LightHitFromEitherSideAndMiss) {
  const Scene scene = fixtures::open_floor();
  const Geometry geometry(scene);
  const SurfaceHit below = geometry.intersect({0.1, 1.0, 0.2}, {0, 1, 0});
  ASSERT_EQ(below.kind, SurfaceKind::light);
  EXPECT_NEAR(below.normal.y, -1.0, 1e-15);  // the light's front faces down
  EXPECT_NEAR(below.distance, 1.0, 1e-6);
  const SurfaceHit above = geometry.intersect({0.1, 3.0, 0.2}, {0, -1, 0});
  EXPECT_EQ(above.kind, SurfaceKind::light);
  const SurfaceHit miss = geometry.intersect({0.1, 3.0, 0.2}, {0, 1, 0});
  EXPECT_EQ(miss.kind, SurfaceKind::none);
  // tmax clips.
  EXPECT_EQ(geometry.intersect({0.7, 1.0, -1.1}, {0, -1, 0}, 0.0, 0.5).kind, SurfaceKind::none);
}

class SphereModes : public ::testing::TestWithParam<SphereMode> {};

TEST_P(SphereModes, SphereHitFromOutsideAndInside) {
  const Scene scene = fixtures::scene1();
  const Geometry geometry(scene, GetParam());
  const Sphere& s = scene.spheres[0];
  const SurfaceHit outside = geometry.intersect(s.centre + Vec3(0, 1.0, 0), {0, -1, 0});
  ASSERT_EQ(outside.kind, SurfaceKind::sphere);
  EXPECT_EQ(outside.index, 0);
  EXPECT_NEAR(outside.distance, 1.0 - s.radius, 1e-6);
  EXPECT_NEAR(outside.normal.y, 1.0, 1e-9);  // outward
  EXPECT_NEAR(length(outside.point - s.centre), s.radius, 1e-12);
  const SurfaceHit inside = geometry.intersect(s.centre, {1, 0, 0});
  ASSERT_EQ(inside.kind, SurfaceKind::sphere);
  EXPECT_NEAR(inside.distance, s.radius, 1e-6);
  EXPECT_NEAR(inside.normal.x, 1.0, 1e-9);  // still outward when hit from inside
}

INSTANTIATE_TEST_SUITE_P(Both, SphereModes, ::testing::Values(SphereMode::user_geometry, SphereMode::analytic));

TEST(Geometry, RayOffsetScalesWithTheScene) {
  const Scene scene = fixtures::scene1();
  const Geometry geometry(scene);
  // Several hundred float ulps at 5 m, far below any feature.
  EXPECT_GT(geometry.ray_offset(), 5.0 * 0x1p-23 * 64);
  EXPECT_LT(geometry.ray_offset(), 1e-3);
}

// ---- emission -----------------------------------------------------------------------------------

TEST(Tracer, EmissionWeightsAreRelativeToTheBrightestChannel) {
  const Scene scene = fixtures::scene2();
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  // Each light has half the power, so its photons carry power_L * 2 / N: the largest channel is
  // 120 * 2 = 240 W, which becomes weight 1.
  EXPECT_DOUBLE_EQ(tracer.watts_per_weight(), 240.0);
  TraceStats stats;
  NullSink sink;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    TraceStats one;
    tracer.trace(i, sink, one);
    const bool a = one.emitted[0] == 1.0;
    EXPECT_TRUE(a || one.emitted[2] == 1.0);
    EXPECT_DOUBLE_EQ(one.emitted[1], 1.0 / 6.0);
    EXPECT_DOUBLE_EQ(one.emitted[a ? 2 : 0], 1.0 / 12.0);
    stats.merge(one);
  }
  // Light A is chosen with probability 1/2: red emitted per photon = (1 + 1/12) / 2. The per-photon
  // red weight is 1 or 1/12, standard deviation (11/12) / 2; allow 5 standard errors.
  const double mean = stats.emitted[0] / n;
  EXPECT_NEAR(mean, (1 + 1.0 / 12) / 2, 5 * (11.0 / 24) / std::sqrt(double(n)));
  // In watts the emitted flux per channel is the scene's power.
  EXPECT_NEAR(stats.emitted[1] * tracer.watts_per_weight() / n, 40.0, 1e-9);
}

// ---- energy bookkeeping ------------------------------------------------------------------------

Rgb accounted(const TraceStats& s) { return s.absorbed_surfaces + s.absorbed_lights + s.escaped + s.capped; }

// With roulette off every photon's weight is split exactly, so each photon balances to rounding.
void expect_exact_balance(Scene scene, int photons) {
  scene.settings.roulette = false;
  scene.settings.max_path_length = 200;  // without roulette a closed-room photon only ends at the cap
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  NullSink sink;
  for (int i = 0; i < photons; ++i) {
    TraceStats one;
    tracer.trace(i, sink, one);
    for (int c = 0; c < kChannels; ++c)
      ASSERT_NEAR(accounted(one)[c], one.emitted[c], 1e-12 * one.emitted[c]) << "photon " << i << " channel " << c;
  }
}

TEST(Energy, ExactPerPhotonWithoutRouletteScene1) { expect_exact_balance(fixtures::scene1(), 2000); }
TEST(Energy, ExactPerPhotonWithoutRouletteOpenFloor) { expect_exact_balance(fixtures::open_floor(), 20000); }
// With roulette on a killed photon's weight goes nowhere and a survivor's grows by 1/q, so the balance
// holds in expectation: the mean per-photon difference D = emitted - accounted is zero within its
// standard error sqrt(var(D) / N). 5 standard errors: a false alarm about once in 1.7 million runs.
void expect_balance_in_expectation(const Scene& scene, int photons, bool expect_kills = true) {
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  NullSink sink;
  TraceStats total;
  double sum[kChannels] = {0, 0, 0}, sum_sq[kChannels] = {0, 0, 0};
  for (int i = 0; i < photons; ++i) {
    TraceStats one;
    tracer.trace(i, sink, one);
    for (int c = 0; c < kChannels; ++c) {
      const double d = one.emitted[c] - accounted(one)[c];
      sum[c] += d;
      sum_sq[c] += d * d;
    }
    total.merge(one);
  }
  if (expect_kills) {
    EXPECT_GT(total.roulette_kills, 0u);
  }
  for (int c = 0; c < kChannels; ++c) {
    const double mean = sum[c] / photons;
    const double var = (sum_sq[c] - sum[c] * sum[c] / photons) / (photons - 1);
    EXPECT_LT(std::abs(mean), 5 * std::sqrt(var / photons)) << "channel " << c;
  }
}

TEST(Energy, InExpectationWithRouletteScene1) { expect_balance_in_expectation(fixtures::scene1(), 200000); }
TEST(Energy, InExpectationWithRouletteScene2) { expect_balance_in_expectation(fixtures::scene2(), 200000); }
// Pattanaik's reflect-or-absorb is itself a roulette: per photon it balances only in expectation,
// with or without the weight-threshold roulette.
TEST(Energy, InExpectationPattanaikWithoutRoulette) {
  Scene scene = fixtures::scene1();
  scene.settings.absorption = Absorption::pattanaik;
  scene.settings.roulette = false;
  expect_balance_in_expectation(scene, 200000, false);
}
TEST(Energy, InExpectationPattanaikWithRoulette) {
  Scene scene = fixtures::scene1();
  scene.settings.absorption = Absorption::pattanaik;
  // Weights stay >= 1 on grey surfaces under Pattanaik; a threshold above 1 makes roulette act.
  scene.settings.roulette_weight = 1.5;
  expect_balance_in_expectation(scene, 200000);
}

// A closed, watertight room: no photon escapes, and none reaches a patch's back side (a photon that
// neither hit the light nor reached the cap must have been absorbed on a back side, or leaked).
TEST(Energy, ClosedRoomLeaksNothing) {
  Scene scene = fixtures::scene1();
  scene.settings.roulette = false;
  scene.settings.max_path_length = 60;
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  NullSink sink;
  for (int i = 0; i < 20000; ++i) {
    TraceStats one;
    tracer.trace(i, sink, one);
    ASSERT_EQ(one.escaped_photons, 0u) << "photon " << i;
    ASSERT_TRUE(one.capped_photons == 1 || one.absorbed_lights.sum() > 0) << "photon " << i;
  }
}

TEST(Energy, MergeAddsEveryField) {
  TraceStats a, b;
  a.photons = 1; a.rays = 2; a.diffuse_hits = 3; a.capped_photons = 4; a.escaped_photons = 5; a.roulette_kills = 6;
  a.emitted = {1, 2, 3}; a.absorbed_surfaces = {4, 5, 6}; a.absorbed_lights = {7, 8, 9};
  a.escaped = {1, 1, 1}; a.capped = {2, 2, 2};
  b = a;
  b.merge(a);
  EXPECT_EQ(b.photons, 2u); EXPECT_EQ(b.rays, 4u); EXPECT_EQ(b.diffuse_hits, 6u);
  EXPECT_EQ(b.capped_photons, 8u); EXPECT_EQ(b.escaped_photons, 10u); EXPECT_EQ(b.roulette_kills, 12u);
  EXPECT_EQ(b.emitted, Rgb(2, 4, 6)); EXPECT_EQ(b.absorbed_surfaces, Rgb(8, 10, 12));
  EXPECT_EQ(b.absorbed_lights, Rgb(14, 16, 18)); EXPECT_EQ(b.escaped, Rgb(2, 2, 2)); EXPECT_EQ(b.capped, Rgb(4, 4, 4));
}

// ---- determinism --------------------------------------------------------------------------------

bool same_bits(const std::vector<Hit>& a, const std::vector<Hit>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (a[i].patch != b[i].patch || std::memcmp(&a[i].s, &b[i].s, sizeof(double)) != 0 ||
        std::memcmp(&a[i].t, &b[i].t, sizeof(double)) != 0 ||
        std::memcmp(&a[i].weight, &b[i].weight, sizeof(Rgb)) != 0)
      return false;
  }
  return true;
}

std::vector<Hit> trace_range(const Scene& scene, std::uint64_t first, std::uint64_t last) {
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  RecordingSink sink;
  TraceStats stats;
  for (std::uint64_t i = first; i < last; ++i) tracer.trace(i, sink, stats);
  return sink.hits;
}

TEST(Determinism, SameSeedGivesBitIdenticalHits) {
  const Scene scene = fixtures::scene1();
  const auto a = trace_range(scene, 0, 3000);
  const auto b = trace_range(scene, 0, 3000);
  EXPECT_GT(a.size(), 3000u);
  EXPECT_TRUE(same_bits(a, b));
}

TEST(Determinism, DifferentSeedsDiffer) {
  Scene scene = fixtures::scene1();
  const auto a = trace_range(scene, 0, 1000);
  scene.settings.seed = 2;
  const auto b = trace_range(scene, 0, 1000);
  EXPECT_FALSE(same_bits(a, b));
}

TEST(Determinism, PhotonPathIndependentOfOtherPhotons) {
  const Scene scene = fixtures::scene1();
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  // Photons 500..509 traced in a batch after 0..499, then each alone, in reverse order.
  RecordingSink batch;
  TraceStats stats;
  std::vector<std::size_t> start;
  for (std::uint64_t i = 0; i < 510; ++i) {
    start.push_back(batch.hits.size());
    tracer.trace(i, batch, stats);
  }
  start.push_back(batch.hits.size());
  for (std::uint64_t i = 509; i >= 500; --i) {
    RecordingSink alone;
    TraceStats one;
    tracer.trace(i, alone, one);
    const std::vector<Hit> expected(batch.hits.begin() + start[i], batch.hits.begin() + start[i + 1]);
    EXPECT_TRUE(same_bits(alone.hits, expected)) << "photon " << i;
  }
}

// Photons in flight (Tracer::trace_range<K>) interleave photons' rays in one thread; each photon's path
// is still its own, so an exact tally and the exact stats must equal those of trace() one by one. The
// range starts off zero and is no multiple of K, so lanes start and end at different turns.
template <int K>
void expect_in_flight_same_as_one_by_one(const Scene& scene, const Forest& forest) {
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  constexpr std::uint64_t kFirst = 17, kLast = 2017 + K / 2;
  EpochTally one_by_one, in_flight;
  one_by_one.reset(forest.size());
  in_flight.reset(forest.size());
  TallySink a(forest, one_by_one), b(forest, in_flight);
  ExactStats stats_a, stats_b;
  for (std::uint64_t i = kFirst; i < kLast; ++i) {
    TraceStats photon;
    tracer.trace(i, a, photon);
    stats_a.add(photon);
  }
  tracer.trace_range<K>(kFirst, kLast, b, stats_b);
  EXPECT_EQ(stats_a.data, stats_b.data) << "K = " << K;
  EXPECT_EQ(one_by_one.data(), in_flight.data()) << "K = " << K;
  EXPECT_EQ(one_by_one.touched(), in_flight.touched()) << "K = " << K;
  EXPECT_GT(stats_b.totals().diffuse_hits, (kLast - kFirst) / 4);  // the comparison saw hits (open floor: ~0.5 a photon)
}

void expect_in_flight_same_as_one_by_one(const Scene& scene) {
  // Split some nodes, so that the descent runs from lookup entries at several depths.
  Forest forest = Forest::adaptive(static_cast<int>(scene.patches.size()), 6, 1);
  for (NodeId id = 0; id < NodeId(forest.size()) && forest.size() < 2000; id += 3)
    if (forest.node(id).role == Role::current && forest.split_cost(id) > 0) forest.split(id, 0);
  expect_in_flight_same_as_one_by_one<1>(scene, forest);
  expect_in_flight_same_as_one_by_one<2>(scene, forest);
  expect_in_flight_same_as_one_by_one<4>(scene, forest);
  expect_in_flight_same_as_one_by_one<8>(scene, forest);
}

TEST(Tracer, PhotonsInFlightTallyAsOneByOneScene1) { expect_in_flight_same_as_one_by_one(fixtures::scene1()); }
TEST(Tracer, PhotonsInFlightTallyAsOneByOneScene2) { expect_in_flight_same_as_one_by_one(fixtures::scene2()); }
TEST(Tracer, PhotonsInFlightTallyAsOneByOneOpenFloor) { expect_in_flight_same_as_one_by_one(fixtures::open_floor()); }

// ---- uniform grid -------------------------------------------------------------------------------

TEST(UniformGrid, CellsIrradianceAndStandardError) {
  const Scene scene = fixtures::open_floor();  // floor 4 x 4 m
  UniformGrid grid(scene, 2);                   // 4 x 4 cells of 1 m^2
  EXPECT_EQ(grid.cells_per_side(), 4);
  EXPECT_DOUBLE_EQ(grid.cell_area(0), 1.0);
  grid.record({0, 1.0, 1.0, {0.5, 0.25, 1}});  // s = t = 1 belongs to the last cell
  grid.record({0, 0.99, 0.76, {0.5, 0.25, 1}});
  grid.record({0, 0.0, 0.0, {1, 1, 1}});
  EXPECT_EQ(grid.cell(0, 3, 3).hits, 2u);
  EXPECT_EQ(grid.cell(0, 0, 0).hits, 1u);
  EXPECT_EQ(grid.cell(0, 3, 3).weight, Rgb(1, 0.5, 2));
  EXPECT_EQ(grid.cell(0, 3, 3).weight_sq, Rgb(0.5, 0.125, 2));
  // 10 photons, 100 W per unit weight: E = 1 * 100 / (10 * 1 m^2) = 10 W/m^2 in red.
  EXPECT_DOUBLE_EQ(grid.irradiance(0, 3, 3, 10, 100)[0], 10.0);
  // Red per photon: two 0.5s and eight 0s: var of the mean = (0.5 - 1/10) / (10 * 9).
  EXPECT_NEAR(grid.irradiance_std_error(0, 3, 3, 10, 100)[0], 100 * std::sqrt(0.4 / 90), 1e-12);
  UniformGrid other(scene, 2);
  other.merge(grid);
  other.merge(grid);
  EXPECT_EQ(other.cell(0, 3, 3).hits, 4u);
  other.clear();
  EXPECT_EQ(other.cell(0, 3, 3).hits, 0u);
}

// ---- the fixtures are the shipped scenes -------------------------------------------------------

// Same patches (as point sets with the same front), lights, spheres and materials.
void expect_same_scene(const Scene& built, const Scene& loaded) {
  auto corners = [](const Parallelogram& q) {
    std::set<std::array<double, 3>> c;
    for (const Vec3& p : {q.origin, q.origin + q.edge_u, q.origin + q.edge_v, q.origin + q.edge_u + q.edge_v})
      c.insert({p.x, p.y, p.z});
    return c;
  };
  auto same_shape = [&](const Parallelogram& a, const Parallelogram& b) {
    return corners(a) == corners(b) && length(a.normal() - b.normal()) < 1e-12;
  };
  ASSERT_EQ(built.patches.size(), loaded.patches.size());
  for (const Patch& p : built.patches) {
    bool found = false;
    for (const Patch& q : loaded.patches) found |= same_shape(p.shape, q.shape) && p.reflectance == q.reflectance;
    EXPECT_TRUE(found) << "patch " << p.name;
  }
  ASSERT_EQ(built.lights.size(), loaded.lights.size());
  for (std::size_t i = 0; i < built.lights.size(); ++i) {
    EXPECT_TRUE(same_shape(built.lights[i].shape, loaded.lights[i].shape)) << built.lights[i].name;
    EXPECT_EQ(built.lights[i].power, loaded.lights[i].power);
  }
  ASSERT_EQ(built.spheres.size(), loaded.spheres.size());
  for (std::size_t i = 0; i < built.spheres.size(); ++i) {
    EXPECT_EQ(built.spheres[i].centre, loaded.spheres[i].centre);
    EXPECT_EQ(built.spheres[i].radius, loaded.spheres[i].radius);
    EXPECT_EQ(built.spheres[i].ior, loaded.spheres[i].ior);
  }
}

void expect_fixture_matches(const Scene& built, const std::string& file) {
  const std::string path = fixtures::source_path(file);
  ASSERT_TRUE(std::filesystem::exists(path)) << path << " is missing";
  expect_same_scene(built, load_scene(path));
}

TEST(Fixtures, Scene1MatchesConfig) { expect_fixture_matches(fixtures::scene1(), "config/scene1.toml"); }
TEST(Fixtures, Scene2MatchesConfig) { expect_fixture_matches(fixtures::scene2(), "config/scene2.toml"); }
TEST(Fixtures, OpenFloorMatchesConfig) { expect_fixture_matches(fixtures::open_floor(), "config/open-floor.toml"); }

}  // namespace
}  // namespace hmcrad
