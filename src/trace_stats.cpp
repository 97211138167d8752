// Energy bookkeeping: per photon, and summed exactly in fixed point.
#include "hmcrad/trace_stats.hpp"

#include "hmcrad/statistics.hpp"

namespace hmcrad {

void TraceStats::merge(const TraceStats& o) {
  photons += o.photons;
  rays += o.rays;
  diffuse_hits += o.diffuse_hits;
  capped_photons += o.capped_photons;
  escaped_photons += o.escaped_photons;
  roulette_kills += o.roulette_kills;
  emitted += o.emitted;
  absorbed_surfaces += o.absorbed_surfaces;
  absorbed_lights += o.absorbed_lights;
  escaped += o.escaped;
  capped += o.capped;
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

void ExactStats::merge(const ExactStats& other) {
  for (std::size_t i = 0; i < data.size(); ++i) data[i] += other.data[i];
}

TraceStats ExactStats::totals() const {
  TraceStats s;
  for (int i = 0; i < kCounts; ++i) s.*kCountFields[i] = data[i];
  for (int e = 0; e < kEnergies; ++e)
    for (int c = 0; c < kChannels; ++c) (s.*kEnergyFields[e])[c] = from_fixed(data[kCounts + e * kChannels + c]);
  return s;
}

}  // namespace hmcrad
