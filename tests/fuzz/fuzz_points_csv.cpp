// libFuzzer target: the probe points CSV reader. Any input must either be read into finite points or
// be refused with InputError; anything else is a bug. The reader takes a path, so each input is
// written to one scratch file first.
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "hmcrad/errors.hpp"
#include "hmcrad/probe.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/hmcrad-fuzz-points-" + std::to_string(getpid()) + ".csv";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
  try {
    for (const hmcrad::ProbePoint& p : hmcrad::read_points_csv(path))
      if (!std::isfinite(p.point.x) || !std::isfinite(p.point.y) || !std::isfinite(p.point.z) || p.line < 2)
        std::abort();  // the reader promises finite points from data lines
  } catch (const hmcrad::InputError&) {
  }
  std::remove(path.c_str());
  return 0;
}
