#pragma once
// Appending fields to a CSV row, the same way in every time series the engine writes.
#include <array>
#include <cstdint>
#include <cstdio>
#include <string>

namespace grainflow::csv {

/// Appends ",value" with nine significant digits: times, masses and plane positions survive
/// the round trip into the docs' plots.
inline void append(std::string& row, double value) {
  std::array<char, 32> text{};
  std::snprintf(text.data(), text.size(), ",%.9g", value);
  row += text.data();
}

/// Appends ",value" for a count.
inline void append(std::string& row, std::int64_t value) {
  row += ',';
  row += std::to_string(value);
}

}  // namespace grainflow::csv
