// The case file's text bounds, checked before parsing: nesting, key length, string size and
// file size are refused with FILE:LINE: KEY; ordinary TOML (brackets in strings and comments,
// multi-line strings, the shipped cases) passes.
#include "engine/case_text_limits.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "engine/case_reader.hpp"
#include "engine/errors.hpp"

namespace grainflow {
namespace {

std::string refusal(const std::string& text) {
  try {
    check_case_text(text, "t.toml");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

std::string nested(int depth) {
  return std::string(static_cast<std::size_t>(depth), '[') + "1" +
         std::string(static_cast<std::size_t>(depth), ']');
}

TEST(CaseTextLimits, AcceptsTheShippedCases) {
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(GRAINFLOW_SOURCE_DIR "/cases")) {
    if (entry.path().extension() != ".toml") continue;
    std::ifstream in(entry.path());
    std::stringstream text;
    text << in.rdbuf();
    EXPECT_EQ(refusal(text.str()), "") << entry.path();
    ++checked;
  }
  EXPECT_GT(checked, 0);
}

TEST(CaseTextLimits, AcceptsBracketsInStringsAndCommentsAndNestingAtTheBound) {
  const std::string text =
      "[a.b]  # [[[[\nname = \"[[[[{{{{\"\nc = '[[[['\nd = \"\"\"\n[[[[\n\"\"\"\""
      "\ne = '''[[[[''''\nf = " +
      nested(kMaxCaseNesting) + "\ng = {x = {y = [1, {z = 2}]}, w = {}}\n";
  EXPECT_EQ(refusal(text), "");
}

TEST(CaseTextLimits, RefusesNestingBeyondTheBoundNamingLineAndKey) {
  EXPECT_EQ(refusal("[physics]\n\ngravity = " + nested(kMaxCaseNesting + 1) + "\n"),
            "t.toml:3: physics.gravity: expected arrays and inline tables nested at most 32 "
            "deep, got deeper");
  EXPECT_NE(refusal("x = " + std::string(100000, '[')).find("t.toml:1: x: expected arrays"),
            std::string::npos);
  std::string tables;
  for (int i = 0; i < 100; ++i) tables += "{a = ";
  EXPECT_NE(refusal("y = " + tables + "1" + std::string(100, '}')).find("t.toml:1: y: expected"),
            std::string::npos);
}

TEST(CaseTextLimits, RefusesLongDottedKeysAndHeaders) {
  std::string key = "a";
  for (int i = 1; i < kMaxCaseKeyParts; ++i) key += ".a";
  EXPECT_EQ(refusal(key + " = 1\n[" + key + "]\n"), "");
  EXPECT_NE(refusal("\n" + key + ".a = 1\n").find("t.toml:2: "), std::string::npos);
  EXPECT_NE(refusal("[" + key + ".a]\n").find("expected a key of at most 32 dotted parts"),
            std::string::npos);
  EXPECT_NE(refusal("x = {" + key + ".a = 1}\n").find("dotted parts"), std::string::npos);
}

TEST(CaseTextLimits, RefusesLongStringsAtTheirFirstLine) {
  const std::string at_bound(kMaxCaseStringBytes, 'x');
  EXPECT_EQ(refusal("[case]\nname = \"" + at_bound + "\"\n"), "");
  EXPECT_EQ(refusal("[case]\nname = '''\n" + at_bound + "x'''\n"),
            "t.toml:2: case.name: expected a string of at most 4096 bytes, got 4098");
}

TEST(CaseTextLimits, AcceptsUtf8AndRefusesMalformedSequencesNamingTheLine) {
  // Two-, three- and four-byte characters (mu, an en dash, a musical G clef) pass.
  EXPECT_EQ(refusal("# \xce\xbc \xe2\x80\x93 \xf0\x9d\x84\x9e\nname = '''\xce\xbc'''\n"), "");
  const std::string expected =
      "t.toml:2: expected UTF-8 text (a TOML file is UTF-8), got the byte 0x";
  EXPECT_EQ(refusal("a = 1\nname = '''\xe5x'''\n"), expected + "e5 out of sequence");  // cut short
  EXPECT_EQ(refusal("a = 1\n# \x80\n"), expected + "80 out of sequence");  // a lone continuation
  EXPECT_EQ(refusal("a = 1\n# \xc0\xaf\n"), expected + "c0 out of sequence");      // overlong '/'
  EXPECT_EQ(refusal("a = 1\n# \xed\xa0\x80\n"), expected + "ed out of sequence");  // a surrogate
  EXPECT_EQ(refusal("a = 1\n# \xf4\x90\x80\x80\n"), expected + "f4 out of sequence");  // > U+10FFFF
  EXPECT_EQ(refusal("a = 1\n# \xe2\x80"), expected + "e2 out of sequence");            // at the end
}

TEST(CaseTextLimits, ReadCaseFileRefusesAFileBeyondTheBound) {
  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "grainflow_case_text_limits_big.toml";
  {
    std::ofstream out(path);
    out << "# " << std::string(kMaxCaseFileBytes, 'x') << "\n";
  }
  try {
    (void)read_case_file(path);
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("expected a case file of at most 1048576 bytes, got "),
              std::string::npos)
        << e.what();
  }
  std::filesystem::remove(path);
}

}  // namespace
}  // namespace grainflow
