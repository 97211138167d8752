#include "hmcrad/tally.hpp"

namespace hmcrad {

void EpochTally::add_to(Forest& forest) const {
  const std::size_t nodes = data_.size() / kFields;
  for (std::size_t id = 0; id < nodes; ++id) {
    const std::uint64_t* f = &data_[id * kFields];
    if (f[0] == 0) continue;
    Rgb w, w2;
    for (int c = 0; c < kChannels; ++c) {
      w[c] = from_fixed(f[1 + c]);
      w2[c] = from_fixed(f[1 + kChannels + c]);
    }
    forest.add(static_cast<NodeId>(id), f[0], w, w2);
  }
}

namespace {
Rgb TraceStats::*const kEnergyFields[ExactStats::kEnergies] = {
    &TraceStats::emitted, &TraceStats::absorbed_surfaces, &TraceStats::absorbed_lights, &TraceStats::escaped,
    &TraceStats::capped};
std::uint64_t TraceStats::*const kCountFields[ExactStats::kCounts] = {
    &TraceStats::photons,         &TraceStats::rays,            &TraceStats::diffuse_hits,
    &TraceStats::capped_photons,  &TraceStats::escaped_photons, &TraceStats::roulette_kills};
}  // namespace

void ExactStats::add(const TraceStats& photon) {
  for (int i = 0; i < kCounts; ++i) data[i] += photon.*kCountFields[i];
  for (int e = 0; e < kEnergies; ++e)
    for (int c = 0; c < kChannels; ++c) data[kCounts + e * kChannels + c] += to_fixed((photon.*kEnergyFields[e])[c]);
}

TraceStats ExactStats::totals() const {
  TraceStats s;
  for (int i = 0; i < kCounts; ++i) s.*kCountFields[i] = data[i];
  for (int e = 0; e < kEnergies; ++e)
    for (int c = 0; c < kChannels; ++c) (s.*kEnergyFields[e])[c] = from_fixed(data[kCounts + e * kChannels + c]);
  return s;
}

}  // namespace hmcrad
