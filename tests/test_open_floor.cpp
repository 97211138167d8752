// open-floor against its closed form: the irradiance at a floor point is the light's exitance Phi / A
// times Lambert's point-to-polygon form factor. Any correct particle tracer converges to it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <iomanip>
#include <iostream>
#include <vector>

#include "hmcrad/geometry.hpp"
#include "hmcrad/transport.hpp"
#include "hmcrad/uniform_grid.hpp"
#include "scene_fixtures.hpp"

namespace hmcrad {
namespace {

// Lambert's form factor from a differential area at x (unit normal n) to a polygon fully above its
// tangent plane: F = (1 / 2 pi) sum_i gamma_i n . normalize(r_i x r_{i+1}), gamma_i the angle the edge
// subtends. The sign depends on the polygon's winding as seen from x; for a fully visible polygon the
// magnitude is the form factor.
double point_to_polygon_form_factor(const Vec3& x, const Vec3& n, const std::vector<Vec3>& vertices) {
  double sum = 0;
  for (std::size_t i = 0; i < vertices.size(); ++i) {
    const Vec3 a = normalize(vertices[i] - x), b = normalize(vertices[(i + 1) % vertices.size()] - x);
    const double gamma = std::acos(std::clamp(dot(a, b), -1.0, 1.0));
    sum += gamma * dot(n, normalize(cross(a, b)));
  }
  return std::abs(sum) / (2 * kPi);
}

// Gauss-Legendre nodes and weights on [0, 1] (Newton on the Legendre polynomial).
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.assign(n, 0);
  w.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    double z = std::cos(kPi * (i + 0.75) / (n + 0.5)), dp = 0;
    for (int it = 0; it < 100; ++it) {
      double p0 = 1, p1 = z;
      for (int k = 2; k <= n; ++k) {
        const double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1);
      const double dz = p1 / dp;
      z -= dz;
      if (std::abs(dz) < 1e-15) break;
    }
    x[i] = 0.5 * (1 - z);
    w[i] = 1.0 / ((1 - z * z) * dp * dp);  // = 2 / ((1 - z^2) P'^2), halved for [0, 1]
  }
}

struct OpenFloorRun {
  Scene scene = fixtures::open_floor();
  std::uint64_t photons = 1000000;
  int depth = 5;
  double watts_per_weight = 0;
  std::unique_ptr<UniformGrid> grid;
  TraceStats stats;

  OpenFloorRun() {
    enable_ftz_daz();
    const Geometry geometry(scene);
    const Tracer tracer(scene, geometry);
    watts_per_weight = tracer.watts_per_weight();
    grid = std::make_unique<UniformGrid>(scene, depth);
    for (std::uint64_t i = 0; i < photons; ++i) tracer.trace(i, *grid, stats);
  }

  // The closed-form irradiance (red channel; all channels are equal) averaged over cell (i, j), by
  // 8 x 8 Gauss-Legendre points: the integrand is smooth on the scale of a cell, so the quadrature
  // error is far below the Monte Carlo error.
  double exact_cell_irradiance(int i, int j) const {
    const Light& light = scene.lights[0];
    const Parallelogram& l = light.shape;
    const std::vector<Vec3> poly = {l.origin, l.origin + l.edge_u, l.origin + l.edge_u + l.edge_v, l.origin + l.edge_v};
    const double exitance = light.power[0] / l.area();
    const Parallelogram& floor = scene.patches[0].shape;
    static std::vector<double> gx, gw;
    if (gx.empty()) gauss_legendre(8, gx, gw);
    const int side = grid->cells_per_side();
    double sum = 0;
    for (int a = 0; a < 8; ++a)
      for (int b = 0; b < 8; ++b) {
        const Vec3 x = floor.point((i + gx[a]) / side, (j + gx[b]) / side);
        sum += gw[a] * gw[b] * point_to_polygon_form_factor(x, floor.normal(), poly);
      }
    return exitance * sum;
  }
};

const OpenFloorRun& run() {
  static const OpenFloorRun r;
  return r;
}

TEST(OpenFloor, GaussLegendreIntegratesPolynomialsExactly) {
  std::vector<double> x, w;
  gauss_legendre(8, x, w);
  for (int k = 0; k <= 15; ++k) {  // 8 points integrate degree <= 15 exactly
    double sum = 0;
    for (int i = 0; i < 8; ++i) sum += w[i] * std::pow(x[i], k);
    EXPECT_NEAR(sum, 1.0 / (k + 1), 1e-14) << "degree " << k;
  }
}

