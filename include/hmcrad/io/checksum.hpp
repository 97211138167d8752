#pragma once
// Integrity of results and checkpoints (docs/results-format.md, "Checksum"). A file's first
// kChecksumBlock bytes are an HDF5 user block, which HDF5 leaves to its user: hmcrad writes there
// "hmcrad-sha256 ", the SHA-256 of every byte after the block as 64 hex digits, a newline, and zeros
// to the end of the block. A byte changed anywhere (in the HDF5 part or in the block) is found before
// the file is read.
#include <cstdint>
#include <string>

namespace hmcrad {

constexpr std::uint64_t kChecksumBlock = 512;  // HDF5 accepts 0 or a power of two >= 512

// Writes the digest into the block of a closed file made with that user block. Throws
// std::runtime_error("FILE: ...") when it cannot (e.g. the disk is full).
void write_checksum(const std::string& path);

// Throws InputError("FILE: ...") when the file has no checksum block or its bytes do not match it.
void verify_checksum(const std::string& path);

}  // namespace hmcrad
