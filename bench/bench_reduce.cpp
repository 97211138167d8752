// The epoch exchange's cost on this machine: Comm::reduce_sum_to_root of T tally entries (7 uint64 per
// node) and Comm::broadcast of a split list, timed over repetitions. Run under mpirun:
//   mpirun -np 2 build/release/bench_reduce
// Prints seconds per call, and the latency (alpha, smallest message) and bandwidth (beta, largest) of
// reduce(bytes) = alpha + bytes / beta: the constants of the README's cost model.
#include <chrono>
#include <cstdio>
#include <string>
#include <vector>

#include "hmcrad/comm.hpp"
#include "hmcrad/heap.hpp"
#include "hmcrad/run.hpp"

using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  hmcrad::Comm comm(&argc, &argv);
  hmcrad::keep_freed_memory();  // as a run does
  std::vector<double> sizes, times;
  for (std::size_t nodes : {100, 1000, 10000, 100000, 1000000}) {
    std::vector<std::uint64_t> buffer(nodes * 7, 1);
    const int reps = nodes >= 1000000 ? 5 : 50;
    comm.barrier();
    const auto t0 = Clock::now();
    for (int r = 0; r < reps; ++r) comm.reduce_sum_to_root(buffer);
    comm.barrier();
    const double per_call = std::chrono::duration<double>(Clock::now() - t0).count() / reps;
    sizes.push_back(double(buffer.size() * 8));
    times.push_back(per_call);
    if (comm.is_root())
      std::printf("reduce   %8zu nodes (%10.0f bytes): %10.3f ms per call\n", nodes, sizes.back(), per_call * 1e3);
  }
  for (std::size_t splits : {10, 1000}) {
    std::string bytes(splits * 4, 'x');
    comm.barrier();
    const auto t0 = Clock::now();
    for (int r = 0; r < 50; ++r) comm.broadcast(bytes);
    comm.barrier();
    const double per_call = std::chrono::duration<double>(Clock::now() - t0).count() / 50;
    if (comm.is_root()) std::printf("broadcast %6zu splits (%6zu bytes): %10.3f ms per call\n", splits, bytes.size(), per_call * 1e3);
  }
  if (comm.is_root())
    // Latency from the smallest message, bandwidth from the largest: the two ends of the cost model.
    std::printf("on %d ranks: reduce(bytes) ~ %.1f us + bytes / %.3f GB/s\n", comm.size(), times.front() * 1e6,
                sizes.back() / (times.back() - times.front()) * 1e-9);
  return 0;
}
