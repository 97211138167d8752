// The point reference (backward path tracing with next-event estimation) against two independent
// answers: Lambert's closed form on open-floor, and the forward photon tracer on a uniform grid of
// scene1 (occluder, glass sphere and its caustic, interreflection).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "hmcrad/evaluate.hpp"
#include "hmcrad/geometry.hpp"
#include "hmcrad/point_reference.hpp"
#include "hmcrad/transport.hpp"
#include "hmcrad/uniform_grid.hpp"
#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

struct ZStats {
  double mean_sq = 0, mean = 0, max_abs = 0;
  std::size_t n = 0;
};

ZStats z_stats(const std::vector<double>& z) {
  ZStats s;
  for (double v : z) {
    s.mean_sq += v * v;
    s.mean += v;
    s.max_abs = std::max(s.max_abs, std::abs(v));
  }
  s.n = z.size();
  s.mean_sq /= double(z.size());
  s.mean /= double(z.size());
  return s;
}

// For K independent standard normal z, mean(z^2) has mean 1 and standard deviation sqrt(2 / K), and
// mean(z) has standard deviation 1 / sqrt(K): four of those either way is the tolerance.
void expect_standard_normal(const ZStats& s) {
  const double k = double(s.n);
  EXPECT_NEAR(s.mean_sq, 1.0, 4 * std::sqrt(2 / k)) << "RMS z " << std::sqrt(s.mean_sq);
  EXPECT_NEAR(s.mean, 0.0, 4 / std::sqrt(k));
}

bool looks_standard_normal(const ZStats& s) {
  const double k = double(s.n);
  return std::abs(s.mean_sq - 1) <= 4 * std::sqrt(2 / k) && std::abs(s.mean) <= 4 / std::sqrt(k);
}

// open-floor: only direct light reaches the floor (its reflections leave the scene), so every point's
// exact irradiance is Lambert's. 200 area-uniform points, 1000 paths each.
TEST(PointReference, OpenFloorZScoresAgainstLambert) {
  enable_ftz_daz();
  const Scene scene = fixtures::open_floor();
  const Geometry geometry(scene);
  const PathTracer tracer(scene, geometry);
  const Patch& floor = scene.patches[0];
  std::vector<ReferencePoint> points;
  PhotonRng where(7, 0);
  for (int i = 0; i < 200; ++i) {
    const double s = where.uniform(), t = where.uniform();
    points.push_back({0, floor.shape.point(s, t)});
  }
  const std::vector<PointEstimate> e = estimate_points(tracer, points, 1000001, 1000, 2);
  std::vector<double> z, z_biased;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const double exact = closed_form_irradiance(scene.lights[0], points[i].point, floor.shape.normal())[0];
    ASSERT_GT(e[i].std_error[0], 0);
    z.push_back((e[i].irradiance[0] - exact) / e[i].std_error[0]);
    // The same comparison against an answer 1% off must fail, or it could not see a 1% bias.
    z_biased.push_back((e[i].irradiance[0] - 1.01 * exact) / e[i].std_error[0]);
    // Grey light and floor: every channel takes the same path.
    EXPECT_EQ(e[i].irradiance[0], e[i].irradiance[2]);
  }
  const ZStats s = z_stats(z);
  expect_standard_normal(s);
  EXPECT_FALSE(looks_standard_normal(z_stats(z_biased)));
  std::printf("open-floor: RMS z %.3f, mean z %.3f over %zu points\n", std::sqrt(s.mean_sq), s.mean, s.n);
}

