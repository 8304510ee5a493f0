// ASCII STL walls: the grammar in any case and whitespace, scaling, degenerate facets, every kind
// of bad file refused with its line, the reference hopper mesh against its stated dimensions,
// and the case file's `type = "stl"` wall (a path relative to the case file, scale, remove_at).
#include "engine/stl_reader.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <ostream>
#include <string>
#include <vector>

#include "engine/case_reader.hpp"
#include "engine/errors.hpp"
#include "support/case_text.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

const fs::path kReferenceHopper =
    fs::path(GRAINFLOW_SOURCE_DIR) / "cases/geometry/reference_hopper.stl";

class StlTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    dir_ = fs::temp_directory_path() / ("grainflow_stl_" + test + "_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string write(const std::string& name, const std::string& text) const {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << text;
    return p.string();
  }
  /// The message of the InputError reading `text` as STL throws (empty if none).
  std::string error_of(const std::string& text) const {
    const std::string path = write("bad.stl", text);
    try {
      read_ascii_stl(path, "w", std::nullopt, 1.0);
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  }

  fs::path dir_;
};

std::string facet(const std::string& a, const std::string& b, const std::string& c) {
  return "facet normal 0 0 1\n outer loop\n  vertex " + a + "\n  vertex " + b + "\n  vertex " + c +
         "\n endloop\nendfacet\n";
}

TEST_F(StlTest, ReadsKeywordsInAnyCaseAndAnyWhitespace) {
  const std::string path = write("mixed.stl",
                                 "SOLID Mixed Case name\r\n"
                                 "  Facet Normal 0 0 1\r\n"
                                 "\tOUTER\tLOOP\n"
                                 " vertex 0 0 0\n"
                                 "   VERTEX 1e-3   0 0\n"
                                 "vertex +0 2.5E-3 -0.0 EndLoop endfacet\n"
                                 "facet normal 0 0 0 outer loop vertex 0 0 1 vertex 1 0 1 "
                                 "vertex 0 1 1 endloop endfacet\n"
                                 "EndSolid Mixed Case name\n");
  const std::vector<WallConfig> walls = read_ascii_stl(path, "mesh", 0.25, 1.0);
  ASSERT_EQ(walls.size(), 2u);
  EXPECT_EQ(walls[0].name, "mesh.0");
  EXPECT_EQ(walls[1].name, "mesh.1");
  ASSERT_EQ(walls[0].vertices.size(), 3u);
  EXPECT_EQ(walls[0].vertices[0], Vec3(0, 0, 0));
  EXPECT_EQ(walls[0].vertices[1], Vec3(0.001, 0, 0));
  EXPECT_EQ(walls[0].vertices[2], Vec3(0, 0.0025, 0));
  EXPECT_EQ(walls[1].vertices[2], Vec3(0, 1, 1));
  EXPECT_EQ(walls[0].remove_at_s, 0.25);
  EXPECT_EQ(walls[1].remove_at_s, 0.25);
}

TEST_F(StlTest, ScaleMultipliesEveryCoordinate) {
  const std::string path =
      write("mm.stl", "solid mm\n" + facet("10 20 30", "40 20 30", "10 50 30") + "endsolid mm\n");
  const std::vector<WallConfig> walls = read_ascii_stl(path, "mm", std::nullopt, 0.001);
  ASSERT_EQ(walls.size(), 1u);
  EXPECT_EQ(walls[0].vertices[0], Vec3(10 * 0.001, 20 * 0.001, 30 * 0.001));
  EXPECT_EQ(walls[0].vertices[1], Vec3(40 * 0.001, 20 * 0.001, 30 * 0.001));
  EXPECT_EQ(walls[0].vertices[2], Vec3(10 * 0.001, 50 * 0.001, 30 * 0.001));
  EXPECT_FALSE(walls[0].remove_at_s);
}

// Every number of the file is finite, but 1e300 m scaled by 1e10 is not: refused with the line.
TEST_F(StlTest, RefusesAVertexThatTheScaleCarriesBeyondADouble) {
  const std::string path = write(
      "far.stl", "solid far\n" + facet("1e300 0 0", "1e300 1 0", "1e300 0 1") + "endsolid far\n");
  std::string message;
  try {
    read_ascii_stl(path, "far", std::nullopt, 1e10);
  } catch (const InputError& e) {
    message = e.what();
  }
  EXPECT_EQ(message, path + ":4: vertex times scale 1e+10 is beyond the range of a double");
}

TEST_F(StlTest, SkipsAndCountsZeroAreaFacetsKeepingFileIndices) {
  const std::string path =
      write("degenerate.stl", "solid d\n" + facet("0 0 0", "1 0 0", "0 1 0") +
                                  facet("0 0 0", "1 1 1", "2 2 2") +  // collinear
                                  facet("0 0 0", "0 0 0", "0 1 0") +  // coincident vertices
                                  facet("0 0 1", "1 0 1", "0 1 1") + "endsolid d\n");
  std::size_t skipped = 99;
  const std::vector<WallConfig> walls = read_ascii_stl(path, "d", std::nullopt, 1.0, &skipped);
  EXPECT_EQ(skipped, 2u);
  ASSERT_EQ(walls.size(), 2u);
  EXPECT_EQ(walls[0].name, "d.0");
  EXPECT_EQ(walls[1].name, "d.3");
}

