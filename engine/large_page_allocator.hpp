#pragma once
// An allocator for large, short-lived arrays: each block is its own mapping, backed by
// transparent huge pages where the kernel offers them.
#include <sys/mman.h>

#include <cstddef>
#include <cstdint>
#include <limits>
#include <new>

namespace grainflow {

/// For arrays of several MB that are freed and made again every few steps (the neighbour
/// pairs at each list build): the memory goes back to the system when freed, and the next
/// block faults in as a few 2 MB pages rather than thousands of 4 kB ones (each a trap into
/// the kernel). Small blocks go to the ordinary heap.
template <class T>
struct LargePageAllocator {
  using value_type = T;
  static constexpr std::size_t kMappedFromBytes = std::size_t{1} << 20;
  static constexpr std::uintptr_t kHugePageBytes = std::uintptr_t{1} << 21;

  LargePageAllocator() = default;
  template <class U>
  explicit LargePageAllocator(const LargePageAllocator<U>&) {}

  T* allocate(std::size_t n) {
    // As std::allocator: a count whose bytes do not fit (nor the 2 MB added below) is refused,
    // never wrapped into a small block.
    if (n > (std::numeric_limits<std::size_t>::max() - kHugePageBytes) / sizeof(T))
      throw std::bad_array_new_length();
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMappedFromBytes) return static_cast<T*>(::operator new(bytes));
    // Only the aligned 2 MB ranges of a mapping can be huge pages, and mmap aligns to 4 kB:
    // map 2 MB more and cut the ends off, so that every whole 2 MB of the block is one page.
    // (A 4 kB fault costs about 10 us on a paravirtualised VM: a list build's pairs at 20k
    // spheres took 340 of them.) The length is not rounded up: the tail past the last aligned
    // range gets small pages, and nothing is wasted.
    const std::size_t mapped = bytes + kHugePageBytes;
    void* p = mmap(nullptr, mapped, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    const auto begin = reinterpret_cast<std::uintptr_t>(p);
    const std::uintptr_t aligned = (begin + kHugePageBytes - 1) & ~(kHugePageBytes - 1);
    if (aligned > begin) munmap(p, aligned - begin);
    const std::uintptr_t tail = page_up(aligned + bytes);
    if (begin + mapped > tail) munmap(reinterpret_cast<void*>(tail), begin + mapped - tail);
    void* block = reinterpret_cast<void*>(aligned);
    madvise(block, bytes, MADV_HUGEPAGE);  // advice only: ignored where unsupported
    return static_cast<T*>(block);
  }
  void deallocate(T* p, std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMappedFromBytes)
      ::operator delete(p);
    else
      munmap(p, bytes);
  }
  bool operator==(const LargePageAllocator&) const { return true; }

 private:
  static std::uintptr_t page_up(std::uintptr_t address) {
    constexpr std::uintptr_t kPage = 4096;
    return (address + kPage - 1) & ~(kPage - 1);
  }
};

}  // namespace grainflow
