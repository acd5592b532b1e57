// ConfigureScanHeap (apps/common/scan_heap.hpp): after it, a scan-sized buffer comes from the
// reserved heap (not a fresh mmap that would fault again after every scan), and freeing it
// gives nothing back to the OS.
#include "apps/common/scan_heap.hpp"

#include <gtest/gtest.h>
#include <malloc.h>
#include <unistd.h>

#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>

namespace stevedore {
namespace {

TEST(ScanHeap, ScanSizedBuffersComeFromTheReservedHeapAndStayThere) {
  const ScanHeapReport report = ConfigureScanHeap();
  ASSERT_TRUE(report.configured) << report.detail;
  EXPECT_GE(report.reserved_bytes, size_t{1} << 30) << report.detail;
  const char* heap_end = static_cast<const char*>(sbrk(0));
  const size_t mapped_before = mallinfo2().hblkhd;

  // 64 MB: above glibc's default mmap threshold (128 KB .. 32 MB).
  const size_t size = size_t{64} << 20;
  char* volatile buffer = static_cast<char*>(std::malloc(size));
  ASSERT_NE(buffer, nullptr);
  std::memset(buffer, 1, size);
  EXPECT_EQ(mallinfo2().hblkhd, mapped_before) << "the buffer was mmapped";
  EXPECT_LE(buffer + size, heap_end) << "the heap grew: not inside the reserve";
  std::free(buffer);
  EXPECT_EQ(static_cast<const char*>(sbrk(0)), heap_end) << "the heap was trimmed";

  // The kernel honours MADV_HUGEPAGE unless THP is compiled out; "never" accepts it silently.
  if (std::filesystem::exists("/sys/kernel/mm/transparent_hugepage/enabled")) {
    EXPECT_TRUE(report.huge_pages) << report.detail;
  }
}

TEST(ScanHeap, WithoutAReserveOnlyTheMallocOptionsAreSet) {
  ScanHeapOptions options;
  options.reserve_bytes = 0;
  const ScanHeapReport report = ConfigureScanHeap(options);
  EXPECT_TRUE(report.configured);
  EXPECT_FALSE(report.huge_pages);
  EXPECT_EQ(report.detail, "heap not reserved");
}

}  // namespace
}  // namespace stevedore
