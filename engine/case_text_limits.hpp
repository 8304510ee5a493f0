#pragma once
// Bounds on a case file's text, checked before the TOML parser sees it: the parser recurses
// once per nested array or inline table and a value's destructor once per nested table, so a
// deep enough file overflows the stack however the parse would have ended.
#include <cstddef>
#include <string>
#include <string_view>

namespace grainflow {

/// A case file is a few kilobytes (the largest shipped one is 11 kB); meshes and particles
/// live in their own files.
inline constexpr std::size_t kMaxCaseFileBytes = 1 << 20;
/// Arrays and inline tables inside one another; a polygon's vertices need 2.
inline constexpr int kMaxCaseNesting = 32;
/// Parts of one dotted key or table header (materials.particle.friction has 3).
inline constexpr int kMaxCaseKeyParts = 32;
/// Bytes of one string: names and paths (PATH_MAX is 4096 on Linux).
inline constexpr std::size_t kMaxCaseStringBytes = 4096;

/// Throws InputError "FILE:LINE: KEY: expected ..." when `text` (the content of the case file
/// `file`) is not well-formed UTF-8, nests arrays and inline tables deeper than kMaxCaseNesting,
/// has a key of more than kMaxCaseKeyParts parts, or a string longer than kMaxCaseStringBytes. KEY
/// is the dotted key of the entry in which it happens, as far as a scan without parsing can tell.
/// Text that is not valid TOML is left for the parser to report.
void check_case_text(std::string_view text, const std::string& file);

}  // namespace grainflow
