#include "engine/scratch_block.hpp"

#include <gtest/gtest.h>
#include <sys/resource.h>

#include <algorithm>
#include <cstdint>
#include <vector>

#include "support/huge_pages.hpp"

namespace grainflow {
namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;

bool inside(std::span<const std::byte> part, std::span<const std::byte> whole) {
  return part.data() >= whole.data() && part.data() + part.size() <= whole.data() + whole.size();
}

TEST(ScratchBlock, CarvesConsecutiveSpansOutOfTheLentStorageWhenTheyFit) {
  std::vector<std::byte> lent(1000);
  ScratchBlock block(lent);
  const auto [a, b, c] = block.carve<3>({100, 0, 900});
  EXPECT_EQ(a.size(), 100u);
  EXPECT_EQ(b.size(), 0u);
  EXPECT_EQ(c.size(), 900u);
  EXPECT_EQ(a.data(), lent.data());
  EXPECT_EQ(c.data(), a.data() + 100);
  EXPECT_TRUE(inside(c, lent));
  EXPECT_EQ(block.own_bytes(), 0u);
}

// Too large for what is lent: whole huge pages of its own, kept for a later carve that fits.
TEST(ScratchBlock, MakesWholeHugePagesOfItsOwnWhenTheLentStorageIsTooSmall) {
  std::vector<std::byte> lent(1000);
  ScratchBlock block(lent);
  const auto [a, b] = block.carve<2>({600, 600});
  EXPECT_FALSE(inside(a, lent));
  EXPECT_EQ(block.own_bytes(), kHugePage);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(a.data()) % kHugePage, 0u);
  EXPECT_EQ(b.data(), a.data() + 600);
  std::fill(b.begin(), b.end(), std::byte{7});
  const auto [c] = block.carve<1>({kHugePage});
  EXPECT_EQ(c.data(), a.data()) << "a carve that fits its own block made another";
  const auto [d] = block.carve<1>({kHugePage + 1});
  EXPECT_EQ(block.own_bytes(), 2 * kHugePage);
  std::fill(d.begin(), d.end(), std::byte{1});
  EXPECT_EQ(d.back(), std::byte{1});
  const auto [e] = block.carve<1>({10});
  EXPECT_TRUE(inside(e, lent)) << "a carve that fits the lent storage did not use it";
}

// Where the kernel gives huge pages on advice, a fresh 2 MB block faults in once, not 512 times.
TEST(ScratchBlock, ItsOwnBlockFaultsInAsAHugePage) {
  ScratchBlock block;
  const auto [a] = block.carve<1>({kHugePage - 4096});
  rusage before{};
  getrusage(RUSAGE_SELF, &before);
  std::fill(a.begin(), a.end(), std::byte{3});
  rusage after{};
  getrusage(RUSAGE_SELF, &after);
  EXPECT_EQ(a.front(), std::byte{3});
  if (testing::transparent_huge_pages_off()) GTEST_SKIP() << "transparent huge pages are off here";
  EXPECT_LT(after.ru_minflt - before.ru_minflt, 16) << "the block faulted in as 4 kB pages";
}

}  // namespace
}  // namespace grainflow
