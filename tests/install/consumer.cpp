// Loads a scene through the installed library and prints what a user of hmcrad::core would look at.
#include <cstdio>

#include "hmcrad/errors.hpp"
#include "hmcrad/scene.hpp"
#include "hmcrad/version.hpp"

int main(int argc, char** argv) {
  if (argc != 2) return 2;
  try {
    const hmcrad::Scene scene = hmcrad::load_scene(argv[1]);
    double area = 0;
    for (const auto& p : scene.patches) area += p.shape.area();
    std::printf("hmcrad %s: %zu patches, %zu lights, %.3f m^2\n", hmcrad::kVersion, scene.patches.size(),
                scene.lights.size(), area);
  } catch (const hmcrad::InputError& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 2;
  }
  return 0;
}
