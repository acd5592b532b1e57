#pragma once
// The malloc policy of a program that detects scans (the CLI, the daemon, the benchmarks).
//
// A 1.1 M-point scan makes ~200 MB of buffers and images per detection. glibc's defaults
// (buffers above 128 KB-32 MB mmapped, freed memory trimmed, 8 arenas per core, 4 KB pages)
// cost this product in two ways, both measured on the 2-core cell VM:
//  - every fresh mapping pays a page fault per 4 KB when first written (~6 us each here):
//    the projection stage took 256 ms instead of 80 on repeated scans until freed memory
//    stayed in the heap;
//  - the projection and CSR index scatter points into 6 MB images column by column (a
//    profile crosses every image row): with 4 KB pages each write lands on another page.
//    perf puts the projection's time on those scattered loads and stores; marking the heap
//    for huge pages (GLIBC_TUNABLES=glibc.malloc.hugetlb=1, quiet VM) took BM_Projection
//    from 77 to 56 ms in 2 of 3 runs (the third 75).
// So: big buffers from the heap and kept there, and the heap reserved up front and marked for
// transparent huge pages (madvise; the kernel's THP mode "madvise" or "always" honours it,
// "never" ignores it and nothing else changes). The daemon also uses one arena: scans arriving
// on different gRPC threads fragmented one heap per thread and RSS kept rising (712 -> 815 MB
// in 60 s at 4 clients; one arena 455 -> 475 MB). The CLI and the benchmark keep glibc's
// arenas: with one, the per-face stages' threads wait on its lock.
// Measured (2026-12-17, 1.1 M-point sweep): `stevedore detect` 39,000 -> 2,700-5,000 minor
// faults, user CPU 1.13 -> 0.70 s (with the libpng change); one arena against glibc's
// (BM_DetectBoxes, per-stage medians, 5 runs each): total 436 / 385 ms, refine 52 / 41, depth
// 46 / 35, projection 97 / 67; the detect command's detection 436 / 383 ms.

#include <cstddef>
#include <string>

namespace stevedore {

struct ScanHeapOptions {
  size_t reserve_bytes = size_t{1} << 30;  ///< heap grown by this much at once (virtual: RSS
                                           ///< grows only as it is written) and madvised
  size_t trim_threshold_bytes = size_t{1536} << 20;  ///< free top of heap kept up to this
  int max_arenas = 0;  ///< malloc arenas; 0 = glibc's default (8 per core); 1 = every thread
                       ///< allocates from the main, huge-page heap (the daemon: see above)
};

struct ScanHeapReport {
  bool configured = false;  ///< the mallopt calls took effect
  bool huge_pages = false;  ///< the reserved heap is marked MADV_HUGEPAGE
  size_t reserved_bytes = 0;
  std::string detail;  ///< one line for the log: what was done, or why not
};

/// Call first thing in main(), before threads start. Never fails the program: a kernel or
/// libc that refuses a step leaves the defaults for that step (see the report).
ScanHeapReport ConfigureScanHeap(const ScanHeapOptions& options = {});

}  // namespace stevedore
