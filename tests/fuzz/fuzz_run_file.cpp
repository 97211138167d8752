// libFuzzer target: the result/checkpoint reader on mutated HDF5 files (seeds: small results and
// checkpoints). Each input is written to a scratch file and read with the checksum check skipped, so
// that damaged files reach the HDF5 reader and hmcrad's own checks of what it reads; read_run_file
// itself refuses any changed byte before reading. Any input must be read or refused with InputError.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "hmcrad/errors.hpp"
#include "hmcrad/io/results.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string path = "/tmp/hmcrad-fuzz-run-" + std::to_string(getpid()) + ".h5";
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (!f || std::fwrite(data, 1, size, f) != size || std::fclose(f) != 0) std::abort();
  try {
    (void)hmcrad::read_run_file_unverified(path);
  } catch (const hmcrad::InputError&) {
  }
  std::remove(path.c_str());
  return 0;
}
