#include "hmcrad/io/checksum.hpp"

#include <fstream>
#include <stdexcept>
#include <string_view>

#include "hmcrad/digest.hpp"
#include "hmcrad/errors.hpp"

namespace hmcrad {
namespace {

constexpr std::string_view kMagic = "hmcrad-sha256 ";
constexpr std::size_t kHexDigits = 64;
constexpr std::string_view kHdf5Signature = "\x89HDF\r\n\x1a\n";  // where HDF5 puts it without a user block

std::string digest_after_block(std::istream& in, const std::string& path) {
  in.clear();
  in.seekg(std::streamoff(kChecksumBlock));
  try {
    return sha256_hex(in);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error(path + ": cannot compute its checksum: " + e.what());
  }
}

}  // namespace

void write_checksum(const std::string& path) {
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot reopen it to write its checksum");
  const std::string line = std::string(kMagic) + digest_after_block(f, path) + "\n";
  f.clear();
  f.seekp(0);
  f.write(line.data(), std::streamsize(line.size()));
  f.flush();
  if (!f) throw std::runtime_error(path + ": cannot write its checksum (is the disk full?)");
}

void verify_checksum(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path + ": cannot open it (missing or unreadable)");
  std::string block(kChecksumBlock, '\0');
  f.read(block.data(), std::streamsize(block.size()));
  // The block is exactly the magic, the hex digits, a newline and zeros, so a change anywhere in it shows.
  const std::size_t end = kMagic.size() + kHexDigits;
  const bool well_formed = f.gcount() == std::streamsize(kChecksumBlock) && block.compare(0, kMagic.size(), kMagic) == 0 &&
                           block.find_first_not_of("0123456789abcdef", kMagic.size()) == end && block[end] == '\n' &&
                           block.find_first_not_of('\0', end + 1) == std::string::npos;
  if (!well_formed && f.gcount() >= std::streamsize(kHdf5Signature.size()) &&
      block.compare(0, kHdf5Signature.size(), kHdf5Signature) == 0)
    throw InputError(path + ": an HDF5 file without hmcrad's checksum block: another program's, or an hmcrad result "
                            "of format version 1 (before checksums), which this program does not read; recompute it "
                            "from its scene");
  if (!well_formed)
    throw InputError(path + ": no valid hmcrad checksum block at its start (not an hmcrad result or checkpoint, "
                            "or its first bytes are damaged)");
  std::string digest;
  try {
    digest = digest_after_block(f, path);
  } catch (const std::runtime_error& e) {
    throw InputError(e.what());
  }
  if (digest != block.substr(kMagic.size(), kHexDigits))
    throw InputError(path + ": checksum mismatch: the file has changed since hmcrad wrote it (damaged on disk or "
                            "in a copy); use an intact copy, or start again without it");
}

}  // namespace hmcrad