TEST(OpenFloor, FormFactorOfTheLightSeenStraightBelow) {
  // Directly below the centre of a parallel square of side a at height h, four corner rectangles of
  // the standard differential-to-parallel-rectangle form factor give F = (4/pi) x/s atan(x/s),
  // x = a / (2h), s = sqrt(1 + x^2).
  const double x = 0.25, s = std::sqrt(1 + x * x);
  const double expected = 4.0 / kPi * (x / s) * std::atan(x / s);
  const std::vector<Vec3> poly = {{-0.5, 2, -0.5}, {0.5, 2, -0.5}, {0.5, 2, 0.5}, {-0.5, 2, 0.5}};
  EXPECT_NEAR(point_to_polygon_form_factor({0, 0, 0}, {0, 1, 0}, poly), expected, 1e-14);
}

// Per cell: |estimate - exact| within 4 standard errors (from the cell's sum of squared weights) in at
// least 95% of cells. For a correct tracer the deviations are ~normal, so only ~0.006% of cells
// exceed 4 sigma; 95% leaves room for cells with few hits, where the normal approximation is poor.
// The mean squared z over 1024 cells must be 1 within 5 of its standard deviations sqrt(2/1024)
// (it checks the standard error itself is right).
TEST(OpenFloor, CellIrradianceMatchesClosedForm) {
  const OpenFloorRun& r = run();
  const int side = r.grid->cells_per_side();
  int within = 0, cells = 0;
  double z_sq = 0, max_z = 0, rel_sq = 0;
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      const double exact = r.exact_cell_irradiance(i, j);
      const Rgb e = r.grid->irradiance(0, i, j, r.photons, r.watts_per_weight);
      const Rgb se = r.grid->irradiance_std_error(0, i, j, r.photons, r.watts_per_weight);
      ASSERT_GT(se[0], 0) << "cell " << i << "," << j << " has no hits";
      EXPECT_EQ(e[0], e[1]);
      EXPECT_EQ(e[0], e[2]);
      const double z = (e[0] - exact) / se[0];
      within += std::abs(z) <= 4;
      z_sq += z * z;
      max_z = std::max(max_z, std::abs(z));
      rel_sq += (e[0] - exact) * (e[0] - exact) / (exact * exact);
      ++cells;
    }
  const double mean_z_sq = z_sq / cells;
  std::cout << "open-floor depth " << r.depth << ", " << r.photons << " photons: " << within << "/" << cells
            << " cells within 4 SE, max |z| " << max_z << ", mean z^2 " << mean_z_sq << ", RMS relative error "
            << std::sqrt(rel_sq / cells) << "\n";
  RecordProperty("max_abs_z", std::to_string(max_z));
  RecordProperty("mean_z_sq", std::to_string(mean_z_sq));
  EXPECT_GE(within, 0.95 * cells);
  EXPECT_NEAR(mean_z_sq, 1.0, 5 * std::sqrt(2.0 / cells));
}

// The flux onto the floor: the closed form integrated over the floor, against the sum of all floor
// hits. A photon hits the floor at most once, so the per-photon weight onto the floor is 0 or 1 (the
// single light's emission weight) and the standard error follows from the floor's sums.
TEST(OpenFloor, TotalFluxOntoTheFloorMatchesClosedForm) {
  const OpenFloorRun& r = run();
  const int side = r.grid->cells_per_side();
  double exact = 0, sum_w = 0, sum_w2 = 0;
  for (int j = 0; j < side; ++j)
    for (int i = 0; i < side; ++i) {
      exact += r.exact_cell_irradiance(i, j) * r.grid->cell_area(0);
      sum_w += r.grid->cell(0, i, j).weight[0];
      sum_w2 += r.grid->cell(0, i, j).weight_sq[0];
    }
  const double n = double(r.photons);
  const double flux = sum_w * r.watts_per_weight / n;
  const double se = std::sqrt((sum_w2 - sum_w * sum_w / n) / (n * (n - 1))) * r.watts_per_weight;
  std::cout << std::setprecision(8) << "open-floor flux onto the floor: " << flux << " W (closed form " << exact << " W), z = "
            << (flux - exact) / se << "\n";
  EXPECT_NEAR(flux, exact, 4 * se);
  // The floor reflects half of it; without roulette kills (weights stay >= 0.5) this is exact.
  EXPECT_EQ(r.stats.roulette_kills, 0u);
  EXPECT_NEAR(r.stats.absorbed_surfaces[0], 0.5 * sum_w, 1e-9 * sum_w);
}

}  // namespace
}  // namespace hmcrad
