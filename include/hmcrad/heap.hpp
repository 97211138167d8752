#pragma once
#include <cstddef>
// The process's heap as a run wants it: freed memory kept, fresh memory backed by transparent huge
// pages (docs/performance.md, "Fresh pages and huge pages"). Advice only: where the kernel or the
// allocator does not follow it, nothing changes but the page faults' count.

namespace hmcrad {

// Makes the process's allocator keep freed memory instead of returning it to the kernel, so that the
// per-epoch buffers of the forest's size do not fault their pages in again every epoch. run() calls
// it; so do the benchmarks that time the exchange.
void keep_freed_memory();
// Asks for transparent huge pages on the heap grown since the last call (close_epoch calls it once
// an epoch): fresh memory then costs one page fault per 2 MB instead of one per 4 kB.
void advise_huge_pages();
// The same for the calling thread's own glibc arena (a thread other than the main one allocates from
// a heap of its own, mapped 64 MB at a time): parallel_for's workers call it, so that what they
// allocate at the end of a run (the display solution's fits) faults in 2 MB at a time.
void advise_thread_heap_huge_pages();
// How many elements of `bytes_each` bytes to reserve up front for arrays that may grow to `bound`
// elements: the bound, or what a quarter of the machine's physical memory holds if that is less (a
// reservation is address space, but an allocator or a strict overcommit setting may refuse more).
std::size_t reservable_count(std::size_t bound, std::size_t bytes_each);

}  // namespace hmcrad
