#include "engine/case_text_limits.hpp"

#include <vector>

#include "engine/errors.hpp"

namespace grainflow {
namespace {

// A scan of TOML's lexical structure, enough to know strings, comments, keys and the nesting
// of values; anything it cannot make sense of, the parser reports afterwards.
class TextScanner {
 public:
  TextScanner(std::string_view text, const std::string& file) : s_(text), file_(file) {}

  void run() {
    while (i_ < s_.size()) {
      const char ch = s_[i_];
      if (ch == '\n') {
        ++line_;
        ++i_;
        if (open_.empty()) start_key();
      } else if (ch == '#') {
        while (i_ < s_.size() && s_[i_] != '\n') ++i_;
      } else if (ch == '"' || ch == '\'') {
        read_string(ch);
      } else {
        if (key_position_)
          key_char(ch);
        else
          value_char(ch);
        ++i_;
      }
    }
  }

 private:
  [[noreturn]] void fail(int line, const std::string& what) const {
    const std::string key = key_.size() > 80 ? key_.substr(0, 80) + "..." : key_;
    throw InputError(file_ + ":" + std::to_string(line) + ": " + (key.empty() ? "" : key + ": ") +
                     what);
  }

  void start_key() {
    key_position_ = true;
    key_started_ = false;
    key_parts_ = 1;
    part_bytes_ = 0;
    if (open_.empty()) key_ = table_.empty() ? "" : table_ + ".";
  }

  // One character of a key or table header (outside quotes).
  void key_char(char ch) {
    if (ch == ' ' || ch == '\t' || ch == '\r') return;
    if (open_.empty() && !key_started_ && !in_header_ && ch == '[') {
      in_header_ = true;  // [table] or [[array of tables]]
      key_.clear();
      return;
    }
    if (in_header_ && ch == '[') return;
    if (in_header_ && ch == ']') {  // the rest of the line is a second ']' or a comment
      table_ = key_;
      in_header_ = false;
      key_position_ = false;
      return;
    }
    if (ch == '=' && !in_header_) {
      key_position_ = false;
      return;
    }
    if (ch == '}' && !open_.empty()) {  // an empty inline table
      open_.pop_back();
      key_position_ = false;
      return;
    }
    if (ch == '.') {
      if (++key_parts_ > kMaxCaseKeyParts)
        fail(line_, "expected a key of at most " + std::to_string(kMaxCaseKeyParts) +
                        " dotted parts (tables nest as deep as a key is long), got more");
      part_bytes_ = 0;
    } else if (++part_bytes_ > kMaxCaseStringBytes) {
      fail(line_, "expected a key of at most " + std::to_string(kMaxCaseStringBytes) + " bytes");
    }
    key_started_ = true;
    if (open_.empty() && key_.size() <= 80) key_ += ch;
  }

  // One character of a value (outside strings and comments).
  void value_char(char ch) {
    if (ch == '[' || ch == '{') {
      open_.push_back(ch);
      if (std::ssize(open_) > kMaxCaseNesting)
        fail(line_, "expected arrays and inline tables nested at most " +
                        std::to_string(kMaxCaseNesting) + " deep, got deeper");
      if (ch == '{') start_key();
    } else if ((ch == ']' || ch == '}') && !open_.empty()) {
      open_.pop_back();
    } else if (ch == ',' && !open_.empty() && open_.back() == '{') {
      start_key();
    }
  }

  // A basic ("...", """...""") or literal ('...', '''...''') string starting at i_; a quoted
  // key is a string too. Unterminated strings end the scan of the string where TOML would.
  void read_string(char quote) {
    const int start_line = line_;
    const bool multi = s_.substr(i_, 3) == std::string(3, quote);
    i_ += multi ? 3 : 1;
    std::size_t bytes = 0;
    while (i_ < s_.size()) {
      const char ch = s_[i_];
      if (!multi && ch == '\n') break;
      if (ch == '\n') ++line_;
      if (ch == '\\' && quote == '"' && i_ + 1 < s_.size()) {
        if (s_[i_ + 1] == '\n') ++line_;
        i_ += 2;
        bytes += 2;
        continue;
      }
      if (ch == quote && (!multi || s_.substr(i_, 3) == std::string(3, quote))) {
        i_ += multi ? 3 : 1;
        // Up to two quotes may end a multi-line string's content just before its delimiter.
        for (int extra = 0; multi && extra < 2 && i_ < s_.size() && s_[i_] == quote; ++extra)
          ++i_, ++bytes;
        break;
      }
      ++i_;
      ++bytes;
    }
    if (bytes > kMaxCaseStringBytes)
      fail(start_line, "expected a string of at most " + std::to_string(kMaxCaseStringBytes) +
                           " bytes, got " + std::to_string(bytes));
    if (!key_position_) return;
    part_bytes_ += bytes;
    key_started_ = true;
  }

  std::string_view s_;
  const std::string& file_;
  std::size_t i_ = 0;
  int line_ = 1;
  std::vector<char> open_;    // the arrays '[' and inline tables '{' the scan is inside
  bool key_position_ = true;  // reading a key: at a line's start, or after '{' or ','
  bool key_started_ = false;
  bool in_header_ = false;
  std::string table_;  // the last table header
  std::string key_;    // the dotted key of the current top-level entry, for messages
  int key_parts_ = 1;
  std::size_t part_bytes_ = 0;
};

// Bytes of the well-formed UTF-8 sequence at text[i] (RFC 3629: no overlong forms, no
// surrogates, nothing past U+10FFFF), or 0.
std::size_t utf8_sequence(std::string_view text, std::size_t i) {
  const auto byte = [&](std::size_t k) { return static_cast<unsigned char>(text[i + k]); };
  const unsigned char b = byte(0);
  if (b < 0x80) return 1;
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
  if (b >= 0xC2 && b <= 0xDF) {
    n = 2;
  } else if (b >= 0xE0 && b <= 0xEF) {
    n = 3;
    if (b == 0xE0) lo = 0xA0;
    if (b == 0xED) hi = 0x9F;
  } else if (b >= 0xF0 && b <= 0xF4) {
    n = 4;
    if (b == 0xF0) lo = 0x90;
    if (b == 0xF4) hi = 0x8F;
  } else {
    return 0;
  }
  if (i + n > text.size() || byte(1) < lo || byte(1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if ((byte(k) & 0xC0) != 0x80) return 0;
  return n;
}

// TOML is UTF-8, and toml11 3.7 reads past its buffer when it reports a bad sequence inside
// a multi-line literal string (found by the case-reader fuzzer): refused here first.
void check_utf8(std::string_view text, const std::string& file) {
  int line = 1;
  for (std::size_t i = 0; i < text.size();) {
    const std::size_t n = utf8_sequence(text, i);
    if (n == 0) {
      static constexpr char kHex[] = "0123456789abcdef";
      const auto b = static_cast<unsigned char>(text[i]);
      throw InputError(file + ":" + std::to_string(line) +
                       ": expected UTF-8 text (a TOML file is UTF-8), got the byte 0x" +
                       kHex[b >> 4] + kHex[b & 0xF] + " out of sequence");
    }
    if (text[i] == '\n') ++line;
    i += n;
  }
}

}  // namespace

void check_case_text(std::string_view text, const std::string& file) {
  check_utf8(text, file);
  TextScanner(text, file).run();
}

}  // namespace grainflow
