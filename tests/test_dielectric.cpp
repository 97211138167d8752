// The glass sphere: Fresnel, Snell, total internal reflection, weight conservation, the caustic, and
// the path-length cap.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/transport.hpp"
#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

using fixtures::NullSink;
using fixtures::RecordingSink;

constexpr double kDeg = kPi / 180;

TEST(Fresnel, FourPercentAtNormalIncidenceForIor15) {
  // ((n - 1) / (n + 1))^2 = (0.5 / 2.5)^2 = 0.04, from either side.
  EXPECT_NEAR(fresnel_dielectric(1.0, 1.0, 1.5), 0.04, 1e-15);
  EXPECT_NEAR(fresnel_dielectric(1.0, 1.5, 1.0), 0.04, 1e-15);
}

TEST(Fresnel, ReciprocalAcrossTheInterfaceAndOneAtGrazing) {
  for (double deg = 0; deg < 89.9; deg += 7.3) {
    const double cos_i = std::cos(deg * kDeg);
    const double sin_t = std::sin(deg * kDeg) / 1.5;
    const double cos_t = std::sqrt(1 - sin_t * sin_t);
    EXPECT_NEAR(fresnel_dielectric(cos_i, 1.0, 1.5), fresnel_dielectric(cos_t, 1.5, 1.0), 1e-12) << deg;
  }
  EXPECT_NEAR(fresnel_dielectric(0.0, 1.0, 1.5), 1.0, 1e-15);
}

TEST(Fresnel, BrewsterAngleHasNoParallelReflection) {
  // At Brewster's angle, tan(theta_B) = n, theta_i + theta_t = 90 degrees (so cos_t = sin(theta_B))
  // and the p-polarised amplitude vanishes: F = r_s^2 / 2.
  const double theta_b = std::atan(1.5);
  const double cos_i = std::cos(theta_b), cos_t = std::sin(theta_b);
  const double r_s = (cos_i - 1.5 * cos_t) / (cos_i + 1.5 * cos_t);
  EXPECT_NEAR(fresnel_dielectric(cos_i, 1.0, 1.5), 0.5 * r_s * r_s, 1e-14);
}

TEST(Snell, RefractionOfAKnownRay) {
  // 30 degrees from the normal into glass: sin(theta_t) = sin(30) / 1.5 = 1/3.
  const Vec3 n(0, 1, 0);
  const Vec3 d(std::sin(30 * kDeg), -std::cos(30 * kDeg), 0);
  Vec3 t;
  ASSERT_TRUE(refract(d, n, 1.0 / 1.5, t));
  EXPECT_NEAR(length(t), 1.0, 1e-15);
  EXPECT_NEAR(t.x, 1.0 / 3.0, 1e-15);                       // tangential part scaled by eta
  EXPECT_NEAR(t.y, -std::sqrt(1 - 1.0 / 9.0), 1e-15);       // continues downwards
  EXPECT_EQ(t.z, 0.0);                                      // in the plane of incidence
  // And back out again: the original direction.
  Vec3 back;
  ASSERT_TRUE(refract(t, n, 1.5, back));
  EXPECT_NEAR(length(back - d), 0.0, 1e-15);
}

TEST(Snell, ReflectionMirrorsAboutTheNormal) {
  const Vec3 r = reflect({0.6, -0.8, 0}, {0, 1, 0});
  EXPECT_NEAR(r.x, 0.6, 1e-15);
  EXPECT_NEAR(r.y, 0.8, 1e-15);
}

TEST(Snell, TotalInternalReflectionBeyondTheCriticalAngle) {
  const double critical = std::asin(1 / 1.5) / kDeg;  // 41.81 degrees
  const Vec3 n(0, 1, 0);                              // facing the glass side the ray comes from
  Vec3 out;
  for (double deg : {critical + 0.01, 50.0, 80.0}) {
    const Vec3 d(std::sin(deg * kDeg), -std::cos(deg * kDeg), 0);
    EXPECT_FALSE(refract(d, n, 1.5, out)) << deg;
    EXPECT_EQ(fresnel_dielectric(std::cos(deg * kDeg), 1.5, 1.0), 1.0) << deg;
  }
  const double below = critical - 0.5;
  const Vec3 d(std::sin(below * kDeg), -std::cos(below * kDeg), 0);
  EXPECT_TRUE(refract(d, n, 1.5, out));
  EXPECT_LT(fresnel_dielectric(std::cos(below * kDeg), 1.5, 1.0), 1.0);
}

