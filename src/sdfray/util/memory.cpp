#include "sdfray/util/memory.hpp"

#include <cstdlib>  // (first: it defines __GLIBC__)

#if defined(__linux__) && defined(__GLIBC__)
#include <malloc.h>
#include <sys/mman.h>
#include <unistd.h>

#include <cstdint>
#endif

namespace sdfray {

#if defined(__linux__) && defined(__GLIBC__)

void tune_heap_for_rendering() {
  constexpr int kMiB = 1 << 20;
  // One heap for every thread: the others' arenas would each fault in pages of their own.
  mallopt(M_ARENA_MAX, 1);
  // Blocks of any size come from the heap (up to 32 MiB; not from mappings of their own, unmapped when freed
  // and faulted in again when the next one is made), and freed memory stays in it.
  mallopt(M_MMAP_THRESHOLD, 32 * kMiB);  // (the most glibc takes)
  mallopt(M_TRIM_THRESHOLD, 512 * kMiB);
  // The heap grows 64 MiB at a time, so that one range holds what a render needs...
  mallopt(M_TOP_PAD, 64 * kMiB);
  const auto before = reinterpret_cast<uintptr_t>(sbrk(0));
  void* probe = std::malloc(kMiB);
  if (probe == nullptr) return;
  const auto after = reinterpret_cast<uintptr_t>(sbrk(0));
  std::free(probe);
  // ...and the range the heap just grew by is marked for huge pages (only a hint: with
  // transparent huge pages off, or none free, the kernel uses small ones). Nothing is marked
  // where the heap did not grow (its top already large enough, or an allocator that does not
  // use the program break); growth past these 64 MiB takes small pages.
  const auto page = static_cast<uintptr_t>(2 * kMiB);
  const auto from = (before + page - 1) & ~(page - 1);
  const auto to = after & ~(page - 1);
  if (after > before && to > from) madvise(reinterpret_cast<void*>(from), to - from, MADV_HUGEPAGE);
}

#else

void tune_heap_for_rendering() {}

#endif

}  // namespace sdfray