TEST_F(StlTest, ReadsSeveralSolidsInOneFile) {
  const std::string path =
      write("two.stl", "solid a\n" + facet("0 0 0", "1 0 0", "0 1 0") + "endsolid a\nsolid b\n" +
                           facet("0 0 1", "1 0 1", "0 1 1") + "endsolid b\n");
  const std::vector<WallConfig> walls = read_ascii_stl(path, "s", std::nullopt, 1.0);
  ASSERT_EQ(walls.size(), 2u);
  EXPECT_EQ(walls[1].name, "s.1");
  EXPECT_EQ(walls[1].vertices[0].z(), 1.0);
}

TEST_F(StlTest, RefusesAMissingFile) {
  const std::string path = (dir_ / "nowhere.stl").string();
  try {
    read_ascii_stl(path, "w", std::nullopt, 1.0);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": cannot read the STL file: no such file");
  }
}

TEST_F(StlTest, RefusesABinaryStlEvenWhenItsHeaderSaysSolid) {
  // 80-byte header, uint32 count = 2 (little endian), 2 records of 12 floats + 2 bytes.
  std::string bin = "solid exported by a CAD program";
  bin.resize(80, ' ');
  bin += std::string("\x02\x00\x00\x00", 4);
  for (int f = 0; f < 2; ++f) {
    for (int k = 0; k < 12; ++k) {
      const float x = 0.5f * static_cast<float>(k);
      bin.append(reinterpret_cast<const char*>(&x), sizeof x);
    }
    bin += std::string("\x00\x00", 2);
  }
  ASSERT_EQ(bin.size(), 84u + 2 * 50);
  const std::string msg = error_of(bin);
  EXPECT_NE(msg.find("bad.stl:1: not an ASCII STL file: byte 0x"), std::string::npos) << msg;
  EXPECT_NE(msg.find("(it looks like a binary STL file of 2 facets: export it as ASCII STL)"),
            std::string::npos)
      << msg;
}

struct BadStl {
  const char* label;
  std::string text;
  std::string expected;  ///< substring of the message, after the file name
};

void PrintTo(const BadStl& b, std::ostream* os) {
  *os << b.label;
}

class BadStlTest : public StlTest, public ::testing::WithParamInterface<BadStl> {};

TEST_P(BadStlTest, IsRefusedWithItsLine) {
  const std::string msg = error_of(GetParam().text);
  ASSERT_FALSE(msg.empty()) << "accepted";
  const std::string prefix = (dir_ / "bad.stl").string() + ":";
  EXPECT_EQ(msg.rfind(prefix, 0), 0u) << msg;
  EXPECT_NE(msg.find(GetParam().expected), std::string::npos) << msg;
}

const std::string kGood = facet("0 0 0", "1 0 0", "0 1 0");

INSTANTIATE_TEST_SUITE_P(
    Cases, BadStlTest,
    ::testing::Values(
        BadStl{"empty", "", "1: not an ASCII STL file: it is empty"},
        BadStl{"no_solid", kGood,
               "1: not an ASCII STL file: expected \"solid\" at the start, got \"facet\""},
        BadStl{"bad_number", "solid x\n" + facet("0 0 0", "1 0 1.0.0", "0 1 0") + "endsolid\n",
               "5: expected a finite number (vertex z), got \"1.0.0\""},
        BadStl{"nan", "solid x\n" + facet("nan 0 0", "1 0 0", "0 1 0") + "endsolid\n",
               "4: expected a finite number (vertex x), got \"nan\""},
        BadStl{"bad_normal", "solid x\nfacet normal 0 zero 1\n",
               "2: expected a finite number (facet normal y), got \"zero\""},
        BadStl{"two_vertices",
               "solid x\n" + kGood +
                   "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
                   "endloop\nendfacet\nendsolid x\n",
               "13: facet 1 (line 9) has 2 vertices, expected 3 (got \"endloop\")"},
        BadStl{"four_vertices",
               "solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\n"
               "vertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\nendsolid x\n",
               "7: facet 0 (line 2) has more than 3 vertices"},
        BadStl{"no_facets", "solid nothing\nendsolid nothing\n", "3: no facets"},
        BadStl{"misspelt_keyword", "solid x\nfacet normal 0 0 1\nouter lop\n",
               "3: expected \"loop\", got \"lop\""},
        BadStl{"no_endsolid", "solid x\n" + kGood,
               "9: unexpected end of file, expected \"facet\" or \"endsolid\""},
        BadStl{"junk_after", "solid x\n" + kGood + "endsolid x\nfoo\n",
               "10: expected \"solid\" or the end of the file, got \"foo\""},
        BadStl{"control_byte", "solid x\n" + kGood + "end\x01solid x\n",
               "9: not an ASCII STL file: byte 0x01 at offset"}),
    [](const ::testing::TestParamInfo<BadStl>& info) { return std::string(info.param.label); });