// A light straight above a glass sphere over a black floor: every photon reaching the floor, through
// the sphere or not, arrives with exactly its emission weight.
Scene lens_scene(bool with_sphere) {
  Scene scene;
  scene.settings = fixtures::test_settings();
  scene.patches.push_back({"floor", fixtures::axis_rect(1, 0.0, -5, 5, -5, 5, +1), {0, 0, 0}});
  scene.lights.push_back({"light", fixtures::axis_rect(1, 3.99, -0.5, 0.5, -0.5, 0.5, -1), {100, 100, 100}});
  // The scene1 geometry along the vertical: a ball lens of focal length n R / (2 (n - 1)) = 0.9 m from
  // its centre images the light (2.69 m above the centre) 1.35 m below it, i.e. onto the floor.
  if (with_sphere) scene.spheres.push_back({"glass", {0, 1.3, 0}, 0.6, 1.5});
  return scene;
}

TEST(Dielectric, PhotonThroughTheSphereKeepsItsWeight) {
  enable_ftz_daz();
  const Scene scene = lens_scene(true);
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  int through = 0;
  for (int i = 0; i < 20000; ++i) {
    RecordingSink sink;
    TraceStats one;
    tracer.trace(i, sink, one);
    if (sink.hits.empty()) continue;  // escaped (missed the floor)
    ASSERT_EQ(sink.hits.size(), 1u);  // black floor: weight 0 after it, roulette ends the photon
    EXPECT_EQ(sink.hits[0].weight, Rgb(1, 1, 1)) << "photon " << i;
    through += one.rays >= 3;  // in, out, floor (or more with internal reflections)
  }
  EXPECT_GT(through, 400);  // ~4% of the photons, ~800 +- 28
}

// The caustic: a disc of radius 5 cm below the sphere's centre gets several times the irradiance it
// gets without the sphere (the sphere's shadow alone would make it darker).
TEST(Dielectric, SphereFocusesACausticBelowIt) {
  enable_ftz_daz();
  auto hits_near_centre = [](bool with_sphere) {
    const Scene scene = lens_scene(with_sphere);
    const Geometry geometry(scene);
    const Tracer tracer(scene, geometry);
    const Parallelogram& floor = scene.patches[0].shape;
    RecordingSink sink;
    TraceStats stats;
    for (int i = 0; i < 200000; ++i) tracer.trace(i, sink, stats);
    int n = 0;
    for (const Hit& h : sink.hits) {
      const Vec3 p = floor.point(h.s, h.t);
      n += p.x * p.x + p.z * p.z < 0.05 * 0.05;
    }
    return n;
  };
  const int plain = hits_near_centre(false), lens = hits_near_centre(true);
  // Without the sphere ~ 200000 * F(0.0079 m^2) ~ 60 hits; Poisson noise is ~8 hits.
  EXPECT_GT(plain, 20);
  EXPECT_GT(lens, 4 * plain) << "plain " << plain << ", lens " << lens;
}

// A tiny path cap on scene1: photons are capped, counted, and every photon still balances exactly.
TEST(Dielectric, PathCapIsCountedAndBalances) {
  enable_ftz_daz();
  Scene scene = fixtures::scene1();
  scene.settings.roulette = false;
  scene.settings.max_path_length = 3;
  const Geometry geometry(scene);
  const Tracer tracer(scene, geometry);
  NullSink sink;
  TraceStats total;
  for (int i = 0; i < 5000; ++i) {
    TraceStats one;
    tracer.trace(i, sink, one);
    EXPECT_LE(one.rays, 3u);
    if (one.capped_photons) {
      EXPECT_GT(one.capped.sum(), 0);
    }
    const Rgb accounted = one.absorbed_surfaces + one.absorbed_lights + one.escaped + one.capped;
    for (int c = 0; c < kChannels; ++c) ASSERT_NEAR(accounted[c], one.emitted[c], 1e-12 * one.emitted[c]);
    total.merge(one);
  }
  EXPECT_GT(total.capped_photons, 4000u);  // only photons hitting the light early escape the cap
  EXPECT_EQ(total.escaped_photons, 0u);
}

}  // namespace
}  // namespace hmcrad
