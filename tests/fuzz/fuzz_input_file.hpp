#pragma once
// The readers under fuzzing take paths: each input is written to one file of a directory private
// to the fuzzing process, so parallel fuzzers (-jobs) never share a file.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <string>

namespace grainflow::fuzz {

/// Writes `size` bytes to DIR/`name`, DIR being this process's own temporary directory, and
/// returns the path.
std::filesystem::path write_input(const std::string& name, const std::uint8_t* data,
                                  std::size_t size);

}  // namespace grainflow::fuzz
