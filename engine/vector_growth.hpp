#pragma once
// How the per-particle arrays grow: by a thirty-second, not by doubling.
#include <cstddef>

#include "engine/memory_usage.hpp"

namespace grainflow {

/// Room to reserve for n rows: a thirty-second spare covers a list build's few migrants and the
/// ghosts' drift between builds. std::vector's own growth doubles, and a rank whose particles
/// grew by 3 % then held twice their arrays (an eighth held 20 B a particle for nothing).
inline std::size_t with_spare(std::size_t rows) {
  return rows + rows / 32 + 16;
}

/// Resizes v to n rows (new ones set to value, their pages faulted in at once), growing its
/// storage to with_spare(n) when full.
template <class V>
void resize_with_spare(V& v, std::size_t n, const typename V::value_type& value) {
  if (n > v.capacity()) v.reserve(with_spare(n));
  if (n > v.size()) fault_in_at_once(v.data() + v.size(), (n - v.size()) * sizeof(v[0]));
  v.resize(n, value);
}

}  // namespace grainflow
