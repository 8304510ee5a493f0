#pragma once
// The case reader's vocabulary: a value of the file with its dotted key (Field), what a key must
// hold (Number, Integer, Text, Point, ...) and a table that refuses unknown keys (TableReader).
// Internal to the engine's case reader files; no public engine header includes it.
#include <toml.hpp>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "engine/errors.hpp"
#include "engine/vec3.hpp"

namespace grainflow::case_fields {
inline constexpr double kInf = std::numeric_limits<double>::infinity();
inline constexpr std::int64_t kMaxInt64 = std::numeric_limits<std::int64_t>::max();
inline constexpr std::array<const char*, 3> kAxisNames = {"x", "y", "z"};

// Shortest text that reads back as the same double, so messages echo what the user wrote.
inline std::string num(double x) {
  std::array<char, 32> buf{};
  const auto end = std::to_chars(buf.data(), buf.data() + buf.size(), x).ptr;
  return std::string(buf.data(), end);
}

// Four significant digits, for bounds the reader computed (nobody typed them).
inline std::string approx(double x) {
  std::array<char, 32> buf{};
  std::snprintf(buf.data(), buf.size(), "%.4g", x);
  return buf.data();
}

inline std::string type_name(const toml::value& v) {
  switch (v.type()) {
    case toml::value_t::boolean:
      return "a boolean";
    case toml::value_t::integer:
      return "an integer";
    case toml::value_t::floating:
      return "a float";
    case toml::value_t::string:
      return "a string";
    case toml::value_t::array:
      return "an array";
    case toml::value_t::table:
      return "a table";
    case toml::value_t::empty:
      return "nothing";
    default:
      return "a date/time";
  }
}

inline std::string join(const std::vector<std::string>& words, bool quoted) {
  std::string out;
  for (const std::string& w : words) {
    if (!out.empty()) out += ", ";
    out += quoted ? '"' + w + '"' : w;
  }
  return out;
}

/// One value of the file with its full dotted key, so that any check can say where it failed.
struct Field {
  const toml::value& value;
  std::string key;
  const std::string& file;
  bool has_line = true;  // false for the root table, which has no line of its own

  /// Throws InputError "FILE:LINE: KEY: what".
  [[noreturn]] void fail(const std::string& what) const {
    std::string where = file;
    if (has_line) where += ":" + std::to_string(value.location().line());
    throw InputError(where + ": " + (key.empty() ? "" : key + ": ") + what);
  }
  [[noreturn]] void expected(const std::string& want, const std::string& got) const {
    fail("expected " + want + ", got " + got);
  }
  Field element(std::size_t i) const {
    return Field{value.as_array().at(i), key + "[" + std::to_string(i) + "]", file};
  }
};

// ---- Value specifications: what a key must hold, how to say it, how to read it. ----

/// An interval of accepted numbers.
struct Range {
  double lo = -kInf;
  double hi = kInf;
  bool lo_open = false;
  bool hi_open = false;

