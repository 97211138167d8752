// parallel_for: every item once on any thread count, the caller's floating-point mode in the workers,
// and an item's exception back in the caller.
#include <gtest/gtest.h>

#include <xmmintrin.h>

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include "hmcrad/parallel.hpp"

namespace hmcrad {
namespace {

TEST(ParallelFor, CallsEveryItemOnceOnAnyThreadCount) {
  for (int threads : {1, 2, 3, 8}) {
    for (std::size_t block : {std::size_t(1), std::size_t(7), std::size_t(64)}) {
      const std::size_t n = 1000;
      std::vector<std::atomic<int>> calls(n);
      parallel_for(n, threads, [&](std::size_t i) { calls[i].fetch_add(1); }, block);
      for (std::size_t i = 0; i < n; ++i)
        ASSERT_EQ(calls[i].load(), 1) << threads << " threads, block " << block << ", item " << i;
    }
  }
  parallel_for(0, 4, [](std::size_t) { FAIL() << "no items, no calls"; });
}

TEST(ParallelFor, OneThreadRunsInOrderOnTheCaller) {
  std::vector<std::size_t> order;
  const std::thread::id caller = std::this_thread::get_id();
  parallel_for(100, 1, [&](std::size_t i) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    order.push_back(i);
  });
  ASSERT_EQ(order.size(), 100u);
  for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
}

TEST(ParallelFor, WorkersUseTheCallersFloatingPointMode) {
  const unsigned saved = _mm_getcsr();
  _mm_setcsr(saved | 0x8040u);  // flush-to-zero and denormals-are-zero
  std::vector<unsigned> mode(256);
  parallel_for(mode.size(), 4, [&](std::size_t i) { mode[i] = _mm_getcsr(); }, 1);
  _mm_setcsr(saved);
  for (unsigned m : mode) EXPECT_EQ(m & 0x8040u, 0x8040u);
}

TEST(ParallelFor, AnItemsExceptionReachesTheCaller) {
  for (int threads : {1, 3}) {
    std::atomic<int> calls{0};
    EXPECT_THROW(parallel_for(10000, threads,
                              [&](std::size_t i) {
                                calls.fetch_add(1);
                                if (i == 17) throw std::runtime_error("item 17");
                              }),
                 std::runtime_error);
    EXPECT_LT(calls.load(), 10000) << "the other threads stop taking items";
  }
}

}  // namespace
}  // namespace hmcrad
