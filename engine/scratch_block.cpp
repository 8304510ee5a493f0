#include "engine/scratch_block.hpp"

#include "engine/large_page_allocator.hpp"

namespace grainflow {

namespace {
using HugePages = LargePageAllocator<std::byte>;
constexpr std::size_t kHugePageBytes = HugePages::kHugePageBytes;
}  // namespace

ScratchBlock::~ScratchBlock() {
  release();
}

void ScratchBlock::release() {
  if (own_ != nullptr) HugePages().deallocate(own_, own_bytes_);
  own_ = nullptr;
  own_bytes_ = 0;
}

std::byte* ScratchBlock::room(std::size_t bytes) {
  if (bytes <= lent_.size()) return lent_.data();
  if (bytes <= own_bytes_) return own_;
  release();
  // Whole huge pages: a block that ends part way into one gets that part as 4 kB pages.
  own_bytes_ = (bytes + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
  own_ = HugePages().allocate(own_bytes_);
  return own_;
}

}  // namespace grainflow
