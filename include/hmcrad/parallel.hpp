#pragma once
// Independent work items on several threads, with results that do not depend on how many: each item
// writes only its own slot of an output the caller sized, so the thread count changes when an item is
// computed, never what it computes.
#include <xmmintrin.h>

#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "hmcrad/heap.hpp"  // each worker asks for huge pages on its own heap

namespace hmcrad {

// Calls body(i) once for every i in [0, n), on up to `threads` threads (the caller's among them; 1 or
// less: the caller alone, in order). Items are taken in blocks of `block` from a shared counter, so
// threads that finish early take more. The workers run under the caller's floating-point mode (MXCSR:
// flush-to-zero, denormals-are-zero, rounding), so an item gives the same bits on any thread. The
// first exception an item throws is rethrown here after every thread has stopped.
template <class Body>
void parallel_for(std::size_t n, int threads, Body&& body, std::size_t block = 64) {
  block = std::max<std::size_t>(1, block);
  const std::size_t blocks = (n + block - 1) / block;
  const std::size_t workers = std::min<std::size_t>(std::size_t(std::max(1, threads)), blocks);
  if (workers <= 1) {
    for (std::size_t i = 0; i < n; ++i) body(i);
    return;
  }
  const unsigned mxcsr = _mm_getcsr();
  std::atomic<std::size_t> next{0};
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  std::mutex error_mutex;
  const auto work = [&] {
    for (std::size_t b; !failed.load(std::memory_order_relaxed) && (b = next.fetch_add(1)) < blocks;) {
      try {
        for (std::size_t i = b * block, end = std::min(n, i + block); i < end; ++i) body(i);
      } catch (...) {
        const std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        failed = true;
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(workers - 1);
  for (std::size_t k = 1; k < workers; ++k)
    pool.emplace_back([&] {
      _mm_setcsr(mxcsr);
      advise_thread_heap_huge_pages();
      work();
    });
  work();
  for (std::thread& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace hmcrad
