#pragma once
// The wall clock and the median the benchmarks share (bench_mesh, bench_result).
#include <algorithm>
#include <chrono>
#include <vector>

namespace hmcrad::bench {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// The middle value (the upper one of an even count): what the benchmarks print for repeated runs.
inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace hmcrad::bench
