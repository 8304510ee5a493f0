#pragma once
// An allocator for large, short-lived arrays: each block is its own mapping, backed by
// transparent huge pages where the kernel offers them.
#include <sys/mman.h>

#include <cstddef>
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

  LargePageAllocator() = default;
  template <class U>
  explicit LargePageAllocator(const LargePageAllocator<U>&) {}

  T* allocate(std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMappedFromBytes) return static_cast<T*>(::operator new(bytes));
    // The length is not rounded up to a huge page: the kernel backs the aligned 2 MB ranges
    // inside the mapping with huge pages, the ends with small ones, and nothing is wasted.
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (p == MAP_FAILED) throw std::bad_alloc();
    madvise(p, bytes, MADV_HUGEPAGE);  // advice only: ignored where unsupported
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes < kMappedFromBytes)
      ::operator delete(p);
    else
      munmap(p, bytes);
  }
  bool operator==(const LargePageAllocator&) const { return true; }
};

}  // namespace grainflow
