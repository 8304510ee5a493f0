#pragma once
// Transient bytes for one phase of a build: storage another part lends while it is idle, or
// else a block of whole huge pages, so that the bytes need no fresh 4 kB pages.
#include <array>
#include <cstddef>
#include <span>

namespace grainflow {

/// The message buffers of one ghost build. A fresh 4 kB page costs about 10 us on a
/// paravirtualised VM, and a ghost build's buffers (about 1 MB a rank at 100k spheres) took
/// 250 of them at every build; a whole huge page faults in once.
class ScratchBlock {
 public:
  /// `lent`: storage that holds nothing the caller needs until the block is gone (may be empty).
  explicit ScratchBlock(std::span<std::byte> lent = {}) : lent_(lent) {}
  ~ScratchBlock();
  ScratchBlock(const ScratchBlock&) = delete;
  ScratchBlock& operator=(const ScratchBlock&) = delete;

  /// Consecutive spans of the given sizes; what an earlier carve held is lost. The lent
  /// storage when they fit in it, else the block's own mapping, made larger when needed.
  template <std::size_t N>
  std::array<std::span<std::byte>, N> carve(const std::array<std::size_t, N>& bytes) {
    std::size_t total = 0;
    for (const std::size_t b : bytes) total += b;
    std::byte* at = room(total);
    std::array<std::span<std::byte>, N> parts;
    for (std::size_t k = 0; k < N; ++k) {
      parts[k] = {at, bytes[k]};
      at += bytes[k];
    }
    return parts;
  }
  /// Bytes of the block's own mapping (0 while the lent storage has been enough).
  std::size_t own_bytes() const { return own_bytes_; }

 private:
  std::byte* room(std::size_t bytes);
  void release();

  std::span<std::byte> lent_;
  std::byte* own_ = nullptr;
  std::size_t own_bytes_ = 0;
};

}  // namespace grainflow
