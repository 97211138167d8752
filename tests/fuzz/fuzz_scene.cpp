// libFuzzer target: the scene reader (TOML text to a checked Scene, [[mesh]] files included). Any input
// must either parse or be refused with InputError; anything else (another exception, a crash, a
// sanitizer report, a hang) is a bug. Mesh files named by the input are looked up beside the scene
// path, in the folder HMCRAD_FUZZ_SCENE_DIR (tests/fuzz/run.sh: the shipped config/, with its meshes).
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>

#include "hmcrad/errors.hpp"
#include "hmcrad/scene.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = [] {
    const char* dir = std::getenv("HMCRAD_FUZZ_SCENE_DIR");
    return std::string(dir ? dir : ".") + "/fuzz.toml";
  }();
  try {
    (void)hmcrad::parse_scene(std::string(reinterpret_cast<const char*>(data), size), path);
  } catch (const hmcrad::InputError&) {
  }
  return 0;
}
