#include "hmcrad/progress.hpp"

#include <unistd.h>

#include <cstdio>
#include <string>

namespace hmcrad {

namespace {
std::string hms(double seconds) {
  if (!(seconds >= 0) || seconds > 1e7) return "--:--";
  const long s = long(seconds + 0.5);
  char buf[32];
  if (s >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", s / 3600, s / 60 % 60, s % 60);
  else std::snprintf(buf, sizeof buf, "%02ld:%02ld", s / 60, s % 60);
  return buf;
}
}  // namespace

Progress::Progress(std::uint64_t total, bool quiet)
    : total_(total), quiet_(quiet), tty_(isatty(STDERR_FILENO) != 0),
      start_(std::chrono::steady_clock::now()), last_(start_) {}

void Progress::update(std::uint64_t done, std::uint64_t leaves, bool force) {
  if (quiet_) return;
  const auto now = std::chrono::steady_clock::now();
  if (!started_) { started_ = true; start_done_ = done; start_ = now; last_ = now; if (!force) return; }
  const double since_last = std::chrono::duration<double>(now - last_).count();
  if (!force && since_last < (tty_ ? 0.2 : 10.0)) return;
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const double rate = elapsed > 0 ? double(done - start_done_) / elapsed : 0;
  const double eta = rate > 0 ? double(total_ - done) / rate : -1;
  const double frac = total_ ? double(done) / double(total_) : 1;
  if (tty_) {
    const int width = 30, filled = int(frac * width);
    std::fprintf(stderr, "\r[%s%s] %5.1f%% %llu/%llu photons  %.3g photons/s  %llu leaves  ETA %s ",
                 std::string(filled, '#').c_str(), std::string(width - filled, '.').c_str(), 100 * frac,
                 (unsigned long long)done, (unsigned long long)total_, rate, (unsigned long long)leaves,
                 hms(eta).c_str());
  } else {
    std::fprintf(stderr, "progress: %llu/%llu photons (%.1f%%), %.3g photons/s, %llu leaves, ETA %s\n",
                 (unsigned long long)done, (unsigned long long)total_, 100 * frac, rate,
                 (unsigned long long)leaves, hms(eta).c_str());
  }
  std::fflush(stderr);
}

void Progress::finish(std::uint64_t done, std::uint64_t leaves) {
  if (quiet_) return;
  update(done, leaves, true);
  if (tty_) std::fputc('\n', stderr);
}

}  // namespace hmcrad