// The answer depends on (seed, stream, paths) only: threads do not change a bit.
TEST(PointReference, IndependentOfThreads) {
  enable_ftz_daz();
  const Scene scene = fixtures::scene1();
  const Geometry geometry(scene);
  const PathTracer tracer(scene, geometry);
  std::vector<ReferencePoint> points;
  for (int i = 0; i < 7; ++i) points.push_back({0, scene.patches[0].shape.point(0.1 + 0.12 * i, 0.7)});
  const std::vector<PointEstimate> one = estimate_points(tracer, points, 5, 200, 1);
  const std::vector<PointEstimate> three = estimate_points(tracer, points, 5, 200, 3);
  for (std::size_t i = 0; i < points.size(); ++i) {
    EXPECT_EQ(one[i].irradiance, three[i].irradiance);
    EXPECT_EQ(one[i].std_error, three[i].std_error);
  }
}

// scene1 against the forward photon tracer on a depth-3 grid (8 x 8 cells per patch): a cell's mean
// irradiance estimated backwards by paths from area-uniform points in the cell, against the photons'
// cell mean; z uses both standard errors. Floor and ceiling cells: the floor holds the occluder's
// shadow, the sphere's shadow and its caustic (the light seen only through glass), the ceiling only
// indirect light.
TEST(PointReference, Scene1AgreesWithPhotonTracerOnAGrid) {
  enable_ftz_daz();
  const Scene scene = fixtures::scene1();
  const Geometry geometry(scene);
  const Tracer photons(scene, geometry);
  const int depth = 3, side = 1 << depth;
  const std::uint64_t n_photons = 1000000;
  UniformGrid grid(scene, depth);
  TraceStats stats;
  for (std::uint64_t i = 0; i < n_photons; ++i) photons.trace(i, grid, stats);

  const PathTracer paths(scene, geometry);
  const std::uint64_t n_paths = 1000;
  std::vector<double> z, z_biased;
  double caustic_z = 0;
  for (int patch = 0; patch < 2; ++patch) {  // the floor and the ceiling
    const Shape& shape = scene.patches[patch].shape;
    for (int j = 0; j < side; ++j)
      for (int i = 0; i < side; ++i) {
        const double forward = grid.irradiance(patch, i, j, n_photons, photons.watts_per_weight())[0];
        const double forward_se = grid.irradiance_std_error(patch, i, j, n_photons, photons.watts_per_weight())[0];
        double mean = 0, m2 = 0;
        const std::uint64_t stream = std::uint64_t((patch * side + j) * side + i);
        for (std::uint64_t k = 0; k < n_paths; ++k) {
          PhotonRng rng(99, (stream << 32) + k);
          const double s = (i + rng.uniform()) / side, t = (j + rng.uniform()) / side;
          const double e = paths.sample(patch, shape.point(s, t), rng)[0];
          const double d = e - mean;
          mean += d / double(k + 1);
          m2 += d * (e - mean);
        }
        const double backward_se = std::sqrt(m2 / double(n_paths - 1) / double(n_paths));
        const double se = std::hypot(forward_se, backward_se);
        if (se == 0) continue;  // the sealed floor under the box: both exactly 0
        z.push_back((mean - forward) / se);
        z_biased.push_back((mean - 1.05 * forward) / se);
        // The floor cell holding the caustic's centre (3.84, 0, 3.54).
        const Vec3 c = shape.point((i + 0.5) / side, (j + 0.5) / side);
        if (patch == 0 && std::abs(c.x - 3.84) < 0.32 && std::abs(c.z - 3.54) < 0.32) caustic_z = z.back();
      }
  }
  const ZStats s = z_stats(z);
  expect_standard_normal(s);
  // Single cells too: for 128 normal z, |z| > 4.5 somewhere has probability about 1e-3.
  EXPECT_LT(s.max_abs, 4.5);
  EXPECT_LT(std::abs(caustic_z), 4.5);
  EXPECT_FALSE(looks_standard_normal(z_stats(z_biased)));
  std::printf("scene1: RMS z %.3f, mean z %.3f, max |z| %.2f, caustic cell z %.2f over %zu cells\n",
              std::sqrt(s.mean_sq), s.mean, s.max_abs, caustic_z, s.n);
}

}  // namespace
}  // namespace hmcrad
