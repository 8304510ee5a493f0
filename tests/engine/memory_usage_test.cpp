#include "engine/memory_usage.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <cstdint>
#include <memory>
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

}  // namespace
}  // namespace grainflow
