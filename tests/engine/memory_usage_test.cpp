#include "engine/memory_usage.hpp"

#include <gtest/gtest.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <algorithm>
#include <cstdint>
#include <memory>
#include <numeric>
#include <vector>

#include "engine/large_page_allocator.hpp"
#include "support/huge_pages.hpp"

namespace grainflow {
namespace {

constexpr std::size_t kMiB = std::size_t{1} << 20;

// Touches every page of a Vector of `bytes`, and returns how much the
// anonymous resident memory grew while it was held and how much of that remained once freed.
template <class Vector>
std::pair<double, double> held_and_left_mib(std::size_t bytes) {
  const std::size_t before = anonymous_resident_bytes();
  std::size_t held = 0;
  {
    Vector v(bytes / sizeof(typename Vector::value_type), 1);
    held = anonymous_resident_bytes();
    EXPECT_EQ(v[v.size() / 2], 1);
  }
  const std::size_t after = anonymous_resident_bytes();
  return {(static_cast<double>(held) - static_cast<double>(before)) / kMiB,
          (static_cast<double>(after) - static_cast<double>(before)) / kMiB};
}

TEST(LargePageAllocator, HandsALargeBlockBackToTheSystemWhenFreed) {
  ASSERT_GT(anonymous_resident_bytes(), 0u) << "no /proc/self/statm: nothing to measure";
  const auto [held, left] =
      held_and_left_mib<std::vector<std::uint64_t, LargePageAllocator<std::uint64_t>>>(64 * kMiB);
  EXPECT_GT(held, 60.0) << "the block was not resident while held";
  EXPECT_LT(left, 4.0) << "the freed block stayed resident";
}

// Only the aligned 2 MB ranges of a mapping can be huge pages: a large block starts on one.
// Where the kernel gives huge pages on advice, touching 16 MB then takes a handful of faults,
// not 4096.
TEST(LargePageAllocator, ALargeBlockStartsOnAHugePageAndFaultsInAsHugePages) {
  LargePageAllocator<std::uint64_t> a;
  const std::size_t n = 16 * kMiB / 8 + 123;  // not a whole number of huge pages
  std::uint64_t* p = a.allocate(n);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % (2 * kMiB), 0u);
  rusage before{};
  getrusage(RUSAGE_SELF, &before);
  std::fill(p, p + n, 7);
  rusage after{};
  getrusage(RUSAGE_SELF, &after);
  EXPECT_EQ(p[n - 1], 7u);
  a.deallocate(p, n);
  if (testing::transparent_huge_pages_off()) GTEST_SKIP() << "transparent huge pages are off here";
  EXPECT_LT(after.ru_minflt - before.ru_minflt, 64) << "the block faulted in as 4 kB pages";
}

TEST(LargePageAllocator, SmallBlocksComeFromTheHeap) {
  LargePageAllocator<double> a;
  double* p = a.allocate(16);
  p[15] = 2.0;
  EXPECT_EQ(p[15], 2.0);
  a.deallocate(p, 16);
}

// With return_large_blocks_when_freed, an ordinary vector of a few MB freed in the middle of
// the heap goes back too (glibc's default would keep it once its mmap threshold had risen).
TEST(MemoryUsage, FreedBlocksOfAFewMegabytesDoNotStayResident) {
  return_large_blocks_when_freed();
  // Raise glibc's threshold as a run would, by freeing a block of this size first.
  { std::vector<std::uint64_t> warm(3 * kMiB / 8, 1); }
  std::vector<std::unique_ptr<std::vector<std::uint64_t>>> blocks;
  for (int k = 0; k < 8; ++k)
    blocks.push_back(std::make_unique<std::vector<std::uint64_t>>(3 * kMiB / 8, 1));
  const std::size_t held = anonymous_resident_bytes();
  for (int k = 0; k < 7; ++k) blocks[k].reset();  // the last stays: the heap's top is held
  const double freed_mib =
      (static_cast<double>(held) - static_cast<double>(anonymous_resident_bytes())) / kMiB;
  EXPECT_GT(freed_mib, 18.0) << "7 blocks of 3 MB freed, only " << freed_mib << " MB returned";
}

// How many of the whole 4 kB pages in [data, data + bytes) are resident (mincore(2)).
std::size_t resident_pages(const void* data, std::size_t bytes) {
  constexpr std::uintptr_t kPage = 4096;
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (begin + kPage - 1) & ~(kPage - 1);
  const std::uintptr_t last = (begin + bytes) & ~(kPage - 1);
  std::vector<unsigned char> in_core((last - first) / kPage);
  EXPECT_EQ(mincore(reinterpret_cast<void*>(first), last - first, in_core.data()), 0);
  return static_cast<std::size_t>(
      std::count_if(in_core.begin(), in_core.end(), [](unsigned char c) { return (c & 1) != 0; }));
}

long minor_faults() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_minflt;
}

// A fresh mapping faulted in at once is resident before it is written, and writing it then
// takes no fault.
TEST(MemoryUsage, AFreshBlockFaultedInAtOnceIsWrittenWithoutAFault) {
  constexpr std::size_t kBytes = 256 * 4096;
  void* block = mmap(nullptr, kBytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ASSERT_NE(block, MAP_FAILED);
  madvise(block, kBytes, MADV_NOHUGEPAGE);  // 4 kB pages, each a fault of its own
  EXPECT_EQ(resident_pages(block, kBytes), 0u);
  if (!fault_in_at_once(block, kBytes)) {
    munmap(block, kBytes);
    GTEST_SKIP() << "this kernel cannot fault a range in at once (MADV_POPULATE_WRITE)";
  }
  EXPECT_EQ(resident_pages(block, kBytes), 256u);
  const long before = minor_faults();
  std::fill_n(static_cast<char*>(block), kBytes, char{5});
  EXPECT_LT(minor_faults() - before, 4) << "the pages faulted in one by one all the same";
  munmap(block, kBytes);
}

TEST(MemoryUsage, FaultingInKeepsWhatABlockHolds) {
  std::vector<std::uint32_t> held(100000);
  std::iota(held.begin(), held.end(), 7u);
  fault_in_at_once(held.data(), held.size() * sizeof(std::uint32_t));
  for (std::size_t k = 0; k < held.size(); k += 997) EXPECT_EQ(held[k], k + 7);
  EXPECT_EQ(held.back(), held.size() + 6);
}

// Only the rows about to be written are faulted in: the spare a reserve leaves stays
// unresident, and so out of the memory peak.
TEST(MemoryUsage, ReservingFaultedInLeavesTheSpareUnresident) {
  return_large_blocks_when_freed();  // a block of its own, fresh, not one the heap held before
  std::vector<std::uint64_t> v;
  constexpr std::size_t kRowsAPage = 4096 / sizeof(std::uint64_t);
  const std::size_t rows = 128 * kRowsAPage, capacity = 4 * rows;
  reserve_faulted_in(v, capacity, rows);
  ASSERT_GE(v.capacity(), capacity);
  // Past the page the rows end in.
  const std::size_t spare = v.capacity() - rows - kRowsAPage;
  EXPECT_EQ(resident_pages(v.data() + rows + kRowsAPage, spare * sizeof(std::uint64_t)), 0u)
      << "the spare was faulted in";
  const std::size_t rows_resident = resident_pages(v.data(), rows * sizeof(std::uint64_t));
  if (rows_resident == 0) GTEST_SKIP() << "this kernel cannot fault a range in at once";
  EXPECT_GE(rows_resident, 127u);
}

}  // namespace
}  // namespace grainflow
