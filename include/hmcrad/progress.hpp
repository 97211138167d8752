#pragma once
// Progress of a long run on rank 0: a live bar on a terminal, plain periodic lines in batch logs.
#include <chrono>
#include <cstdint>

namespace hmcrad {

class Progress {
 public:
  Progress(std::uint64_t total, bool quiet);
  // Called at every epoch boundary; prints at most every `interval` (bar: 0.2 s, lines: 10 s).
  void update(std::uint64_t done, std::uint64_t leaves, bool force = false);
  void finish(std::uint64_t done, std::uint64_t leaves);

 private:
  std::uint64_t total_, start_done_ = 0;
  bool quiet_, tty_, started_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace hmcrad
