// The generated hopper: every face a planar convex polygon, faces that meet share their edges
// exactly, the ceiling tiles the box top minus the orifice, the reference dimensions give the
// same surface as the peers' hopper.stl and plug.stl (sampled both ways), and the case file's
// `type = "hopper"` wall with its checks.
#include "engine/hopper_geometry.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <random>
#include <string>
#include <vector>

#include "engine/case_reader.hpp"
#include "engine/errors.hpp"
#include "engine/stl_reader.hpp"
#include "engine/walls.hpp"
#include "support/case_text.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

const fs::path kGeometry = fs::path(GRAINFLOW_SOURCE_DIR) / "cases/geometry";

/// The reference hopper of ../shared/peers/README.md ("Geometry").
HopperConfig reference_hopper(bool lid, bool gate) {
  HopperConfig h;
  h.name = "hopper";
  h.orifice_m = 0.04;
  h.orifice_z_m = 0.10;
  h.section_m = 0.10;
  h.funnel_angle_deg = 60;
  h.top_z_m = 0.33;
  h.lid = lid;
  h.box_min = Vec3(-0.075, -0.075, 0.0);
  h.box_max = Vec3(0.075, 0.075, 0.10);
  if (gate) {
    h.gate = true;
    h.gate_remove_at_s = 0.0;
  }
  return h;
}

const WallConfig& face(const std::vector<WallConfig>& walls, const std::string& name) {
  const auto it =
      std::find_if(walls.begin(), walls.end(), [&](const WallConfig& w) { return w.name == name; });
  if (it == walls.end()) throw std::runtime_error("no face " + name);
  return *it;
}

std::vector<std::string> names(const std::vector<WallConfig>& walls) {
  std::vector<std::string> out;
  for (const WallConfig& w : walls) out.push_back(w.name);
  return out;
}

// Vertices of `w` at height z (exactly), sorted for comparison as sets.
std::vector<Vec3> vertices_at(const WallConfig& w, double z) {
  std::vector<Vec3> out;
  for (const Vec3& v : w.vertices)
    if (v.z() == z) out.push_back(v);
  std::sort(out.begin(), out.end(), [](const Vec3& a, const Vec3& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  });
  return out;
}

double polygon_area(const std::vector<Vec3>& v) {
  Vec3 twice = Vec3::Zero();
  for (std::size_t k = 0; k < v.size(); ++k) twice += v[k].cross(v[(k + 1) % v.size()]);
  return 0.5 * twice.norm();
}

// Points uniformly distributed over a convex polygon: a fan triangle chosen by area, then a
// uniform point in it.
std::vector<Vec3> sample(const std::vector<Vec3>& v, int n, std::mt19937_64& rng) {
  std::vector<double> areas;
  for (std::size_t k = 1; k + 1 < v.size(); ++k)
    areas.push_back(0.5 * (v[k] - v[0]).cross(v[k + 1] - v[0]).norm());
  std::discrete_distribution<std::size_t> pick(areas.begin(), areas.end());
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Vec3> out;
  for (int i = 0; i < n; ++i) {
    const std::size_t k = pick(rng) + 1;
    double s = u(rng), t = u(rng);
    if (s + t > 1) s = 1 - s, t = 1 - t;
    out.push_back(v[0] + s * (v[k] - v[0]) + t * (v[k + 1] - v[0]));
  }
  return out;
}

double distance_to(const std::vector<PolygonWall>& surface, const Vec3& p) {
  double d = 1e300;
  for (const PolygonWall& w : surface) d = std::min(d, w.distance(p));
  return d;
}

/// The largest distance of points sampled on `from` (about `per_m2` per m^2, at least 20 a
/// face) to the surface `to`.
double farthest(const std::vector<WallConfig>& from, const std::vector<WallConfig>& to,
                std::mt19937_64& rng) {
  const std::vector<PolygonWall> surface = make_walls(to);
  double worst = 0;
  for (const WallConfig& w : from)
    for (const Vec3& p : sample(w.vertices, 200, rng))
      worst = std::max(worst, distance_to(surface, p));
  return worst;
}

