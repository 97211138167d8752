#pragma once
// The one place MPI lives. The physics and the epoch loop talk to this small interface: a run on one
// rank goes through exactly the same calls as a run on many.
#include <cstdint>
#include <string>
#include <vector>

namespace hmcrad {

class Comm {
 public:
  // Initialises MPI (once per process) and finalises it on destruction.
  Comm(int* argc, char*** argv);
  ~Comm();
  Comm(const Comm&) = delete;
  Comm& operator=(const Comm&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }

  // Element-wise exact integer sum onto the root; other ranks' buffers are left unspecified.
  void reduce_sum_to_root(std::vector<std::uint64_t>& data) const;
  // Root's bytes to every rank (size first, then content).
  void broadcast(std::string& bytes) const;
  // Every rank's text, in rank order, on the root (empty elsewhere); collective.
  std::vector<std::string> gather_to_root(const std::string& text) const;
  // True on every rank if it is true on any rank (agreeing on a stop request at an epoch boundary).
  bool any(bool flag) const;
  void barrier() const;
  // Ends every rank of the job with this exit code (for errors only one rank saw).
  [[noreturn]] void abort(int code) const;

 private:
  int rank_ = 0, size_ = 1;
};

}  // namespace hmcrad
