// The process's heap, set up for rendering: memory freed is kept for the next use rather than
// returned to the system, and the heap is backed by 2 MiB pages where the kernel allows it.
//
// A render allocates tens of megabytes in small pieces (the spatial index's tapes, cells and
// grids) and frees them at the end. Each first touch of a 4 KiB page is a page fault; on some
// virtual machines one costs about 10 microseconds, and molecule.json's index faulted in
// about 5,000 pages: a third of its build time. With the heap on huge pages the same memory
// takes a few dozen faults.
#pragma once

namespace sdfray {

// Call once, early in main(), before any threads are started. The library never calls it:
// the heap is the program's to configure. Linux with glibc only; elsewhere it does nothing.
// What it does there (mallopt and madvise) changes where memory comes from, never what a
// computation gives.
void tune_heap_for_rendering();

}  // namespace sdfray
