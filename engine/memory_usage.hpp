#pragma once
// Resident memory of this process, for the memory line every run ends with.
#include <cstddef>

namespace grainflow {

/// Resident set size now, bytes (0 where the system does not say).
std::size_t resident_bytes();
/// Largest resident set size so far (the high-water mark), bytes.
std::size_t peak_resident_bytes();

}  // namespace grainflow
