#include "hmcrad/heap.hpp"

#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <limits>
#include <string>

namespace hmcrad {

void keep_freed_memory() {
  static bool done = false;  // the command line calls it before the scene is read, run() again
  if (done) return;
  done = true;
  // glibc hands blocks above its mmap threshold (adaptive, at most 32 MB) straight back to the kernel
  // when they are freed, and trims the heap's top beyond its trim threshold. The epoch loop frees and
  // allocates blocks of the forest's size every epoch (its own tallies, MPI's reduce buffers), so
  // each epoch paid a page fault for every 4 kB of them again: measured on the 2006-patch scene on 2
  // ranks, the reduce of 5 MB tallies took 18 ms instead of 3 ms, and the run 4.7 s instead of 3.6 s
  // (docs/performance.md). Keeping freed memory in the heap costs at most the largest tallies' size.
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, std::numeric_limits<int>::max());
  // Even memory touched once costs a fault per 4 kB page: reading a 10^5-triangle mesh and writing
  // its result faulted in about 130 MB, 32,000 faults, a third of the office scene's serial start and
  // end (docs/performance.md, "The serial start and end"). So the heap's first kHugeHeap bytes are
  // asked to be backed by transparent huge pages (2 MB a fault), which the kernel honours where its
  // setting is "madvise" or "always" and ignores where it is "never". Claiming the block and freeing it
  // again leaves it as the heap's free top, untouched (only its first page is written), since the
  // heap is no longer trimmed; later blocks are carved out of it. What grows beyond it is advised
  // once an epoch (advise_huge_pages).
  constexpr std::size_t kHugeHeap = std::size_t(512) << 20, kHugePage = std::size_t(2) << 20;
  if (void* block = std::malloc(kHugeHeap)) {
    const auto first = (reinterpret_cast<std::uintptr_t>(block) + kHugePage - 1) & ~(kHugePage - 1);
    const auto last = (reinterpret_cast<std::uintptr_t>(block) + kHugeHeap) & ~(kHugePage - 1);
    if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
    std::free(block);
  }
  // Beyond that block, the heap grows in steps of 64 MB (address space only: a page costs memory once
  // touched), so that advise_huge_pages, called once an epoch, covers what the next epoch allocates
  // there before it is touched (a large forest's tallies and statistics outgrow 512 MB).
  mallopt(M_TOP_PAD, 64 << 20);
  advise_huge_pages();
}

void advise_huge_pages() {
  // The forest's arrays, its statistics, the tallies and the exchange's buffers grow with the forest,
  // and each growth writes fresh pages. In this VM a fault costs about 14 us per 4 kB page and about
  // 120 us per 2 MB one (docs/performance.md, "Fresh pages and huge pages"). keep_freed_memory
  // advises the heap's first 512 MB; this advises what the heap has grown by since (the whole heap
  // the first time). Advice already given stays; the heap's new top is a new range, hence once an
  // epoch.
  constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
  static std::uintptr_t from = [] {
    std::ifstream maps("/proc/self/maps");
    for (std::string line; std::getline(maps, line);)
      if (line.ends_with("[heap]")) return std::uintptr_t(std::stoull(line.substr(0, line.find('-')), nullptr, 16));
    return std::uintptr_t(0);
  }();
  if (from == 0) return;  // no heap found: nothing to advise
  const std::uintptr_t start = (from + kHuge - 1) & ~(kHuge - 1);
  const std::uintptr_t top = reinterpret_cast<std::uintptr_t>(sbrk(0)) & ~(kHuge - 1);
  if (top <= start) return;
  // Advice only: a kernel without transparent huge pages refuses it, and the heap works as before.
  if (madvise(reinterpret_cast<void*>(start), top - start, MADV_HUGEPAGE) == 0) from = top;
}

std::size_t reservable_count(std::size_t bound, std::size_t bytes_each) {
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages <= 0 || page <= 0 || bytes_each == 0) return bound;
  const std::size_t quarter = std::size_t(pages) / 4 * std::size_t(page);
  return std::min(bound, quarter / bytes_each);
}

void advise_thread_heap_huge_pages() {
  // glibc's arenas other than the main one are heaps of HEAP_MAX_SIZE (2 x the largest mmap threshold,
  // 64 MB on 64-bit), each aligned to its size, reserved whole and made usable as the arena grows; a
  // new thread takes a free arena or makes one. Advice only: where the block is not in such a heap
  // (the main thread's, or another allocator's) the range is the main heap's or unmapped, and the call
  // changes nothing that holds values.
  constexpr std::uintptr_t kArenaHeap = std::uintptr_t(64) << 20;
  void* probe = std::malloc(1);
  if (!probe) return;
  const auto at = reinterpret_cast<std::uintptr_t>(probe);
  std::free(probe);
  const auto brk_top = reinterpret_cast<std::uintptr_t>(sbrk(0));
  if (at < brk_top) return;  // the main heap (below the program break): keep_freed_memory advises it
  madvise(reinterpret_cast<void*>(at & ~(kArenaHeap - 1)), kArenaHeap, MADV_HUGEPAGE);
}

}  // namespace hmcrad
