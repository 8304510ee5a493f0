#pragma once
// Whether this machine gives transparent huge pages, which the page-fault counts of the
// large-block tests assume.
#include <fstream>
#include <string>

namespace grainflow::testing {

/// True when transparent huge pages are off (or the kernel does not say), so that a block
/// faults in as 4 kB pages whatever the allocator does.
inline bool transparent_huge_pages_off() {
  std::ifstream thp("/sys/kernel/mm/transparent_hugepage/enabled");
  std::string modes;
  std::getline(thp, modes);
  return modes.empty() || modes.find("[never]") != std::string::npos;
}

}  // namespace grainflow::testing