  bool contains(double x) const {
    return (lo_open ? x > lo : x >= lo) && (hi_open ? x < hi : x <= hi);
  }
  std::string text() const {
    if (hi == kInf) return lo == -kInf ? "" : (lo_open ? " > " : " >= ") + num(lo);
    return std::string(" in ") + (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) +
           (hi_open ? ")" : "]");
  }
};
inline constexpr Range kAnyNumber{};
inline constexpr Range kPositive{0, kInf, true, false};
inline constexpr Range kNonNegative{0, kInf, false, false};

inline std::string with_unit(const std::string& text, const std::string& unit) {
  return unit.empty() ? text : text + " (" + unit + ")";
}

/// The integer `f` holds. toml11 saturates one beyond 64 bits without a word (it reads
/// 99999999999999999999 as 2^63 - 1), so a value at either end of the range is read again
/// from the file's text and refused, as `want`, if the text does not fit.
inline std::int64_t exact_integer(const Field& f, const std::string& want) {
  const std::int64_t i = f.value.as_integer();
  if (i != kMaxInt64 && i != std::numeric_limits<std::int64_t>::min()) return i;
  const toml::source_location where = f.value.location();
  const std::string& line = where.line_str();
  const std::size_t first = std::min<std::size_t>(where.column() - 1, line.size());
  std::string digits = line.substr(first, where.region());
  std::erase(digits, '_');
  const std::string token = digits;
  if (!digits.empty() && digits.front() == '+') digits.erase(0, 1);
  int base = 10;
  if (digits.size() > 2 && digits[0] == '0' &&
      (digits[1] == 'x' || digits[1] == 'o' || digits[1] == 'b')) {
    base = digits[1] == 'x' ? 16 : digits[1] == 'o' ? 8 : 2;
    digits.erase(0, 2);
  }
  std::int64_t exact = 0;
  const auto [end, error] =
      std::from_chars(digits.data(), digits.data() + digits.size(), exact, base);
  if (error == std::errc::result_out_of_range)
    f.expected(want, token + " (beyond the 64-bit integer range)");
  return i;
}

/// A finite float or integer (integers are accepted wherever floats are expected).
struct Number {
  Range range;
  std::string unit{};

  std::string expected() const { return with_unit("a number" + range.text(), unit); }
  double read(const Field& f) const { return read_as(f, expected()); }
  /// Reads as read() does; a refusal says `want`.
  double read_as(const Field& f, const std::string& want) const {
    if (!f.value.is_floating() && !f.value.is_integer()) f.expected(want, type_name(f.value));
    const double x =
        f.value.is_integer() ? static_cast<double>(exact_integer(f, want)) : f.value.as_floating();
    if (!std::isfinite(x) || !range.contains(x)) f.expected(want, num(x));
    return x;
  }
};

/// Steps a run may take: the engine counts them in 64 bits and turns every time of the case
/// into a step count, which this keeps exact and far from overflow.
inline constexpr double kMaxSteps = 1e12;

/// Simulated seconds, > 0 (>= 0 with `allow_zero`) and at most kMaxSteps steps of time.step.
struct Duration {
  double time_step_s;
  bool allow_zero = false;

  double max_s() const { return kMaxSteps * time_step_s; }
  std::string expected() const {
    return std::string("a number in ") + (allow_zero ? "[" : "(") + "0, " + approx(max_s()) +
           "] (s, at most " + num(kMaxSteps) + " steps of time.step = " + num(time_step_s) + " s)";
  }
  double read(const Field& f) const {
    return Number{{0, max_s(), !allow_zero, false}, ""}.read_as(f, expected());
  }
};

/// An integer in [lo, hi]; a float, even 3.0, is refused (counts and seeds are exact).
struct Integer {
  std::int64_t lo = 0;
  std::int64_t hi = kMaxInt64;

  std::string expected() const {
    if (hi == kMaxInt64) return "an integer >= " + std::to_string(lo);
    return "an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  }
  std::int64_t read(const Field& f) const {
    if (!f.value.is_integer()) f.expected(expected(), type_name(f.value));
    const std::int64_t i = exact_integer(f, expected());
    if (i < lo || i > hi) f.expected(expected(), std::to_string(i));
    return i;
  }
};

/// A non-empty string, optionally one of a fixed set of choices.
struct Text {
  std::vector<std::string> choices;

