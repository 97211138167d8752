#pragma once
// The results file (and checkpoint): a versioned HDF5 layout in the manner of a statepoint. Written
// only by the root, to a temporary name that is renamed into place, so a crash never leaves half a file.
// Layout and every dataset are documented in docs/results-format.md.
#include <string>
#include <vector>

#include "hmcrad/run_state.hpp"
#include "hmcrad/scene.hpp"

namespace hmcrad {

inline constexpr const char* kResultFileType = "hmcrad-result";
inline constexpr const char* kCheckpointFileType = "hmcrad-checkpoint";
inline constexpr std::int64_t kFormatVersion = 2;  // docs/results-format.md, "Versions"

// What identifies a run besides its state (checked on resume).
struct RunMeta {
  std::string method;
  Criterion criterion;        // unused for "uniform"
  double watts_per_weight = 1;
  int ranks = 1;
  double reference_noise = -1;  // a reference's own relative RMS noise (hmcrad reference), -1 otherwise
  std::vector<std::string> hosts;  // every rank's host name, in rank order (provenance only)
};

// Writes `path` atomically (path + ".tmp", then rename). Throws std::runtime_error on failure. A
// result's display solution (/mesh) is built on up to `threads` threads; the file does not depend on it.
void write_run_file(const std::string& path, bool checkpoint, const Scene& scene, const RunMeta& meta,
                    const RunState& state, int threads = 1);

// A run file read back: the scene re-parsed from the stored text, the meta and the state.
struct RunFile {
  std::string path;
  bool checkpoint = false;
  Scene scene;
  RunMeta meta;
  RunState state;
};

// Throws InputError("FILE: ...") on a missing, truncated, damaged (checksum, io/checksum.hpp), foreign
// or newer-format file.
RunFile read_run_file(const std::string& path);
// The same without the checksum: for the fuzzer, whose inputs must reach the reader's own checks.
RunFile read_run_file_unverified(const std::string& path);

// Per-node irradiance (W/m^2 per channel) from the node's summed weight over the photons it has seen;
// radiosity = rho * E.
Rgb node_irradiance(const Node& node, const Rgb& weight, const Scene& scene, std::uint64_t photons,
                    double watts_per_weight);
// Its standard error, from the node's summed weight and weight^2: each photon's contribution to the node
// is taken as the weight of its one hit there (a photon hitting the same node twice is rare and counts
// as two photons).
Rgb node_irradiance_stderr(const Node& node, const Rgb& weight, const Rgb& weight_sq, const Scene& scene,
                           std::uint64_t photons, double watts_per_weight);
// A node's corners in the world, counter-clockwise seen from the patch's front: four for a square cell,
// three for a triangle (its cell, docs/results-format.md).
std::vector<Vec3> leaf_corners(const Node& node, const Shape& shape);

}  // namespace hmcrad
