#include "engine/memory_usage.hpp"

#include <sys/mman.h>
#include <sys/resource.h>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <utility>

namespace grainflow {

namespace {
// /proc/self/statm: total, resident and shared (file-backed or shared-memory) sizes, in pages.
struct Statm {
  unsigned long total = 0, resident = 0, shared = 0;
};

Statm read_statm() {
  Statm s;
  if (std::FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%lu %lu %lu", &s.total, &s.resident, &s.shared) != 3) s = {};
    std::fclose(f);
  }
  return s;
}

std::size_t pages_to_bytes(unsigned long pages) {
  return static_cast<std::size_t>(pages) * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}

std::size_t anonymous_peak = 0;  // the process's own high-water mark, as ru_maxrss is
std::size_t recent_peak = 0;     // since the last take_recent_peak_anonymous_bytes()
}  // namespace

void return_large_blocks_when_freed() {
#if defined(__GLIBC__)
  // Setting the threshold also stops glibc from raising it (mallopt(3), M_MMAP_THRESHOLD).
  constexpr int kThresholdBytes = 256 * 1024;
  mallopt(M_MMAP_THRESHOLD, kThresholdBytes);
#endif
}

void release_free_heap_pages() {
#if defined(__GLIBC__)
  malloc_trim(0);
#endif
}

bool fault_in_at_once(void* data, std::size_t bytes) {
  // A block of a few pages, often resident already, is not worth a call into the kernel.
  constexpr std::size_t kFromBytes = 16 * 1024;
  constexpr std::uintptr_t kPage = 4096;
  if (bytes < kFromBytes) return false;
  // Only the pages wholly inside the range: the rest of a page it ends in may be another
  // block's, or spare rows meant to stay unresident.
  const auto begin = reinterpret_cast<std::uintptr_t>(data);
  const std::uintptr_t first = (begin + kPage - 1) & ~(kPage - 1);
  const std::uintptr_t last = (begin + bytes) & ~(kPage - 1);
#if defined(MADV_POPULATE_WRITE)
  return madvise(reinterpret_cast<void*>(first), last - first, MADV_POPULATE_WRITE) == 0;
#else
  (void)first, (void)last;
  return false;
#endif
}

std::size_t resident_bytes() {
  return pages_to_bytes(read_statm().resident);
}

std::size_t peak_resident_bytes() {
  rusage usage{};
  if (getrusage(RUSAGE_SELF, &usage) != 0) return 0;
  return static_cast<std::size_t>(usage.ru_maxrss) * 1024;  // Linux reports kilobytes
}

std::size_t anonymous_resident_bytes() {
  const Statm s = read_statm();
  return pages_to_bytes(s.resident - std::min(s.resident, s.shared));
}

void sample_memory_peak() {
  const std::size_t now = anonymous_resident_bytes();
  anonymous_peak = std::max(anonymous_peak, now);
  recent_peak = std::max(recent_peak, now);
}

std::size_t peak_anonymous_bytes() {
  sample_memory_peak();
  return anonymous_peak;
}

std::size_t take_recent_peak_anonymous_bytes() {
  sample_memory_peak();
  return std::exchange(recent_peak, 0);
}

}  // namespace grainflow
