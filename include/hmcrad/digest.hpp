#pragma once
// SHA-256 digests, as 64 lower-case hex digits (OpenSSL): mesh file provenance (mesh.hpp) and the
// checksums of results and checkpoints (io/checksum.hpp).
#include <istream>
#include <string>

namespace hmcrad {

// The digest of every byte from the stream's current position to its end. Throws std::runtime_error
// on a read error (the caller names the file).
std::string sha256_hex(std::istream& in);

}  // namespace hmcrad
