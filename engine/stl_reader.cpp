#include "engine/stl_reader.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <utility>

#include "engine/case_fields.hpp"
#include "engine/case_reader.hpp"
#include "engine/errors.hpp"

namespace grainflow {
namespace {

struct Token {
  std::string text;
  std::size_t line;
};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(),
                 [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  return s;
}

// Control characters other than whitespace never occur in text; every binary STL (a float
// array) holds some. Bytes >= 0x80 are allowed: a solid's name may be UTF-8.
bool is_text_byte(unsigned char ch) {
  return ch >= 0x20 ? ch != 0x7f
                    : ch == '\t' || ch == '\n' || ch == '\r' || ch == '\v' || ch == '\f';
}

/// The whitespace-separated words of an ASCII STL file, each with its line, read in order.
class StlTokens {
 public:
  StlTokens(std::string path, const std::string& content) : path_(std::move(path)) {
    std::size_t line = 1;
    std::size_t i = 0;
    while (i < content.size()) {
      const auto ch = static_cast<unsigned char>(content[i]);
      if (std::isspace(ch)) {
        if (ch == '\n') ++line;
        ++i;
        continue;
      }
      const std::size_t start = i;
      while (i < content.size() && !std::isspace(static_cast<unsigned char>(content[i]))) ++i;
      tokens_.push_back({content.substr(start, i - start), line});
    }
    last_line_ = line;
  }

  bool done() const { return next_ == tokens_.size(); }
  /// The next word, lowercased when `keyword`; fails at the end of the file.
  const Token& peek(const std::string& wanted) const {
    if (done()) fail(last_line_, "unexpected end of file, expected " + wanted);
    return tokens_[next_];
  }
  bool next_is(const std::string& keyword) const {
    return !done() && lower(tokens_[next_].text) == keyword;
  }
  const Token& next(const std::string& wanted) {
    const Token& t = peek(wanted);
    ++next_;
    return t;
  }
  /// Consumes `keyword` (any case) or fails naming what was found.
  void expect(const std::string& keyword) {
    const Token& t = next('"' + keyword + '"');
    if (lower(t.text) != keyword)
      fail(t.line, "expected \"" + keyword + "\", got \"" + t.text + "\"");
  }
  /// Skips the rest of the line of `t` (a solid's name).
  void skip_line_of(const Token& t) {
    while (!done() && tokens_[next_].line == t.line) ++next_;
  }
  double number(const std::string& what) {
    const Token& t = next("a number (" + what + ")");
    // from_chars takes no leading '+', which some exporters write.
    const std::string& s = t.text;
    const char* first = s.data() + (s.starts_with('+') ? 1 : 0);
    double x = 0;
    const auto [end, ec] = std::from_chars(first, s.data() + s.size(), x);
    if (ec != std::errc() || end != s.data() + s.size() || !std::isfinite(x))
      fail(t.line, "expected a finite number (" + what + "), got \"" + s + "\"");
    return x;
  }
  Vec3 point(const std::string& what) {
    Vec3 v;
    for (int a = 0; a < 3; ++a) v[a] = number(what + " " + "xyz"[a]);
    return v;
  }
  [[noreturn]] void fail(std::size_t line, const std::string& what) const {
    throw InputError(path_ + ":" + std::to_string(line) + ": " + what);
  }
  std::size_t last_line() const { return last_line_; }