  std::string expected() const {
    return choices.empty() ? "a non-empty string" : "one of " + join(choices, true);
  }
  std::string read(const Field& f) const {
    if (!f.value.is_string()) f.expected(expected(), type_name(f.value));
    const std::string& s = f.value.as_string().str;
    const bool allowed = choices.empty()
                             ? !s.empty()
                             : std::find(choices.begin(), choices.end(), s) != choices.end();
    if (!allowed) f.expected(expected(), '"' + s + '"');
    return s;
  }
};

struct Boolean {
  std::string expected() const { return "true or false"; }
  bool read(const Field& f) const {
    if (!f.value.is_boolean()) f.expected(expected(), type_name(f.value));
    return f.value.as_boolean();
  }
};

/// Checks that `f` is an array, and of a length in [min_size, max_size].
inline void require_array(const Field& f, const std::string& want, std::size_t min_size,
                          std::size_t max_size) {
  if (!f.value.is_array()) f.expected(want, type_name(f.value));
  const std::size_t n = f.value.as_array().size();
  if (n < min_size || n > max_size) f.expected(want, "an array of " + std::to_string(n));
}

/// A 3-vector written as [x, y, z].
struct Point {
  Range range;
  std::string unit{};

  std::string expected() const { return with_unit("an array of 3 numbers [x, y, z]", unit); }
  Vec3 read(const Field& f) const {
    require_array(f, expected(), 3, 3);
    Vec3 v;
    for (std::size_t i = 0; i < 3; ++i) v[i] = Number{range, unit}.read(f.element(i));
    return v;
  }
};

/// At least three points [[x, y, z], ...]: the vertices of a polygon.
struct PointList {
  std::string unit{};

  std::string expected() const {
    return with_unit("an array of at least 3 points [[x, y, z], ...]", unit);
  }
  std::vector<Vec3> read(const Field& f) const {
    require_array(f, expected(), 3, std::numeric_limits<std::size_t>::max());
    std::vector<Vec3> points;
    for (std::size_t i = 0; i < f.value.as_array().size(); ++i)
      points.push_back(Point{kAnyNumber, unit}.read(f.element(i)));
    return points;
  }
};

/// Exactly 3 integers >= lo, one per axis, e.g. ranks along x, y, z. A wrong element is
/// reported against the whole key with its axis ("got 0 along y"): the axis says more than an
/// index would.
struct AxisCounts {
  std::int64_t lo = 1;
  const char* what = "";  ///< what is counted along each axis, e.g. "ranks"

  std::string expected() const {
    return "3 integers >= " + std::to_string(lo) + " (" + what + " along x, y, z)";
  }
  std::array<std::int64_t, 3> read(const Field& f) const {
    require_array(f, expected(), 3, 3);
    std::array<std::int64_t, 3> counts{};
    for (std::size_t a = 0; a < 3; ++a) {
      const toml::value& v = f.value.as_array().at(a);
      const std::string along = std::string(" along ") + kAxisNames[a];
      if (!v.is_integer()) f.expected(expected(), type_name(v) + along);
      counts[a] = exact_integer(Field{v, f.key, f.file}, expected());
      if (counts[a] < lo) f.expected(expected(), std::to_string(counts[a]) + along);
    }
    return counts;
  }
};

/// An array of distinct strings, each one of `choices`.
struct ChoiceList {
  std::vector<std::string> choices;

  std::string expected() const {
    return "an array of distinct strings among " + join(choices, true);
  }
  std::vector<std::string> read(const Field& f) const {
    require_array(f, expected(), 0, choices.size());
    std::vector<std::string> picked;
    for (std::size_t i = 0; i < f.value.as_array().size(); ++i) {
      const Field item = f.element(i);
      std::string s = Text{choices}.read(item);
      if (std::find(picked.begin(), picked.end(), s) != picked.end())
        item.fail('"' + s + "\" is listed twice");
      picked.push_back(std::move(s));
    }
    return picked;
  }
};

// ---- Tables. ----

/// Reads one table. It is told all the keys the table may hold and refuses any other on
/// construction, before anything is read, so a misspelt key is reported as unknown rather than
/// as a missing one.
class TableReader {
 public:
  TableReader(const Field& table, std::vector<std::string> allowed)
      : table_(table), allowed_(std::move(allowed)) {
    if (!table.value.is_table()) table.expected("a table", type_name(table.value));
    refuse_unknown_keys();
  }

  /// The value of a key that must be present.
  template <class Spec>
  auto get(const std::string& key, const Spec& spec) const {
    const toml::value* v = find(key);
    if (!v) missing(key, "key, expected " + spec.expected());
    return spec.read(field(*v, key));
  }