TEST(HopperGeometry, EveryFaceIsAPlanarConvexPolygon) {
  for (const HopperConfig& h : {reference_hopper(true, true), reference_hopper(false, false)}) {
    const std::vector<WallConfig> walls = hopper_walls(h);
    EXPECT_EQ(walls.size(), h.lid ? 19u : 17u);
    for (const WallConfig& w : walls) EXPECT_FALSE(polygon_defect(w.vertices)) << w.name;
  }
  // Another shape: steep funnel, off-centre box, shallow angle.
  HopperConfig h = reference_hopper(true, true);
  h.funnel_angle_deg = 15;
  h.box_min = Vec3(-0.03, -0.2, -0.1);
  h.box_max = Vec3(0.5, 0.021, 0.10);
  for (const WallConfig& w : hopper_walls(h)) EXPECT_FALSE(polygon_defect(w.vertices)) << w.name;
}

TEST(HopperGeometry, FunnelMeetsTheSectionAndTheRimExactly) {
  const HopperConfig h = reference_hopper(true, true);
  const std::vector<WallConfig> walls = hopper_walls(h);
  const double zf = hopper_funnel_top_z(h);
  // The README's rounded height of the funnel's upper edge.
  EXPECT_NEAR(zf, 0.151962, 5e-7);
  for (const char* side : {"-x", "+x", "-y", "+y"}) {
    const WallConfig& funnel = face(walls, std::string("hopper.funnel.") + side);
    const WallConfig& section = face(walls, std::string("hopper.section.") + side);
    ASSERT_EQ(funnel.vertices.size(), 4u);
    const std::vector<Vec3> upper = vertices_at(funnel, zf);
    ASSERT_EQ(upper.size(), 2u) << side;
    EXPECT_EQ(upper, vertices_at(section, zf)) << side;
    // Lower edge: two corners of the orifice rim (+-a, +-a) at orifice_z, on this side.
    const std::vector<Vec3> lower = vertices_at(funnel, h.orifice_z_m);
    ASSERT_EQ(lower.size(), 2u) << side;
    for (const Vec3& v : lower) {
      EXPECT_EQ(std::abs(v.x()), 0.02) << side;
      EXPECT_EQ(std::abs(v.y()), 0.02) << side;
    }
    // Upper edge at the section's half-width, on this side.
    const int axis = side[1] == 'x' ? 0 : 1;
    const double sign = side[0] == '-' ? -1 : 1;
    for (const Vec3& v : upper) EXPECT_EQ(v[axis], sign * 0.05) << side;
    for (const Vec3& v : lower) EXPECT_EQ(v[axis], sign * 0.02) << side;
    // Inclined at funnel_angle from horizontal.
    const Vec3 n = PolygonWall(funnel.name, funnel.vertices, {}).normal();
    EXPECT_NEAR(std::acos(std::abs(n.z())) * 180 / std::numbers::pi, 60.0, 1e-9) << side;
    // The section is vertical and reaches the top.
    EXPECT_EQ(vertices_at(section, h.top_z_m).size(), 2u) << side;
  }
  // Neighbouring funnel faces share their slanted edges: every funnel vertex is in two faces.
  for (const char* side : {"-x", "+x", "-y", "+y"})
    for (const Vec3& v : face(walls, std::string("hopper.funnel.") + side).vertices) {
      int uses = 0;
      for (const char* other : {"-x", "+x", "-y", "+y"}) {
        const auto& vs = face(walls, std::string("hopper.funnel.") + other).vertices;
        uses += static_cast<int>(std::count(vs.begin(), vs.end(), v));
      }
      EXPECT_EQ(uses, 2);
    }
}

TEST(HopperGeometry, CeilingTilesTheBoxTopAroundTheOrifice) {
  HopperConfig h = reference_hopper(false, false);
  h.box_min = Vec3(-0.05, -0.09, 0.0);  // off-centre, so the four strips differ
  h.box_max = Vec3(0.07, 0.06, 0.10);
  const std::vector<WallConfig> walls = hopper_walls(h);
  std::vector<PolygonWall> ceiling;
  double area = 0;
  for (const char* side : {"-x", "+x", "-y", "+y"}) {
    const WallConfig& w = face(walls, std::string("hopper.ceiling.") + side);
    ceiling.emplace_back(w.name, w.vertices, std::nullopt);
    area += polygon_area(w.vertices);
    for (const Vec3& v : w.vertices) EXPECT_EQ(v.z(), 0.10);
  }
  EXPECT_NEAR(area, 0.12 * 0.15 - 0.04 * 0.04, 1e-15);
  // Random points of the box top: in the orifice, on no strip; elsewhere, inside exactly one.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> ux(-0.05, 0.07), uy(-0.09, 0.06);
  for (int i = 0; i < 20000; ++i) {
    const Vec3 p(ux(rng), uy(rng), 0.10);
    const bool in_orifice = std::abs(p.x()) < 0.02 && std::abs(p.y()) < 0.02;
    int containing = 0;
    for (const PolygonWall& w : ceiling) {
      const WallPoint q = w.closest_point(p);
      if (q.on_face_interior) ++containing;
      if (in_orifice) {
        EXPECT_GT(w.distance(p), 0.0);
      }
    }
    EXPECT_EQ(containing, in_orifice ? 0 : 1) << p.transpose();
  }
  // The rim lies on the ceiling (edges of the strips); the ceiling is 0.1 m up, so its
  // nearest-point arithmetic rounds at 1e-17 m.
  for (double s : {-0.02, -0.01, 0.0, 0.013, 0.02}) {
    for (const Vec3& p :
         {Vec3(s, 0.02, 0.1), Vec3(s, -0.02, 0.1), Vec3(0.02, s, 0.1), Vec3(-0.02, s, 0.1)}) {
      double d = 1;
      for (const PolygonWall& w : ceiling) d = std::min(d, w.distance(p));
      EXPECT_LT(d, 1e-15) << p.transpose();  // rounding of the nearest point on an edge
    }
  }
}

