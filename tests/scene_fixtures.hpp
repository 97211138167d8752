#pragma once
// The shipped scenes of docs/scenes.md built in code, so transport tests do not depend on the
// TOML loader (test_transport checks that config/*.toml describe the same scenes).
#include <string>
#include <utility>
#include <vector>

#include "hmcrad/hit.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad::fixtures {

// An axis-aligned rectangle at coordinate `axis` = value, spanning [lo_a, hi_a] x [lo_b, hi_b] along
// the two other axes (in x, y, z order), whose front (cross(edge_u, edge_v)) faces `facing` (+1/-1)
// along `axis`.
inline Parallelogram axis_rect(int axis, double value, double lo_a, double hi_a, double lo_b, double hi_b,
                               int facing) {
  const int a = axis == 0 ? 1 : 0;
  const int b = axis == 2 ? 1 : 2;
  double o[3], ea[3] = {0, 0, 0}, eb[3] = {0, 0, 0};
  o[axis] = value;
  o[a] = lo_a;
  o[b] = lo_b;
  ea[a] = hi_a - lo_a;
  eb[b] = hi_b - lo_b;
  Vec3 u(ea[0], ea[1], ea[2]), v(eb[0], eb[1], eb[2]);
  const Vec3 n = cross(u, v);
  if ((n[axis] > 0) != (facing > 0)) std::swap(u, v);
  return {Vec3(o[0], o[1], o[2]), u, v};
}

// Settings common to the test scenes: a fixed seed, the defaults otherwise.
inline RunSettings test_settings() {
  RunSettings s;
  s.seed = 1;
  return s;
}

// The 5 x 4 x 5 m room of scene1/scene2, fronts facing inwards.
inline void add_room(Scene& scene) {
  const Rgb white(0.80, 0.80, 0.80), yellow(0.80, 0.70, 0.20), grey(0.50, 0.50, 0.50);
  scene.patches.push_back({"floor", axis_rect(1, 0.0, 0, 5, 0, 5, +1), white});
  scene.patches.push_back({"ceiling", axis_rect(1, 4.0, 0, 5, 0, 5, -1), yellow});
  scene.patches.push_back({"wall-x0", axis_rect(0, 0.0, 0, 4, 0, 5, +1), grey});
  scene.patches.push_back({"wall-x5", axis_rect(0, 5.0, 0, 4, 0, 5, -1), grey});
  scene.patches.push_back({"wall-back", axis_rect(2, 0.0, 0, 5, 0, 4, +1), grey});
  scene.patches.push_back({"wall-front", axis_rect(2, 5.0, 0, 5, 0, 4, -1), grey});
}

inline Scene scene1() {
  Scene scene;
  scene.settings = test_settings();
  add_room(scene);
  add_box(scene, "occluder", {1.0, 0.0, 1.0}, {2.0, 1.5, 2.0}, {0.50, 0.50, 0.50}, {"bottom"});
  scene.lights.push_back({"light", axis_rect(1, 3.99, 2, 3, 2, 3, -1), {100, 100, 100}});
  scene.spheres.push_back({"glass", {3.4, 1.3, 3.2}, 0.6, 1.5});
  return scene;
}

inline Scene scene2() {
  Scene scene;
  scene.settings = test_settings();
  add_room(scene);
  scene.lights.push_back({"light-a", axis_rect(1, 3.99, 1, 2, 2, 3, -1), {120, 20, 10}});
  scene.lights.push_back({"light-b", axis_rect(1, 3.99, 3, 4, 2, 3, -1), {10, 20, 120}});
  return scene;
}

inline Scene open_floor() {
  Scene scene;
  scene.settings = test_settings();
  scene.patches.push_back({"floor", axis_rect(1, 0.0, -2, 2, -2, 2, +1), {0.50, 0.50, 0.50}});
  scene.lights.push_back({"light", axis_rect(1, 2.0, -0.5, 0.5, -0.5, 0.5, -1), {100, 100, 100}});
  return scene;
}

// A sink that keeps every hit, in order (for determinism tests).
struct RecordingSink : HitSink {
  std::vector<Hit> hits;
  void record(const Hit& hit) override { hits.push_back(hit); }
};

// A sink that drops hits (when only the bookkeeping matters).
struct NullSink : HitSink {
  void record(const Hit&) override {}
};

inline std::string source_path(const std::string& relative) { return std::string(HMCRAD_SOURCE_DIR) + "/" + relative; }

}  // namespace hmcrad::fixtures
