#pragma once
// Resident memory of this process: how blocks come from the system and go back to it, and
// what the memory line every run ends with measures.
#include <algorithm>
#include <cstddef>
#include <vector>

namespace grainflow {

/// Makes the allocator give every large block (the particle arrays, the neighbour list, the
/// message buffers) its own mapping, returned to the system when freed. glibc's default raises
/// that threshold to the largest block freed so far, after which blocks of a few MB come from
/// the heap and, freed, stay resident (up to 110 B a particle on the 100k hopper). Call once,
/// before the particles are made.
void return_large_blocks_when_freed();
/// Gives the whole free pages inside the heap back to the system (glibc's malloc_trim). The
/// heap only shrinks from its top by itself; on 2 ranks the blocks that message traffic frees
/// between a build's long-lived arrays stay resident (about 30 B a particle on the 100k
/// hopper). Called once a list build, when the build's transient buffers are gone.
void release_free_heap_pages();
/// Faults in the whole 4 kB pages of [data, data + bytes) in one call into the kernel
/// (MADV_POPULATE_WRITE), for a block about to be written through. A fresh page otherwise
/// costs one fault of its own, about 8 us on a paravirtualised VM against 4 us this way.
/// Blocks under 16 kB are left alone. Returns whether the kernel faulted the pages in (false
/// where it lacks the advice, Linux before 5.14: the pages then fault in as they are written).
bool fault_in_at_once(void* data, std::size_t bytes);
/// Reserves room for `capacity` elements in v and faults in (fault_in_at_once) the first
/// `rows`, which are about to be written: the spare stays untouched, and not resident.
template <class V>
void reserve_faulted_in(V& v, std::size_t capacity, std::size_t rows) {
  v.reserve(capacity);
  fault_in_at_once(v.data(), std::min(rows, v.capacity()) * sizeof(typename V::value_type));
}
/// n copies of value in a vector whose storage is faulted in at once (a per-build scratch).
template <class T>
std::vector<T> faulted_in_vector(std::size_t n, const T& value = T{}) {
  std::vector<T> v;
  reserve_faulted_in(v, n, n);
  v.assign(n, value);
  return v;
}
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
/// Largest anonymous resident memory recorded since the last call (or the start), this moment
/// included, bytes. Ranks that call it at the same step can sum it into the run's peak at that
/// step, which a sum of each rank's own peak (reached at different steps) overstates.
std::size_t take_recent_peak_anonymous_bytes();

}  // namespace grainflow
