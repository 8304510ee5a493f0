#pragma once
// Resident memory of this process, for the memory line every run ends with.
#include <cstddef>

namespace grainflow {

/// Resident set size now, bytes (0 where the system does not say).
std::size_t resident_bytes();
/// Largest resident set size so far (the high-water mark), bytes.
std::size_t peak_resident_bytes();
/// Gives the pages of freed heap memory back to the system (glibc's malloc_trim; nothing
/// elsewhere). The list build frees and takes arrays of several sizes, and the holes they leave
/// would otherwise stay resident: the peak grew by a fifth over a 1000-step window.
void return_free_memory();

}  // namespace grainflow
