// End to end on scene1: after 2x10^5 photons the multistage mesh is finer along the
// occluder's penumbra and in the sphere's caustic on the floor than in a uniformly lit region of the
// floor, and finer there than the single-stage mesh.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "hmcrad/io/results.hpp"
#include "program.hpp"

namespace hmcrad {
namespace {

const std::string kScene = test_support::kSource + "/config/scene1.toml";

RunFile run_scene1(const std::string& method) {
  const std::string out = (std::filesystem::temp_directory_path() / ("refine-e2e-" + method + ".h5")).string();
  const std::string cmd = test_support::kBinary + " run " + kScene + " --photons 200000 --method " + method +
                          " --force -q --out " + out + " > /dev/null";
  EXPECT_EQ(test_support::shell(cmd), 0) << cmd;
  RunFile f = read_run_file(out);
  std::filesystem::remove(out);
  return f;
}

// Fraction of scene1's light square seen from floor point (x, 0, z) past the occluder box (slab test).
double light_visible(double x, double z) {
  const Vec3 lo{1, 0, 1}, hi{2, 1.5, 2}, o{x, 0, z};
  constexpr int n = 8;
  int seen = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Vec3 d = Vec3{2 + (i + 0.5) / n, 3.99, 2 + (j + 0.5) / n} - o;
      double t0 = 1e-9, t1 = 1;
      for (int a = 0; a < 3; ++a) {
        const double ta = (lo[a] - o[a]) / d[a], tb = (hi[a] - o[a]) / d[a];
        t0 = std::max(t0, std::min(ta, tb));
        t1 = std::min(t1, std::max(ta, tb));
      }
      seen += t0 >= t1;
    }
  return double(seen) / (n * n);
}

struct FloorDepths {
  double penumbra = 0, lit = 0, caustic = 0;
};

// Mean leaf depth over a 5 cm grid of floor points in each region. The floor patch maps
// (x, z) -> (s, t) = (z / 5, x / 5) (config/scene1.toml).
FloorDepths floor_depths(const RunFile& f) {
  const Forest& forest = f.state.forest;
  double sum[3] = {0, 0, 0};
  int count[3] = {0, 0, 0};
  for (double x = 0.025; x < 5; x += 0.05)
    for (double z = 0.025; z < 5; z += 0.05) {
      const bool under_box = x >= 1 && x <= 2 && z >= 1 && z <= 2;
      const double v = light_visible(x, z);
      int region = -1;
      if (!under_box && v > 0.05 && v < 0.95) region = 0;
      else if (x >= 0.2 && x <= 1.2 && z >= 3.6 && z <= 4.8) region = 1;  // lit, away from both shadows
      else if ((x - 3.84) * (x - 3.84) + (z - 3.54) * (z - 3.54) < 0.01) region = 2;
      if (region < 0) continue;
      sum[region] += forest.node(forest.locate(0, z / 5, x / 5)).depth;
      ++count[region];
    }
  EXPECT_GT(count[0], 100);
  EXPECT_GT(count[1], 100);
  EXPECT_GT(count[2], 5);
  return {sum[0] / count[0], sum[1] / count[1], sum[2] / count[2]};
}

TEST(RefinementScene1, MultistageRefinesPenumbraAndCausticMoreThanLitFloor) {
  const RunFile single = run_scene1("count");
  const FloorDepths s = floor_depths(single);
  for (const std::string method : {"count+multistage", "multichannel+multistage"}) {
    const RunFile f = run_scene1(method);
    ASSERT_EQ(f.scene.patches[0].name, "floor");
    const FloorDepths d = floor_depths(f);
    RecordProperty(method + "_depths", std::to_string(d.penumbra) + "/" + std::to_string(d.lit) + "/" +
                                           std::to_string(d.caustic));
    EXPECT_GT(d.penumbra, d.lit) << method << ": penumbra not finer than the lit floor";
    EXPECT_GT(d.caustic, d.lit + 1) << method << ": caustic not finer than the lit floor";
    EXPECT_GT(d.penumbra, s.penumbra) << method << ": penumbra not finer than single-stage";
    EXPECT_GT(d.caustic, s.caustic) << method << ": caustic not finer than single-stage";
  }
}

}  // namespace
}  // namespace hmcrad