TEST(ReferenceHopperStl, HasTheStatedDimensionsAndArea) {
  std::size_t skipped = 99;
  const std::vector<WallConfig> walls =
      read_ascii_stl(kReferenceHopper.string(), "hopper", std::nullopt, 1.0, &skipped);
  EXPECT_EQ(skipped, 0u);
  // gen_init.py: funnel 4 x 2, section 4 x 2, lid 2, box floor 2, box sides 4 x 2, ceiling 4 x 2.
  ASSERT_EQ(walls.size(), 36u);
  Vec3 lo = Vec3::Constant(1e9), hi = Vec3::Constant(-1e9);
  double area_m2 = 0;
  for (const WallConfig& w : walls) {
    EXPECT_FALSE(polygon_defect(w.vertices)) << w.name;
    for (const Vec3& v : w.vertices) {
      lo = lo.cwiseMin(v);
      hi = hi.cwiseMax(v);
    }
    area_m2 += 0.5 * (w.vertices[1] - w.vertices[0]).cross(w.vertices[2] - w.vertices[0]).norm();
  }
  EXPECT_EQ(lo, Vec3(-0.075, -0.075, 0.0));
  EXPECT_EQ(hi, Vec3(0.075, 0.075, 0.33));
  // Areas from the dimensions in ../shared/peers/README.md: funnel trapezoids of parallel sides
  // 0.04 and 0.10 and slant height 0.03 / cos 60 deg; section up from 0.1 + 0.03 tan 60 deg.
  const double z_funnel = 0.1 + 0.03 * std::sqrt(3.0);
  const double funnel = 4 * 0.5 * (0.04 + 0.10) * 0.06;
  const double section = 4 * 0.10 * (0.33 - z_funnel);
  const double lid = 0.10 * 0.10;
  const double box = 0.15 * 0.15 + 4 * 0.15 * 0.10 + (0.15 * 0.15 - 0.04 * 0.04);
  // 1e-9 m^2: the file's 10 significant digits move the funnel's upper edge by 3e-11 m.
  EXPECT_NEAR(area_m2, funnel + section + lid + box, 1e-9);
}

// ---- The case file's `type = "stl"` wall. ----

std::string case_text(const std::string& walls) {
  return testing::reference_box_case_text("stl") + walls;
}

TEST_F(StlTest, CaseWallReadsAFileRelativeToTheCaseFile) {
  write("meshes/tri.stl", "solid t\n" + facet("10 20 30", "40 20 30", "10 50 30") + "endsolid t\n");
  const std::string path = write("cases/c.toml", case_text(R"([[walls]]
name = "tri"
type = "stl"
file = "../meshes/tri.stl"
scale = 0.001
remove_at = 0.05
)"));
  // From another working directory: the path is resolved against the case file's directory.
  const fs::path cwd = fs::current_path();
  fs::current_path(fs::temp_directory_path());
  const CaseConfig c = read_case_file(path);
  fs::current_path(cwd);
  ASSERT_EQ(c.walls.size(), 1u);
  EXPECT_EQ(c.walls[0].name, "tri.0");
  EXPECT_EQ(c.walls[0].vertices[1], Vec3(40 * 0.001, 20 * 0.001, 30 * 0.001));
  EXPECT_EQ(c.walls[0].remove_at_s, 0.05);
}

TEST_F(StlTest, CaseWallErrorsNameTheKeyAndTheStlFile) {
  write("meshes/bin.stl", "solid\x01 binary");
  const struct {
    std::string wall;
    std::string expected;
  } cases[] = {
      {"file = \"missing.stl\"", "c.toml:47: walls[0].file: expected an ASCII STL file, but " +
                                     (dir_ / "missing.stl").string() +
                                     ": cannot read the STL file: no such file"},
      {"file = \"meshes/bin.stl\"", "c.toml:47: walls[0].file: expected an ASCII STL file, but " +
                                        (dir_ / "meshes/bin.stl").string() +
                                        ":1: not an ASCII STL file"},
      {"file = \"meshes/bin.stl\"\nscale = 0",
       "c.toml:48: walls[0].scale: expected a number > 0, got 0"},
      {"file = 3", "c.toml:47: walls[0].file: expected a non-empty string, got an integer"},
      {"file = \"x.stl\"\nvertices = []",
       "c.toml:48: walls[0].vertices: unknown key (allowed in walls[0]: name, type, file, scale, "
       "remove_at)"},
      {"scale = 2.0", "walls[0].file: missing required key"},
  };
  for (const auto& k : cases) {
    const std::string path =
        write("c.toml", case_text("[[walls]]\nname = \"m\"\ntype = \"stl\"\n" + k.wall + "\n"));
    try {
      read_case_file(path);
      ADD_FAILURE() << k.wall << ": accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(k.expected), std::string::npos)
          << k.wall << "\n  got: " << e.what() << "\n  expected: " << k.expected;
    }
  }
}

}  // namespace
}  // namespace grainflow