TEST(HopperGeometry, OpenBoxFacesAreLeftOut) {
  HopperConfig h = reference_hopper(false, true);
  h.open_box_faces = {"-x", "+z"};
  const std::vector<std::string> n = names(hopper_walls(h));
  const std::vector<std::string> expected = {
      "hopper.funnel.-x",  "hopper.funnel.+x",  "hopper.funnel.-y",  "hopper.funnel.+y",
      "hopper.section.-x", "hopper.section.+x", "hopper.section.-y", "hopper.section.+y",
      "hopper.box.+x",     "hopper.box.-y",     "hopper.box.+y",     "hopper.box.-z",
      "hopper.gate"};
  EXPECT_EQ(n, expected);
}

TEST(HopperGeometry, ReferenceDimensionsGiveThePeersStlSurface) {
  const std::vector<WallConfig> stl =
      read_ascii_stl((kGeometry / "reference_hopper.stl").string(), "stl", std::nullopt, 1.0);
  const std::vector<WallConfig> generated = hopper_walls(reference_hopper(true, false));
  std::mt19937_64 rng(42);
  // 1e-9 m: the STL's 10 significant digits put the funnel's upper edge 3e-11 m off.
  const double gen_to_stl = farthest(generated, stl, rng);
  const double stl_to_gen = farthest(stl, generated, rng);
  std::printf("  generated -> STL %.3e m, STL -> generated %.3e m\n", gen_to_stl, stl_to_gen);
  EXPECT_LT(gen_to_stl, 1e-9);
  EXPECT_LT(stl_to_gen, 1e-9);
  // Same total area: with both inclusions, no part is covered twice by one and once by the other.
  double a_stl = 0, a_gen = 0;
  for (const WallConfig& w : stl) a_stl += polygon_area(w.vertices);
  for (const WallConfig& w : generated) a_gen += polygon_area(w.vertices);
  EXPECT_NEAR(a_gen, a_stl, 1e-9);

  // Without the lid, exactly the STL's two lid facets (at z = 0.33) are off the surface.
  const std::vector<PolygonWall> open_top =
      make_walls(hopper_walls(reference_hopper(false, false)));
  int off = 0;
  for (const WallConfig& w : stl) {
    const bool lid = std::all_of(w.vertices.begin(), w.vertices.end(),
                                 [](const Vec3& v) { return v.z() == 0.33; });
    double worst = 0;
    for (const Vec3& p : sample(w.vertices, 50, rng))
      worst = std::max(worst, distance_to(open_top, p));
    if (worst > 1e-9) ++off;
    EXPECT_EQ(worst > 1e-9, lid) << w.name;
  }
  EXPECT_EQ(off, 2);
}

TEST(HopperGeometry, GateIsThePeersPlug) {
  const std::vector<WallConfig> plug =
      read_ascii_stl((kGeometry / "reference_plug.stl").string(), "plug", std::nullopt, 1.0);
  const std::vector<WallConfig> all = hopper_walls(reference_hopper(false, true));
  const std::vector<WallConfig> gate = {face(all, "hopper.gate")};
  EXPECT_EQ(gate[0].remove_at_s, 0.0);
  std::mt19937_64 rng(3);
  EXPECT_LT(farthest(gate, plug, rng), 1e-12);
  EXPECT_LT(farthest(plug, gate, rng), 1e-12);
  // Only the gate is removed.
  for (const WallConfig& w : all)
    if (w.name != "hopper.gate") {
      EXPECT_FALSE(w.remove_at_s) << w.name;
    }
}

