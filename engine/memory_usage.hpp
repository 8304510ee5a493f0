#pragma once
// Resident memory of this process, for the memory line every run ends with.
#include <cstddef>

namespace grainflow {

/// Resident set size now, bytes (0 where the system does not say).
std::size_t resident_bytes();
/// Largest resident set size so far (the high-water mark), bytes.
std::size_t peak_resident_bytes();
/// Anonymous resident memory now (heap and private mappings: what the run allocates, not the
/// pages of shared libraries it happens to touch), bytes; 0 where the system does not say.
std::size_t anonymous_resident_bytes();
/// Records the anonymous resident memory now if it is the largest so far; called where the
/// engine's memory peaks (a neighbour-list build).
void sample_memory_peak();
/// Largest anonymous resident memory recorded, this moment included, bytes.
std::size_t peak_anonymous_bytes();

}  // namespace grainflow