  /// The value of a key that may be absent.
  template <class Spec>
  auto get_optional(const std::string& key, const Spec& spec) const
      -> std::optional<decltype(spec.read(std::declval<Field>()))> {
    const toml::value* v = find(key);
    if (!v) return std::nullopt;
    return spec.read(field(*v, key));
  }

  /// A required sub-table.
  TableReader table(const std::string& key, std::vector<std::string> allowed) const {
    const toml::value* v = find(key);
    if (!v) missing(key, "table [" + path(key) + "]");
    return TableReader(field(*v, key), std::move(allowed));
  }

  /// A sub-table that may be absent.
  std::optional<TableReader> optional_table(const std::string& key,
                                            std::vector<std::string> allowed) const {
    const toml::value* v = find(key);
    if (!v) return std::nullopt;
    return TableReader(field(*v, key), std::move(allowed));
  }

  /// A key already read, to report a problem found by comparing it with others.
  Field field(const std::string& key) const { return field(*find(key), key); }
  const toml::value* find(const std::string& key) const {
    const auto& entries = table_.value.as_table();
    const auto it = entries.find(key);
    return it == entries.end() ? nullptr : &it->second;
  }

 private:
  std::string path(const std::string& key) const {
    return table_.key.empty() ? key : table_.key + "." + key;
  }
  Field field(const toml::value& v, const std::string& key) const {
    return Field{v, path(key), table_.file};
  }

  // Reported at the table's header line: the key has no line of its own.
  [[noreturn]] void missing(const std::string& key, const std::string& what) const {
    const std::string where =
        table_.key.empty() ? "" : "; the table " + table_.key + " begins on this line";
    Field{table_.value, path(key), table_.file, table_.has_line}.fail("missing required " + what +
                                                                      where);
  }

  // Reports the first unknown key in file order, so the message does not depend on hashing.
  void refuse_unknown_keys() const {
    const std::pair<const std::string, toml::value>* first = nullptr;
    for (const auto& entry : table_.value.as_table()) {
      const bool known = std::find(allowed_.begin(), allowed_.end(), entry.first) != allowed_.end();
      if (!known && (!first || entry.second.location().line() < first->second.location().line()))
        first = &entry;
    }
    if (!first) return;
    const bool is_table = first->second.is_table() ||
                          (first->second.is_array() && !first->second.as_array().empty() &&
                           first->second.as_array().front().is_table());
    const std::string scope = table_.key.empty() ? "at the top level" : "in " + table_.key;
    field(first->second, first->first)
        .fail(std::string(is_table ? "unknown table" : "unknown key") + " (allowed " + scope +
              ": " + join(allowed_, false) + ")");
  }

  Field table_;
  std::vector<std::string> allowed_;
};

// ---- Cross-key checks. ----

/// Requires lo < hi on every axis; the complaint goes to `hi_field`.
inline void require_ordered(const Vec3& lo, const Vec3& hi, const std::string& lo_key,
                            const Field& hi_field) {
  for (std::size_t a = 0; a < 3; ++a) {
    if (!(lo[a] < hi[a]))
      hi_field.fail("expected every component > the same component of " + lo_key + ", but " +
                    kAxisNames[a] + " is " + num(hi[a]) + " <= " + num(lo[a]));
  }
}

/// Requires lo <= p <= hi on every axis (`p` inside the domain).
inline void require_inside(const Vec3& p, const Vec3& lo, const Vec3& hi, const Field& f) {
  for (std::size_t a = 0; a < 3; ++a) {
    if (p[a] < lo[a] || p[a] > hi[a])
      f.fail("expected a point inside the domain, but " + std::string(kAxisNames[a]) + " = " +
             num(p[a]) + " is outside [" + num(lo[a]) + ", " + num(hi[a]) + "]");
  }
}

}  // namespace grainflow::case_fields