 private:
  std::string path_;
  std::vector<Token> tokens_;
  std::size_t next_ = 0;
  std::size_t last_line_ = 1;
};

std::string read_file(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw InputError(path + ": cannot read the STL file: " +
                     (std::filesystem::exists(path, ec) ? "not a regular file" : "no such file"));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path + ": cannot open the STL file");
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// A binary STL is an 80-byte header, a little-endian uint32 facet count and 50 bytes a facet.
std::optional<std::uint32_t> binary_stl_facets(const std::string& content) {
  if (content.size() < 84) return std::nullopt;
  std::uint32_t n = 0;
  for (int b = 3; b >= 0; --b) n = n << 8 | static_cast<unsigned char>(content[80 + b]);
  if (content.size() != 84 + 50 * static_cast<std::uint64_t>(n)) return std::nullopt;
  return n;
}

void require_text(const std::string& path, const std::string& content) {
  const auto bad = std::find_if(content.begin(), content.end(), [](char ch) {
    return !is_text_byte(static_cast<unsigned char>(ch));
  });
  if (bad == content.end()) return;
  const std::size_t offset = static_cast<std::size_t>(bad - content.begin());
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(content.begin(), bad, '\n'));
  std::array<char, 8> hex{};
  std::snprintf(hex.data(), hex.size(), "0x%02x", static_cast<unsigned char>(*bad));
  std::string what = path + ":" + std::to_string(line) + ": not an ASCII STL file: byte " +
                     hex.data() + " at offset " + std::to_string(offset) + " is not text";
  if (const auto n = binary_stl_facets(content))
    what += " (it looks like a binary STL file of " + std::to_string(*n) +
            (*n == 1 ? " facet" : " facets") + ": export it as ASCII STL)";
  throw InputError(what);
}

// The three vertices of facet number `facet` (its "facet" keyword on line `line`, already
// read), scaled, through its "endfacet".
std::vector<Vec3> read_facet(StlTokens& in, std::size_t line, std::size_t facet, double scale) {
  const std::string which =
      "facet " + std::to_string(facet) + " (line " + std::to_string(line) + ")";
  in.expect("normal");
  in.point("facet normal");  // read to check it, then ignored: walls are two-sided
  in.expect("outer");
  in.expect("loop");
  std::vector<Vec3> vertices;
  while (in.next_is("vertex")) {
    const Token vertex = in.next("\"vertex\"");
    if (vertices.size() == 3)
      in.fail(vertex.line, which + " has more than 3 vertices; only triangles are STL facets");
    const Vec3 scaled = scale * in.point("vertex");
    // Each number is finite, but scaled it may not be: a wall at infinity is no wall.
    if (!scaled.allFinite())
      in.fail(vertex.line,
              "vertex times scale " + case_fields::num(scale) + " is beyond the range of a double");
    vertices.push_back(scaled);
  }
  if (vertices.size() != 3) {
    const Token& after = in.peek("\"vertex\" or \"endloop\"");
    in.fail(after.line, which + " has " + std::to_string(vertices.size()) +
                            " vertices, expected 3 (got \"" + after.text + "\")");
  }
  in.expect("endloop");
  in.expect("endfacet");
  return vertices;
}

}  // namespace

std::vector<WallConfig> read_ascii_stl(const std::string& path, const std::string& name_prefix,
                                       std::optional<double> remove_at_s, double scale,
                                       std::size_t* degenerate_facets) {
  if (!(scale > 0) || !std::isfinite(scale))
    throw InputError(path + ": STL scale must be a finite number > 0");
  const std::string content = read_file(path);
  require_text(path, content);
  StlTokens in(path, content);
  if (in.done()) in.fail(1, "not an ASCII STL file: it is empty, expected \"solid\"");
  if (!in.next_is("solid"))
    in.fail(in.peek("").line, "not an ASCII STL file: expected \"solid\" at the start, got \"" +
                                  in.peek("").text + "\"");

  std::vector<WallConfig> walls;
  std::size_t facet = 0;
  std::size_t degenerate = 0;
  while (!in.done()) {
    const Token solid = in.next("\"solid\"");
    if (lower(solid.text) != "solid")
      in.fail(solid.line, "expected \"solid\" or the end of the file, got \"" + solid.text + "\"");
    in.skip_line_of(solid);  // the solid's name
    while (true) {
      const Token t = in.next("\"facet\" or \"endsolid\"");
      const std::string word = lower(t.text);
      if (word == "endsolid") {
        in.skip_line_of(t);
        break;
      }
      if (word != "facet")
        in.fail(t.line, "expected \"facet\" or \"endsolid\", got \"" + t.text + "\"");
      std::vector<Vec3> vertices = read_facet(in, t.line, facet, scale);
      if (polygon_defect(vertices)) {
        ++degenerate;
      } else {
        walls.push_back(
            {name_prefix + "." + std::to_string(facet), std::move(vertices), remove_at_s});
      }
      ++facet;
    }
  }
  if (facet == 0) in.fail(in.last_line(), "no facets: an STL file needs at least one");
  if (walls.empty())
    in.fail(in.last_line(),
            "all " + std::to_string(facet) + " facets have zero area: no wall is left");
  if (degenerate_facets) *degenerate_facets = degenerate;
  return walls;
}

}  // namespace grainflow
