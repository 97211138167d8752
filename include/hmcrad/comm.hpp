#pragma once
// The one place MPI lives. The physics and the epoch loop talk to this small interface: a run on one
// rank goes through exactly the same calls as a run on many.
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace hmcrad {

class Comm {
 public:
  // Initialises MPI (once per process) when launched by an MPI launcher (mpirun, mpiexec, srun: see
  // launched_by_mpi) and finalises it on destruction; otherwise one rank without MPI, which spares a
  // singleton start-up of MPI (most of a short run's time, docs/performance.md).
  // The destructor waits for every rank to get there without keeping its core busy: a rank done with
  // its photons sleeps while the root writes the result, whose display solution uses that core.
  Comm(int* argc, char*** argv);
  // One rank, no MPI (benchmarks, tests).
  Comm();
  ~Comm();
  Comm(const Comm&) = delete;
  Comm& operator=(const Comm&) = delete;

  // True when the environment shows an MPI launcher started this process.
  static bool launched_by_mpi();

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool is_root() const { return rank_ == 0; }
  // How many of the job's ranks run on this rank's node (this one included).
  int node_size() const { return node_size_; }

  // The epochs' photon counters, shared by every rank and thread: returns counter `c`'s value and
  // adds n, so each caller gets the next chunk [value, value + n) of the epoch's photons and a faster
  // rank simply takes more chunks (dynamic load balance). Two counters, used by alternate epochs: a
  // rank may take chunks of the next epoch (into its look-ahead, run.hpp) while the root still closes
  // this one. Over MPI a one-sided MPI_Fetch_and_op on counters held by the root; callable from
  // several threads of a rank at once (the calls are serialised).
  static constexpr int kCounters = 2;
  std::uint64_t fetch_add_counter(int c, std::uint64_t n) const;
  // Sets counter `c` back to 0. Root only, and only while no rank can be using it: after the reduce
  // of the epoch that used it (every rank has finished taking its chunks) and before the broadcast
  // that lets any rank start the epoch after next, which uses it again.
  void reset_counter(int c) const;
  // Every rank's value, in rank order, on the root (empty elsewhere).
  std::vector<std::uint64_t> gather(std::uint64_t value) const;
  // Every rank's vector, concatenated in rank order, on the root (empty elsewhere). The total must
  // fit MPI's int counts (the caller checks with sum).
  std::vector<std::uint64_t> gather_all(const std::vector<std::uint64_t>& mine) const;
  // The sum over ranks, on every rank.
  std::uint64_t sum(std::uint64_t value) const;

  // Element-wise exact integer sum onto the root; other ranks' buffers are left unspecified.
  void reduce_sum_to_root(std::vector<std::uint64_t>& data) const;
  // Root's bytes to every rank (size first, then content).
  void broadcast(std::string& bytes) const;
  // The receiving side of broadcast() in steps, so that a rank can work while the root prepares what
  // it sends: start_receive(), then received() as often as it likes (true once the root has sent;
  // callable from any thread), then finish_receive() for the bytes. Not on the root. One at a time.
  void start_receive() const;
  bool received() const;
  std::string finish_receive() const;
  // Every rank's text, in rank order, on the root (empty elsewhere); collective.
  std::vector<std::string> gather_to_root(const std::string& text) const;
  // True on every rank if it is true on any rank (agreeing on a stop request at an epoch boundary).
  bool any(bool flag) const;
  void barrier() const;
  // Ends every rank of the job with this exit code (for errors only one rank saw).
  [[noreturn]] void abort(int code) const;

  // Turns off Nagle's algorithm (TCP_NODELAY) on every TCP socket this process has open; returns how
  // many. MPI_Finalize calls it first (see the destructor): PMIx's client socket to the launcher leaves
  // it on. Other descriptors (files, pipes, other sockets) are left alone.
  static int disable_nagle_on_tcp_sockets();

 private:
  int rank_ = 0, size_ = 1, node_size_ = 1;
  bool owns_mpi_ = false;  // this object initialised MPI, so it finalises it
  struct Window;           // the counters' MPI window (several ranks only)
  std::unique_ptr<Window> window_;
  struct Receipt;          // a broadcast being received (start_receive)
  std::unique_ptr<Receipt> receipt_;
  mutable std::atomic<std::uint64_t> local_counter_[kCounters] = {0, 0};  // the counters on one rank
  mutable std::mutex mpi_mutex_;  // serialises the threads' MPI calls: every MPI call takes it
};

}  // namespace hmcrad