// ---- The case file's `type = "hopper"` wall. ----

class HopperCaseTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("grainflow_hopper_case_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& walls) const {
    const fs::path p = dir_ / "h.toml";
    std::ofstream(p) << testing::reference_box_case_text("hopper")
                     << "[[walls]]\nname = \"hopper\"\ntype = \"hopper\"\n"
                     << walls;
    return p.string();
  }
  fs::path dir_;
};

// The reference hopper's keys, one a line (lines 47-55 of the file).
const std::string kReferenceKeys = R"(orifice = 0.04
orifice_z = 0.10
section = 0.10
funnel_angle = 60
top = 0.33
lid = true
box_min = [-0.075, -0.075, 0.0]
box_max = [0.075, 0.075, 0.10]
gate_remove_at = 0.0
)";

TEST_F(HopperCaseTest, ReadsTheReferenceHopper) {
  const CaseConfig c = read_case_file(write(kReferenceKeys));
  const std::vector<WallConfig> expected = hopper_walls(reference_hopper(true, true));
  ASSERT_EQ(names(c.walls), names(expected));
  for (std::size_t i = 0; i < expected.size(); ++i) {
    EXPECT_EQ(c.walls[i].vertices, expected[i].vertices) << expected[i].name;
    EXPECT_EQ(c.walls[i].remove_at_s, expected[i].remove_at_s) << expected[i].name;
  }
}

TEST_F(HopperCaseTest, RefusesBadDimensionsNamingTheKey) {
  const auto replaced = [](const std::string& from, const std::string& to) {
    std::string s = kReferenceKeys;
    s.replace(s.find(from), from.size(), to);
    return s;
  };
  const struct {
    std::string keys;
    std::string expected;
  } cases[] = {
      {replaced("orifice = 0.04", "orifice = 0.1"),
       "h.toml:47: walls[0].orifice: expected an orifice narrower than the section "
       "(walls[0].section = 0.1 m), got 0.1"},
      {replaced("orifice = 0.04", "orifice = -0.04"),
       "h.toml:47: walls[0].orifice: expected a number > 0 (m), got -0.04"},
      {replaced("funnel_angle = 60", "funnel_angle = 90"),
       "h.toml:50: walls[0].funnel_angle: expected a number in (0, 90) (degrees), got 90"},
      {replaced("funnel_angle = 60", "funnel_angle = 0"),
       "h.toml:50: walls[0].funnel_angle: expected a number in (0, 90) (degrees), got 0"},
      {replaced("top = 0.33", "top = 0.15"),
       "h.toml:51: walls[0].top: expected a top above the funnel's upper edge at z = 0.152 m"},
      {replaced("lid = true", "lid = 1"), "h.toml:52: walls[0].lid: expected true or false"},
      {replaced("box_max = [0.075, 0.075, 0.10]", "box_max = [0.075, 0.075, 0.09]"),
       "h.toml:54: walls[0].box_max: expected z = orifice_z = 0.1"},
      {replaced("box_max = [0.075, 0.075, 0.10]", "box_max = [0.075, 0.015, 0.10]"),
       "h.toml:54: walls[0].box_max: expected the orifice (y in [-0.02, 0.02]"},
      {replaced("box_max = [0.075, 0.075, 0.10]", "box_max = [-0.08, 0.075, 0.10]"),
       "h.toml:54: walls[0].box_max: expected every component > the same component of "
       "walls[0].box_min"},
      {replaced("gate_remove_at = 0.0", "gate_remove_at = -1"),
       "h.toml:55: walls[0].gate_remove_at: expected a number >= 0 (s), got -1"},
      {kReferenceKeys + "open_box_faces = [\"top\"]\n",
       "h.toml:56: walls[0].open_box_faces[0]: expected one of \"-x\""},
      {kReferenceKeys + "remove_at = 1.0\n",
       "h.toml:56: walls[0].remove_at: unknown key (allowed in walls[0]: name, type, orifice, "
       "orifice_z, section, funnel_angle, top, lid, box_min, box_max, gate, gate_remove_at, "
       "open_box_faces)"},
      {replaced("section = 0.10\n", ""), "walls[0].section: missing required key"},
  };
  for (const auto& k : cases) {
    try {
      read_case_file(write(k.keys));
      ADD_FAILURE() << k.expected << ": accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(k.expected), std::string::npos)
          << "got: " << e.what() << "\nexpected: " << k.expected;
    }
  }
}

}  // namespace
}  // namespace grainflow
