// The allocator set-up a run makes before it reads the scene (keep_freed_memory, heap.hpp).
// The sanitize preset leaves these tests out: AddressSanitizer replaces glibc's allocator, which is what
// they check (CMakePresets.json).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>

#include "hmcrad/heap.hpp"

namespace {

// The VmFlags line of the mapping in /proc/self/smaps that holds `p`, or "" if none does.
std::string vm_flags_of(const void* p) {
  const auto at = reinterpret_cast<std::uintptr_t>(p);
  std::ifstream smaps("/proc/self/smaps");
  std::string line;
  bool inside = false;
  while (std::getline(smaps, line)) {
    std::uintptr_t lo = 0, hi = 0;
    char dash = 0;
    std::istringstream range(line);
    if (range >> std::hex >> lo >> dash >> hi && dash == '-' && line.find(':') > line.find(' ')) {
      inside = lo <= at && at < hi;
    } else if (inside && line.rfind("VmFlags:", 0) == 0) {
      return line;
    }
  }
  return "";
}

}  // namespace

// A block of the size of a large scene's arrays comes from the heap's region that asks for
// transparent huge pages ("hg" in its mapping's flags). Without the set-up, glibc maps a block this
// large on its own, without the flag, and returns it to the kernel when it is freed.
TEST(Heap, LargeBlocksComeFromTheRegionBackedByHugePages) {
  hmcrad::keep_freed_memory();
  constexpr std::size_t kSize = std::size_t(64) << 20;
  char* block = static_cast<char*>(std::malloc(kSize));
  ASSERT_NE(block, nullptr);
  // Its middle: the region starts at the first 2 MB boundary in the heap, which may be inside the block.
  const std::string flags = vm_flags_of(block + kSize / 2);
  std::free(block);
  ASSERT_FALSE(flags.empty()) << "no mapping in /proc/self/smaps holds the block";
  EXPECT_NE((flags + " ").find(" hg "), std::string::npos) << flags;
}

// Epochs grow the heap, and the run asks for huge pages on what it grew by (advise_huge_pages) beyond
// the first 512 MB, which keep_freed_memory advises: a block reaching past them is covered once the
// next epoch advises again. Where the kernel has transparent huge pages the heap's mapping then
// carries the "hg" flag; the advice changes no value either way. The block is never touched, so it
// costs address space, not memory.
TEST(Heap, WhatAnEpochGrowsBeyondTheFirstRegionIsAdvisedOnceAnEpoch) {
  hmcrad::keep_freed_memory();
  constexpr std::size_t kBlock = std::size_t(640) << 20;  // under the mmap threshold: on the heap
  std::unique_ptr<char, decltype(&std::free)> grown(static_cast<char*>(std::malloc(kBlock)), &std::free);
  ASSERT_NE(grown, nullptr);
  const char* past_first_advice = grown.get() + kBlock - (std::size_t(8) << 20);
  hmcrad::advise_huge_pages();
  const std::string flags = vm_flags_of(past_first_advice);
  ASSERT_NE(flags, "") << "no mapping holds the block";
  if (std::filesystem::exists("/sys/kernel/mm/transparent_hugepage/enabled"))
    EXPECT_NE((flags + " ").find(" hg "), std::string::npos) << flags;
  else
    EXPECT_EQ((flags + " ").find(" hg "), std::string::npos) << flags;
}

// A worker thread of parallel_for allocates from its own glibc arena, not the main heap: the display
// solution's fits at the end of a run. advise_thread_heap_huge_pages, which each worker calls first,
// marks that arena's heap for huge pages; without it the arena's mapping has no "hg" flag and its
// memory faults in 4 kB at a time.
TEST(Heap, AWorkerThreadsArenaIsAdvisedForHugePages) {
  hmcrad::keep_freed_memory();
  std::string flags;
  std::thread worker([&] {
    hmcrad::advise_thread_heap_huge_pages();
    constexpr std::size_t kSize = std::size_t(8) << 20;  // under the mmap threshold: in the arena
    std::unique_ptr<char, decltype(&std::free)> block(static_cast<char*>(std::malloc(kSize)), &std::free);
    if (block) flags = vm_flags_of(block.get() + kSize / 2);
  });
  worker.join();
  ASSERT_FALSE(flags.empty()) << "no mapping in /proc/self/smaps holds the worker's block";
  if (std::filesystem::exists("/sys/kernel/mm/transparent_hugepage/enabled"))
    EXPECT_NE((flags + " ").find(" hg "), std::string::npos) << flags;
  else
    EXPECT_EQ((flags + " ").find(" hg "), std::string::npos) << flags;
}

// The room run() reserves for the forest: the bound where it fits in a quarter of the machine's
// memory, else what does (a bound of 2^31 nodes of 1 kB each would be 2 TB).
TEST(Heap, ReservableCountIsTheBoundOrAQuarterOfTheMemory) {
  EXPECT_EQ(hmcrad::reservable_count(1000, 147), 1000u);
  const std::size_t huge = std::size_t(1) << 31;
  const std::size_t room = hmcrad::reservable_count(huge, 1024);
  EXPECT_LT(room, huge);
  EXPECT_GT(room, 0u);
  EXPECT_EQ(hmcrad::reservable_count(huge, 2048), room / 2);
}
