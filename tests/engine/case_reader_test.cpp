// Case-file reader: a good case parses to the right values; every kind of bad input is refused
// with one message naming the file, the line and the key.
#include "engine/case_reader.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <stdexcept>
#include <string>

#include "engine/errors.hpp"
#include "engine/material.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

// A valid case using every key (but decomposition.axis, which excludes grid); the materials
// differ so that a mix-up shows, and every decomposition key differs from its default.
const std::string kGoodCase = R"([case]
name = "unit"

[time]
step = 2.0e-5
end = 0.4
integrator = "velocity_verlet"

[domain]
min = [-0.05, -0.05, -0.001]
max = [0.05, 0.05, 0.30]

[physics]
gravity = [0.0, 0.0, -9.81]

[materials.particle]
youngs_modulus = 1.0e6
poisson_ratio = 0.3
density = 2500.0
restitution = 0.5
friction = 0.4

[materials.wall]
youngs_modulus = 2.0e6
poisson_ratio = 0.25
density = 7800.0
restitution = 0.6
friction = 0.3

[contacts]
tangential = "mindlin_rescale_force"

[contacts.particle_wall]
restitution = 0.9
friction = 0.25

[particles]
count = 3000
diameter_min = 1.95e-3
diameter_max = 2.35e-3
region_min = [-0.045, -0.045, 0.01]
region_max = [0.045, 0.045, 0.29]
lattice_spacing = 2.5e-3
jitter = 0.07e-3
initial_velocity = [0.0, 0.1, -0.5]
initial_angular_velocity = [10.0, 0.0, -20.0]
seed = 7
layers = 6

[output]
progress_interval = 0.05
diagnostics_interval = 0.01

[discharge]
plane_z = 0.1
orifice_side = 0.04
interval = 0.005
packing_fraction = 0.62

[decomposition]
mode = "static"
grid = [2, 3, 1]
threshold_percent = 25.5
check_interval_steps = 50
cost = "contacts"
reproducible = true

[[walls]]
name = "floor"
type = "polygon"
vertices = [[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]]
remove_at = 0.3

[[walls]]
name = "bin"
type = "box"
min = [-0.04, -0.03, 0.0]
max = [0.04, 0.03, 0.2]
open = ["+z"]
)";

/// `text` with the first occurrence of `from` replaced; throws if absent so a stale test fails.
std::string replaced(std::string text, const std::string& from, const std::string& to) {
  const std::size_t at = text.find(from);
  if (at == std::string::npos) throw std::logic_error("test case text lacks: " + from);
  return text.replace(at, from.size(), to);
}

/// 1-based line of the first occurrence of `needle`.
int line_of(const std::string& text, const std::string& needle) {
  const std::size_t at = text.find(needle);
  if (at == std::string::npos) throw std::logic_error("test case text lacks: " + needle);
  return 1 + static_cast<int>(std::count(text.begin(), text.begin() + at, '\n'));
}

/// The InputError message reading `path` produces, or a description of what happened instead.
std::string error_of(const fs::path& path) {
  try {
    read_case_file(path);
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not an InputError: ") + e.what();
  }
  return "no error";
}

class CaseReaderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string test = ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::replace(test.begin(), test.end(), '/', '_');
    dir_ = fs::temp_directory_path() /
           ("grainflow_case_reader_" + test + "_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  fs::path write(const std::string& text, const std::string& name = "case.toml") const {
    const fs::path path = dir_ / name;
    std::ofstream(path) << text;
    return path;
  }

  fs::path dir_;
};

TEST_F(CaseReaderTest, GoodCaseParsesToTheRightValues) {
  const fs::path path = write(kGoodCase);
  const CaseConfig c = read_case_file(path);
  EXPECT_EQ(c.source_path, path.string());
  EXPECT_EQ(c.name, "unit");
  EXPECT_DOUBLE_EQ(c.time_step_s, 2.0e-5);
  EXPECT_DOUBLE_EQ(c.end_time_s, 0.4);
  EXPECT_EQ(c.integrator, IntegratorKind::kVelocityVerlet);
  EXPECT_FALSE(c.allow_large_time_step);
  EXPECT_EQ(c.domain_min, Vec3(-0.05, -0.05, -0.001));
  EXPECT_EQ(c.domain_max, Vec3(0.05, 0.05, 0.30));
  EXPECT_EQ(c.gravity, Vec3(0, 0, -9.81));

  EXPECT_DOUBLE_EQ(c.particle_material.youngs_modulus_pa, 1.0e6);
  EXPECT_DOUBLE_EQ(c.particle_material.poisson_ratio, 0.3);
  EXPECT_DOUBLE_EQ(c.particle_material.density_kg_m3, 2500);
  EXPECT_DOUBLE_EQ(c.particle_material.restitution, 0.5);
  EXPECT_DOUBLE_EQ(c.particle_material.friction, 0.4);
  EXPECT_DOUBLE_EQ(c.wall_material.youngs_modulus_pa, 2.0e6);
  EXPECT_DOUBLE_EQ(c.wall_material.poisson_ratio, 0.25);
  EXPECT_DOUBLE_EQ(c.wall_material.density_kg_m3, 7800);
  EXPECT_DOUBLE_EQ(c.wall_material.restitution, 0.6);
  EXPECT_DOUBLE_EQ(c.wall_material.friction, 0.3);

  EXPECT_EQ(c.particles.count, 3000);
  EXPECT_DOUBLE_EQ(c.particles.diameter_min_m, 1.95e-3);
  EXPECT_DOUBLE_EQ(c.particles.diameter_max_m, 2.35e-3);
  EXPECT_EQ(c.particles.region_min, Vec3(-0.045, -0.045, 0.01));
  EXPECT_EQ(c.particles.region_max, Vec3(0.045, 0.045, 0.29));
  EXPECT_DOUBLE_EQ(c.particles.lattice_spacing_m, 2.5e-3);
  EXPECT_DOUBLE_EQ(c.particles.jitter_m, 0.07e-3);
  EXPECT_EQ(c.particles.initial_velocity, Vec3(0, 0.1, -0.5));
  EXPECT_EQ(c.particles.initial_angular_velocity, Vec3(10, 0, -20));
  EXPECT_EQ(c.particles.seed, 7u);
  EXPECT_EQ(c.contacts.tangential, TangentialModel::kMindlinRescaleForce);
  EXPECT_EQ(c.contacts.wall_restitution, 0.9);
  EXPECT_EQ(c.contacts.wall_friction, 0.25);
  EXPECT_EQ(c.particles.layers, 6);
  EXPECT_DOUBLE_EQ(c.output.progress_interval_s, 0.05);
  EXPECT_DOUBLE_EQ(c.output.diagnostics_interval_s, 0.01);

  EXPECT_EQ(c.decomposition.mode, DecompositionMode::kStatic);
  ASSERT_TRUE(c.decomposition.grid.has_value());
  EXPECT_EQ(*c.decomposition.grid, (std::array<int, 3>{2, 3, 1}));
  EXPECT_DOUBLE_EQ(c.decomposition.threshold_percent, 25.5);
  EXPECT_EQ(c.decomposition.check_interval_steps, 50);
  EXPECT_EQ(c.decomposition.cost, LoadCost::kContacts);
  EXPECT_TRUE(c.decomposition.reproducible);

  ASSERT_TRUE(c.discharge.has_value());
  EXPECT_DOUBLE_EQ(c.discharge->plane_z_m, 0.1);
  EXPECT_DOUBLE_EQ(c.discharge->orifice_size_m, 0.04);
  EXPECT_EQ(c.discharge->orifice_shape, OrificeShape::kSquare);
  EXPECT_DOUBLE_EQ(c.discharge->interval_s, 0.005);
  EXPECT_DOUBLE_EQ(c.discharge->packing_fraction, 0.62);

  ASSERT_EQ(c.walls.size(), 1u + 5u);  // the floor, and the bin's five closed faces
  EXPECT_EQ(c.walls[0].name, "floor");
  ASSERT_EQ(c.walls[0].vertices.size(), 4u);
  EXPECT_EQ(c.walls[0].vertices[2], Vec3(0.05, 0.05, 0.0));
  EXPECT_EQ(c.walls[0].remove_at_s, 0.3);
  EXPECT_FALSE(c.walls[1].remove_at_s.has_value());
}

TEST_F(CaseReaderTest, IntegersAreAcceptedWhereFloatsAreExpected) {
  std::string text = replaced(kGoodCase, "density = 2500.0", "density = 2500");
  text = replaced(text, "end = 0.4", "end = 1");
  text = replaced(text, "gravity = [0.0, 0.0, -9.81]", "gravity = [0, 0, -10]");
  const CaseConfig c = read_case_file(write(text));
  EXPECT_DOUBLE_EQ(c.particle_material.density_kg_m3, 2500);
  EXPECT_DOUBLE_EQ(c.end_time_s, 1);
  EXPECT_EQ(c.gravity, Vec3(0, 0, -10));
}

TEST_F(CaseReaderTest, OptionalKeysTakeTheirDefaults) {
  std::string text = replaced(kGoodCase, "initial_velocity = [0.0, 0.1, -0.5]\n", "");
  text = replaced(text, "remove_at = 0.3\n", "");
  text = replaced(text, "open = [\"+z\"]\n", "");
  text = replaced(text, "integrator = \"velocity_verlet\"", "integrator = \"gear5\"");
  text = replaced(text, "step = 2.0e-5", "step = 1.0e-5");  // within Gear's tighter bound
  const std::size_t contacts = text.find("[contacts]");
  text.erase(contacts, text.find("[particles]") - contacts);
  text = replaced(text, "initial_angular_velocity = [10.0, 0.0, -20.0]\n", "");
  const CaseConfig c = read_case_file(write(text));
  EXPECT_EQ(c.integrator, IntegratorKind::kGear5);
  EXPECT_EQ(c.particles.initial_velocity, Vec3::Zero());
  EXPECT_EQ(c.particles.initial_angular_velocity, Vec3::Zero());
  EXPECT_EQ(c.contacts.tangential, TangentialModel::kHistory);
  EXPECT_EQ(c.contacts.rolling, RollingModel::kNone);
  EXPECT_EQ(history_width(c.contacts), 1);
  EXPECT_FALSE(c.contacts.wall_restitution.has_value());
  EXPECT_FALSE(c.contacts.wall_friction.has_value());
  ASSERT_EQ(c.walls.size(), 1u + 6u);
  EXPECT_FALSE(c.walls[0].remove_at_s.has_value());
}

TEST_F(CaseReaderTest, ParticleWallPairIsTheTableOrTheMeanOfTheMaterials) {
  const CaseConfig c = read_case_file(write(kGoodCase));
  const PairMaterial wall = wall_pair(c);
  EXPECT_EQ(wall.restitution, 0.9);
  EXPECT_EQ(wall.friction, 0.25);
  EXPECT_EQ(wall.tangential, TangentialModel::kMindlinRescaleForce);
  const double log_e = std::log(0.9);
  EXPECT_DOUBLE_EQ(wall.beta,
                   log_e / std::sqrt(log_e * log_e + std::numbers::pi * std::numbers::pi));
  // 1/E* = (1 - nu_p^2)/E_p + (1 - nu_w^2)/E_w with the two materials of kGoodCase.
  EXPECT_DOUBLE_EQ(wall.effective_youngs_pa, 1.0 / ((1 - 0.09) / 1.0e6 + (1 - 0.0625) / 2.0e6));
  const PairMaterial particles = particle_pair(c);
  EXPECT_EQ(particles.restitution, 0.5);
  EXPECT_EQ(particles.friction, 0.4);
  EXPECT_EQ(particles.tangential, TangentialModel::kMindlinRescaleForce);

  // Without the table: the arithmetic mean of the two materials' e and mu, as documented.
  std::string text = kGoodCase;
  const std::size_t table = text.find("[contacts.particle_wall]");
  text.erase(table, text.find("[particles]") - table);
  const PairMaterial mean = wall_pair(read_case_file(write(text)));
  EXPECT_DOUBLE_EQ(mean.restitution, 0.55);
  EXPECT_DOUBLE_EQ(mean.friction, 0.35);
  // One key given, the other the mean.
  text = replaced(kGoodCase, "restitution = 0.9\n", "");
  const PairMaterial half = wall_pair(read_case_file(write(text)));
  EXPECT_DOUBLE_EQ(half.restitution, 0.55);
  EXPECT_EQ(half.friction, 0.25);
}

TEST_F(CaseReaderTest, RollingResistanceNeedsItsCoefficientAndOnlyWithTheModel) {
  std::string text =
      replaced(kGoodCase, "tangential = \"mindlin_rescale_force\"",
               "tangential = \"history\"\nrolling = \"epsd2\"\nrolling_friction = 0.12");
  CaseConfig c = read_case_file(write(text));
  EXPECT_EQ(c.contacts.rolling, RollingModel::kEpsd2);
  EXPECT_EQ(history_width(c.contacts), 2);
  EXPECT_EQ(particle_pair(c).rolling_friction, 0.12);
  EXPECT_EQ(wall_pair(c).rolling_friction, 0.12);  // the particle pair's, by default
  EXPECT_EQ(wall_pair(c).rolling, RollingModel::kEpsd2);
  c = read_case_file(
      write(replaced(text, "friction = 0.25", "friction = 0.25\nrolling_friction = 0.3")));
  EXPECT_EQ(wall_pair(c).rolling_friction, 0.3);
  EXPECT_EQ(particle_pair(c).rolling_friction, 0.12);

  const std::string missing = error_of(write(replaced(text, "rolling_friction = 0.12\n", "")));
  EXPECT_NE(missing.find("contacts.rolling_friction: missing required key"), std::string::npos)
      << missing;
  const std::string without_model = error_of(write(replaced(text, "rolling = \"epsd2\"\n", "")));
  EXPECT_NE(without_model.find("contacts.rolling_friction: needs contacts.rolling = \"epsd2\""),
            std::string::npos)
      << without_model;
  const std::string wall_without_model = error_of(
      write(replaced(kGoodCase, "friction = 0.25", "friction = 0.25\nrolling_friction = 0.3")));
  EXPECT_NE(wall_without_model.find("contacts.particle_wall.rolling_friction: needs"),
            std::string::npos)
      << wall_without_model;
  const std::string unknown = error_of(write(replaced(text, "\"epsd2\"", "\"sds\"")));
  EXPECT_NE(unknown.find("contacts.rolling"), std::string::npos) << unknown;
  // grainflow check's lines name the model and mu_r of each pair.
  const std::string described = describe_pairs(read_case_file(write(text)));
  EXPECT_NE(described.find("rolling = epsd2, mu_r = 0.12"), std::string::npos) << described;
  EXPECT_NE(describe_pairs(read_case_file(write(kGoodCase))).find("rolling = none"),
            std::string::npos);
}

/// kGoodCase without its [decomposition] table, with `table` in its place.
std::string with_decomposition(const std::string& table) {
  const std::size_t begin = kGoodCase.find("[decomposition]");
  const std::size_t end = kGoodCase.find("[[walls]]");
  return kGoodCase.substr(0, begin) + table + kGoodCase.substr(end);
}

TEST_F(CaseReaderTest, DecompositionDefaultsWhenTheTableIsAbsent) {
  std::string text = with_decomposition("");
  text = replaced(text, "diagnostics_interval = 0.01\n", "");
  const CaseConfig c = read_case_file(write(text));
  // The defaults docs/case_file.md promises.
  EXPECT_EQ(c.decomposition.mode, DecompositionMode::kDynamic);
  EXPECT_EQ(c.decomposition.slab_axis, 2);
  EXPECT_FALSE(c.decomposition.grid.has_value());
  EXPECT_DOUBLE_EQ(c.decomposition.threshold_percent, 10);
  EXPECT_EQ(c.decomposition.check_interval_steps, 100);
  EXPECT_EQ(c.decomposition.cost, LoadCost::kTime);
  EXPECT_FALSE(c.decomposition.reproducible);
  EXPECT_DOUBLE_EQ(c.output.diagnostics_interval_s, 0.05);  // = progress_interval
}

TEST_F(CaseReaderTest, EmptyDecompositionTableTakesTheDefaults) {
  const CaseConfig c = read_case_file(write(with_decomposition("[decomposition]\n\n")));
  EXPECT_EQ(c.decomposition.mode, DecompositionMode::kDynamic);
  EXPECT_EQ(c.decomposition.slab_axis, 2);
  EXPECT_FALSE(c.decomposition.grid.has_value());
  EXPECT_EQ(c.decomposition.cost, LoadCost::kTime);
  EXPECT_FALSE(c.decomposition.reproducible);
}

TEST_F(CaseReaderTest, SlabAxisIsRead) {
  const struct {
    const char* name;
    int axis;
  } axes[] = {{"x", 0}, {"y", 1}, {"z", 2}};
  for (const auto& a : axes) {
    SCOPED_TRACE(a.name);
    const CaseConfig c = read_case_file(
        write(with_decomposition(std::string("[decomposition]\nmode = \"dynamic\"\naxis = \"") +
                                 a.name + "\"\ncost = \"time\"\nreproducible = false\n\n")));
    EXPECT_EQ(c.decomposition.slab_axis, a.axis);
    EXPECT_FALSE(c.decomposition.grid.has_value());
    EXPECT_EQ(c.decomposition.mode, DecompositionMode::kDynamic);
    EXPECT_EQ(c.decomposition.cost, LoadCost::kTime);
  }
}

// The domain is 0.1 x 0.1 x 0.301 m and a box at least one contact cell wide, 1.0005 * 2.35 mm
// = 2.351175 mm: 0.1 / 2.351175e-3 = 42.5 and 0.301 / 2.351175e-3 = 128.02, so 42 and 128 boxes
// fit. 128 along z is within 0.02 cells of the bound: a cell of 1.001 diameters would refuse it.
TEST_F(CaseReaderTest, GridOfAsManyBoxesAsCellsFitIsAccepted) {
  const CaseConfig c =
      read_case_file(write(replaced(kGoodCase, "grid = [2, 3, 1]", "grid = [42, 1, 128]")));
  EXPECT_EQ(*c.decomposition.grid, (std::array<int, 3>{42, 1, 128}));
}

TEST_F(CaseReaderTest, GridOfOneBoxMoreThanFitsIsRefusedAlongEachAxis) {
  const struct {
    const char* grid;
    const char* says;
  } cases[] = {
      {"[43, 1, 1]", "expected at most 42 boxes along x, got 43: the domain is 0.1 m"},
      {"[1, 43, 1]", "expected at most 42 boxes along y, got 43: the domain is 0.1 m"},
      {"[1, 1, 129]", "expected at most 128 boxes along z, got 129: the domain is 0.301 m"}};
  for (const auto& bad : cases) {
    SCOPED_TRACE(bad.grid);
    const std::string text =
        replaced(kGoodCase, "grid = [2, 3, 1]", std::string("grid = ") + bad.grid);
    const fs::path path = write(text);
    const std::string message = error_of(path);
    EXPECT_EQ(message.rfind(path.string() + ":" + std::to_string(line_of(text, "grid =")) +
                                ": decomposition.grid: " + bad.says,
                            0),
              0u)
        << message;
    EXPECT_NE(message.find("1.0005 * particles.diameter_max = 0.002351 m"), std::string::npos)
        << message;
  }
}

TEST_F(CaseReaderTest, DecompositionMustBeATable) {
  const std::string text = "decomposition = 4\n" + with_decomposition("");
  const fs::path path = write(text);
  EXPECT_EQ(error_of(path), path.string() + ":1: decomposition: expected a table, got an integer");
}

/// kGoodCase without its [discharge] table, with `table` in its place.
std::string with_discharge(const std::string& table) {
  const std::size_t begin = kGoodCase.find("[discharge]");
  const std::size_t end = kGoodCase.find("[decomposition]");
  return kGoodCase.substr(0, begin) + table + kGoodCase.substr(end);
}

TEST_F(CaseReaderTest, NoDischargeTableMeansNoMeasurement) {
  EXPECT_FALSE(read_case_file(write(with_discharge(""))).discharge.has_value());
}

TEST_F(CaseReaderTest, DischargeOptionalKeysTakeTheirDefaults) {
  const std::string table = "[discharge]\nplane_z = 0.1\norifice_side = 0.04\n\n";
  const CaseConfig c = read_case_file(write(with_discharge(table)));
  ASSERT_TRUE(c.discharge.has_value());
  EXPECT_DOUBLE_EQ(c.discharge->interval_s, 0.01);  // = output.diagnostics_interval
  EXPECT_DOUBLE_EQ(c.discharge->packing_fraction, 0.6);
  // Without diagnostics_interval, both fall back to the progress cadence.
  const CaseConfig p =
      read_case_file(write(replaced(with_discharge(table), "diagnostics_interval = 0.01\n", "")));
  EXPECT_DOUBLE_EQ(p.discharge->interval_s, 0.05);
}

TEST_F(CaseReaderTest, NoWallsIsAValidCase) {
  const std::string text = kGoodCase.substr(0, kGoodCase.find("[[walls]]"));
  EXPECT_TRUE(read_case_file(write(text)).walls.empty());
}

TEST_F(CaseReaderTest, BoxExpandsIntoItsClosedFacesWithOutwardNormals) {
  std::string text =
      replaced(kGoodCase, "open = [\"+z\"]", "open = [\"+z\", \"-y\"]\nremove_at = 1.5");
  const CaseConfig c = read_case_file(write(text));
  ASSERT_EQ(c.walls.size(), 1u + 4u);
  const Vec3 lo(-0.04, -0.03, 0.0);
  const Vec3 hi(0.04, 0.03, 0.2);
  const Vec3 centre = 0.5 * (lo + hi);
  const struct {
    const char* name;
    int axis;
    double at;
  } faces[] = {
      {"bin.-x", 0, lo.x()}, {"bin.+x", 0, hi.x()}, {"bin.+y", 1, hi.y()}, {"bin.-z", 2, lo.z()}};
  for (std::size_t f = 0; f < 4; ++f) {
    const WallConfig& w = c.walls[1 + f];
    SCOPED_TRACE(faces[f].name);
    EXPECT_EQ(w.name, faces[f].name);
    EXPECT_EQ(w.remove_at_s, 1.5);
    ASSERT_EQ(w.vertices.size(), 4u);
    Vec3 face_centre = Vec3::Zero();
    for (const Vec3& v : w.vertices) {
      EXPECT_EQ(v[faces[f].axis], faces[f].at);  // on the face's plane
      for (int a = 0; a < 3; ++a) {
        EXPECT_GE(v[a], lo[a]);
        EXPECT_LE(v[a], hi[a]);
      }
      face_centre += v / 4;
    }
    // It spans the whole face: its area is the box's cross-section.
    const Vec3 area = 0.5 * ((w.vertices[2] - w.vertices[0]).cross(w.vertices[3] - w.vertices[1]));
    const Vec3 extent = hi - lo;
    EXPECT_NEAR(area.norm(), extent.prod() / extent[faces[f].axis], 1e-15);
    EXPECT_GT(area.dot(face_centre - centre), 0) << "normal points into the box";
    EXPECT_FALSE(polygon_defect(w.vertices).has_value());
  }
}

TEST_F(CaseReaderTest, WallsMustBeAnArrayOfTables) {
  const std::string text =
      kGoodCase.substr(0, kGoodCase.find("[[walls]]")) + "[walls]\nname = \"floor\"\n";
  const fs::path path = write(text);
  EXPECT_EQ(error_of(path), path.string() + ":" + std::to_string(line_of(text, "[walls]")) +
                                ": walls: expected an array of tables [[walls]], got a table");
}

TEST_F(CaseReaderTest, Gear5HasATighterTimeStepBound) {
  // 2e-5 s = 0.075 T_R is fine for Verlet but not for Gear5 (docs/theory.md).
  const std::string text =
      replaced(kGoodCase, "integrator = \"velocity_verlet\"", "integrator = \"gear5\"");
  const std::string message = error_of(write(text));
  EXPECT_NE(message.find("time.step: expected a step <= 1.067e-05 s = 0.04 * T_R for gear5"),
            std::string::npos)
      << message;
}

TEST_F(CaseReaderTest, TimeStepAboveTheRayleighBoundIsRefusedWithTheBound) {
  const fs::path path = write(replaced(kGoodCase, "step = 2.0e-5", "step = 1.0e-4"));
  const std::string message = error_of(path);
  MaterialConfig particle{1.0e6, 0.3, 2500, 0.5, 0.4};
  const double rayleigh = rayleigh_time_s(1.95e-3 / 2, particle);
  char bound[32];
  char rayleigh_text[32];
  std::snprintf(bound, sizeof bound, "%.4g",
                max_time_step_rayleigh_fraction(IntegratorKind::kVelocityVerlet) * rayleigh);
  std::snprintf(rayleigh_text, sizeof rayleigh_text, "%.4g", rayleigh);
  EXPECT_NE(message.find(path.string() + ":" + std::to_string(line_of(kGoodCase, "step =")) +
                         ": time.step: "),
            std::string::npos)
      << message;
  EXPECT_NE(message.find(std::string("<= ") + bound + " s"), std::string::npos) << message;
  EXPECT_NE(message.find(std::string("T_R = ") + rayleigh_text), std::string::npos) << message;
  EXPECT_NE(message.find("0.2 * T_R for velocity_verlet"), std::string::npos) << message;
  EXPECT_NE(message.find("allow_large_step = true"), std::string::npos) << message;
}

TEST_F(CaseReaderTest, TimeStepAboveTheBoundIsAcceptedWhenAllowed) {
  std::string text = replaced(kGoodCase, "step = 2.0e-5", "step = 1.0e-4");
  text = replaced(text, "[domain]", "allow_large_step = true\n\n[domain]");
  const CaseConfig c = read_case_file(write(text));
  EXPECT_TRUE(c.allow_large_time_step);
  EXPECT_DOUBLE_EQ(c.time_step_s, 1.0e-4);
}

TEST_F(CaseReaderTest, MissingTopLevelTableIsNamed) {
  const std::string text = replaced(kGoodCase, "[physics]\ngravity = [0.0, 0.0, -9.81]\n", "");
  const fs::path path = write(text, "no_physics.toml");
  const std::string message = error_of(path);
  EXPECT_NE(message.find(path.string() + ": physics: missing required table [physics]"),
            std::string::npos)
      << message;
}

TEST_F(CaseReaderTest, SyntaxErrorNamesFileAndLine) {
  const std::string text = replaced(kGoodCase, "friction = 0.4", "friction = ");
  const fs::path path = write(text, "broken.toml");
  const std::string message = error_of(path);
  const std::string where = path.string() + ":" + std::to_string(line_of(text, "friction = \n"));
  EXPECT_NE(message.find(where + ": TOML syntax error: "), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
}

TEST_F(CaseReaderTest, DuplicateKeyIsASyntaxError) {
  const std::string text = replaced(kGoodCase, "layers = 6", "layers = 6\nlayers = 7");
  const fs::path path = write(text);
  const std::string message = error_of(path);
  EXPECT_NE(message.find(path.string() + ":" + std::to_string(line_of(text, "layers = 7"))),
            std::string::npos)
      << message;
}

TEST_F(CaseReaderTest, MissingFileIsAnInputError) {
  const fs::path path = dir_ / "absent.toml";
  EXPECT_EQ(error_of(path), path.string() + ": cannot read the case file: no such file");
}

/// One defect written into the good case, and what the message must say about it.
struct BadInput {
  const char* label;
  const char* from;     // text of the good case to replace...
  const char* to;       // ...with this
  const char* key;      // full dotted key the message must name
  const char* line_at;  // text (after replacement) on the line the message must give
  const char* says;     // further substring of the message
};

void PrintTo(const BadInput& b, std::ostream* os) {
  *os << b.label;
}

class BadCaseTest : public CaseReaderTest, public ::testing::WithParamInterface<BadInput> {};

TEST_P(BadCaseTest, IsRefusedNamingFileLineAndKey) {
  const BadInput& bad = GetParam();
  const std::string text = replaced(kGoodCase, bad.from, bad.to);
  const fs::path path = write(text, std::string(bad.label) + ".toml");
  const std::string message = error_of(path);
  const std::string where =
      path.string() + ":" + std::to_string(line_of(text, bad.line_at)) + ": " + bad.key + ": ";
  EXPECT_EQ(message.rfind(where, 0), 0u) << "message: " << message << "\nexpected start: " << where;
  EXPECT_NE(message.find(bad.says), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
}

const BadInput kBadInputs[] = {
    // Keys and types.
    {"missing_key", "density = 2500.0\n", "", "materials.particle.density", "[materials.particle]",
     "missing required key, expected a number > 0 (kg/m^3)"},
    {"missing_table",
     "[materials.wall]\nyoungs_modulus = 2.0e6\npoisson_ratio = 0.25\ndensity = 7800.0\n"
     "restitution = 0.6\nfriction = 0.3\n",
     "", "materials.wall", "[materials.particle]",
     "missing required table [materials.wall]; the table materials begins on this line"},
    {"misspelt_table", "[materials.wall]", "[materials.walls]", "materials.walls",
     "[materials.walls]", "unknown table (allowed in materials: particle, wall)"},
    {"missing_wall_key", "name = \"floor\"\n", "", "walls[0].name", "[[walls]]",
     "missing required key"},
    {"wrong_type", "count = 3000", "count = \"many\"", "particles.count",
     "count =", "expected an integer in [1, 2147483647], got a string"},
    {"float_for_integer", "seed = 7", "seed = 7.0", "particles.seed",
     "seed =", "expected an integer >= 0, got a float"},
    {"bool_for_number", "friction = 0.4", "friction = true", "materials.particle.friction",
     "friction = true", "got a boolean"},
    {"unknown_key", "layers = 6", "layers = 6\ncolour = \"red\"", "particles.colour", "colour",
     "unknown key (allowed in particles: count, diameter_min"},
    {"unknown_table", "[output]", "[outputs]\nevery = 1\n\n[output]", "outputs", "[outputs]",
     "unknown table (allowed at the top level: case, time"},
    {"unknown_nested_table", "[materials.wall]",
     "[materials.glass]\nfriction = 1\n\n[materials.wall]", "materials.glass", "[materials.glass]",
     "unknown table"},
    {"key_of_the_other_wall_type", "remove_at = 0.3", "remove_at = 0.3\nopen = [\"+z\"]",
     "walls[0].open", "open = [\"+z\"]\n\n",
     "unknown key (allowed in walls[0]: name, type, vertices"},
    {"short_vector", "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, -9.81]", "physics.gravity",
     "gravity", "expected an array of 3 numbers [x, y, z] (m/s^2), got an array of 2"},
    {"vector_element_type", "gravity = [0.0, 0.0, -9.81]", "gravity = [0.0, \"down\", -9.81]",
     "physics.gravity[1]", "gravity", "expected a number (m/s^2), got a string"},
    {"empty_name", "name = \"unit\"", "name = \"\"", "case.name", "name = \"\"",
     "expected a non-empty string"},
    {"allow_large_step_not_bool", "integrator", "allow_large_step = 1\nintegrator",
     "time.allow_large_step", "allow_large_step", "expected true or false, got an integer"},
    // Time.
    {"negative_step", "step = 2.0e-5", "step = -2.0e-5", "time.step",
     "step =", "expected a number > 0 (s), got -2e-05"},
    {"infinite_end", "end = 0.4", "end = inf", "time.end", "end =", "got inf"},
    {"step_beyond_end", "end = 0.4", "end = 1e-5", "time.step", "step =", "<= time.end"},
    {"bad_integrator", "\"velocity_verlet\"", "\"rk4\"", "time.integrator", "integrator",
     "expected one of \"gear5\", \"velocity_verlet\", got \"rk4\""},
    // Domain.
    {"domain_inverted", "max = [0.05, 0.05, 0.30]", "max = [0.05, -0.06, 0.30]", "domain.max",
     "max = [0.05, -0.06", "but y is -0.06 <= -0.05"},
    // Materials.
    {"zero_youngs_modulus", "youngs_modulus = 2.0e6", "youngs_modulus = 0",
     "materials.wall.youngs_modulus", "youngs_modulus = 0", "expected a number > 0 (Pa), got 0"},
    {"poisson_ratio_half", "poisson_ratio = 0.3", "poisson_ratio = 0.5",
     "materials.particle.poisson_ratio", "poisson_ratio = 0.5", "in [0, 0.5), got 0.5"},
    {"poisson_ratio_negative", "poisson_ratio = 0.25", "poisson_ratio = -0.1",
     "materials.wall.poisson_ratio", "poisson_ratio = -0.1", "in [0, 0.5), got -0.1"},
    {"zero_density", "density = 2500.0", "density = 0.0", "materials.particle.density",
     "density = 0.0", "> 0 (kg/m^3)"},
    {"zero_restitution", "restitution = 0.5", "restitution = 0", "materials.particle.restitution",
     "restitution = 0", "in (0, 1], got 0"},
    {"restitution_above_one", "restitution = 0.6", "restitution = 1.1",
     "materials.wall.restitution", "restitution = 1.1", "in (0, 1], got 1.1"},
    {"negative_friction", "friction = 0.3", "friction = -0.3", "materials.wall.friction",
     "friction = -0.3", ">= 0, got -0.3"},
    // Particles.
    {"zero_count", "count = 3000", "count = 0", "particles.count",
     "count =", "in [1, 2147483647], got 0"},
    {"negative_diameter", "diameter_min = 1.95e-3", "diameter_min = -1.95e-3",
     "particles.diameter_min", "diameter_min", "expected a number > 0 (m), got -0.00195"},
    {"diameters_swapped", "diameter_max = 2.35e-3", "diameter_max = 1.5e-3",
     "particles.diameter_max", "diameter_max", ">= particles.diameter_min = 0.00195, got 0.0015"},
    {"region_inverted", "region_max = [0.045, 0.045, 0.29]", "region_max = [0.045, 0.045, 0.005]",
     "particles.region_max", "region_max", "but z is 0.005 <= 0.01"},
    {"region_outside_domain", "region_max = [0.045, 0.045, 0.29]",
     "region_max = [0.045, 0.045, 0.31]", "particles.region_max", "region_max",
     "inside the domain, but z = 0.31 is outside [-0.001, 0.3]"},
    {"lattice_too_tight", "lattice_spacing = 2.5e-3", "lattice_spacing = 2.45e-3",
     "particles.lattice_spacing", "lattice_spacing",
     "> particles.diameter_max + 2 * particles.jitter = 0.00249 m, got 0.00245"},
    {"negative_jitter", "jitter = 0.07e-3", "jitter = -0.07e-3", "particles.jitter", "jitter",
     ">= 0 (m)"},
    {"zero_layers", "layers = 6", "layers = 0", "particles.layers", "layers", "got 0"},
    {"negative_seed", "seed = 7", "seed = -7", "particles.seed", "seed", ">= 0, got -7"},
    // Output.
    {"zero_progress_interval", "progress_interval = 0.05", "progress_interval = 0",
     "output.progress_interval", "progress_interval", "in (0, 2e+07] (s, at most 1e+12 steps"},
    {"negative_diagnostics_interval", "diagnostics_interval = 0.01", "diagnostics_interval = -0.01",
     "output.diagnostics_interval", "diagnostics_interval",
     "expected a number in (0, 2e+07] (s, at most 1e+12 steps of time.step = 2e-05 s), got -0.01"},
    // Discharge.
    {"discharge_missing_plane", "plane_z = 0.1\n", "", "discharge.plane_z", "[discharge]",
     "missing required key, expected a number in (-0.001, 0.3) (m); the table discharge begins "
     "on this line"},
    {"discharge_missing_orifice", "orifice_side = 0.04\n", "", "discharge.orifice_side",
     "[discharge]", "missing required key, expected a number > 0 (m)"},
    {"discharge_plane_at_domain_top", "plane_z = 0.1", "plane_z = 0.30", "discharge.plane_z",
     "plane_z", "expected a number in (-0.001, 0.3) (m), got 0.3"},
    {"discharge_plane_below_domain", "plane_z = 0.1", "plane_z = -0.01", "discharge.plane_z",
     "plane_z", "got -0.01"},
    {"discharge_negative_orifice", "orifice_side = 0.04", "orifice_side = -0.04",
     "discharge.orifice_side", "orifice_side", "expected a number > 0 (m), got -0.04"},
    {"discharge_zero_orifice", "orifice_side = 0.04", "orifice_side = 0", "discharge.orifice_side",
     "orifice_side", "expected a number > 0 (m), got 0"},
    {"discharge_negative_interval", "interval = 0.005", "interval = -0.005", "discharge.interval",
     "interval = -0.005",
     "expected a number in (0, 2e+07] (s, at most 1e+12 steps of time.step = 2e-05 s), got -0.005"},
    {"discharge_packing_fraction_one", "packing_fraction = 0.62", "packing_fraction = 1",
     "discharge.packing_fraction", "packing_fraction", "expected a number in (0, 1), got 1"},
    {"discharge_packing_fraction_zero", "packing_fraction = 0.62", "packing_fraction = 0",
     "discharge.packing_fraction", "packing_fraction", "expected a number in (0, 1), got 0"},
    {"discharge_orifice_not_a_number", "orifice_side = 0.04", "orifice_side = \"40 mm\"",
     "discharge.orifice_side", "orifice_side", "got a string"},
    {"unknown_discharge_key", "packing_fraction = 0.62", "packing_fraction = 0.62\nrate = 1",
     "discharge.rate", "rate = 1",
     "unknown key (allowed in discharge: plane_z, orifice_side, orifice_diameter, interval, "
     "packing_fraction)"},
    // Decomposition.
    {"unknown_decomposition_key", "reproducible = true", "reproducible = true\nplanes = 3",
     "decomposition.planes", "planes",
     "unknown key (allowed in decomposition: mode, axis, grid, threshold_percent, "
     "check_interval_steps, cost, reproducible)"},
    {"bad_mode", "mode = \"static\"", "mode = \"adaptive\"", "decomposition.mode", "adaptive",
     "expected one of \"static\", \"dynamic\", got \"adaptive\""},
    {"bad_axis", "grid = [2, 3, 1]", "axis = \"w\"", "decomposition.axis", "axis",
     "expected one of \"x\", \"y\", \"z\", got \"w\""},
    {"axis_and_grid", "grid = [2, 3, 1]", "axis = \"z\"\ngrid = [2, 3, 1]", "decomposition.axis",
     "axis", "give either decomposition.axis (slabs) or decomposition.grid"},
    {"grid_zero", "grid = [2, 3, 1]", "grid = [2, 0, 1]", "decomposition.grid", "grid",
     "expected 3 integers >= 1 (ranks along x, y, z), got 0 along y"},
    {"grid_negative", "grid = [2, 3, 1]", "grid = [2, 3, -1]", "decomposition.grid", "grid",
     "got -1 along z"},
    {"grid_float", "grid = [2, 3, 1]", "grid = [2.0, 3, 1]", "decomposition.grid", "grid",
     "expected 3 integers >= 1 (ranks along x, y, z), got a float along x"},
    {"grid_short", "grid = [2, 3, 1]", "grid = [2, 3]", "decomposition.grid", "grid",
     "expected 3 integers >= 1 (ranks along x, y, z), got an array of 2"},
    {"grid_not_an_array", "grid = [2, 3, 1]", "grid = 6", "decomposition.grid", "grid",
     "got an integer"},
    {"threshold_zero", "threshold_percent = 25.5", "threshold_percent = 0",
     "decomposition.threshold_percent", "threshold_percent",
     "expected a number in (0, 100] (%), got 0"},
    {"threshold_above_100", "threshold_percent = 25.5", "threshold_percent = 150",
     "decomposition.threshold_percent", "threshold_percent", "in (0, 100] (%), got 150"},
    {"check_interval_zero", "check_interval_steps = 50", "check_interval_steps = 0",
     "decomposition.check_interval_steps", "check_interval_steps",
     "expected an integer in [1, 2147483647], got 0"},
    {"check_interval_float", "check_interval_steps = 50", "check_interval_steps = 50.0",
     "decomposition.check_interval_steps", "check_interval_steps", "got a float"},
    {"bad_cost", "cost = \"contacts\"", "cost = \"particles\"", "decomposition.cost", "cost",
     "expected one of \"time\", \"contacts\", got \"particles\""},
    {"reproducible_not_bool", "reproducible = true", "reproducible = \"yes\"",
     "decomposition.reproducible", "reproducible", "expected true or false, got a string"},
    // Walls.
    {"unknown_wall_type", "type = \"polygon\"", "type = \"sphere\"", "walls[0].type", "\"sphere\"",
     "expected one of \"polygon\", \"box\", \"stl\", \"hopper\", got \"sphere\""},
    {"two_vertices",
     "[[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]]",
     "[[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0]]", "walls[0].vertices", "vertices",
     "at least 3 points"},
    {"non_coplanar_wall", "[-0.05, 0.05, 0.0]]", "[-0.05, 0.05, 0.01]]", "walls[0].vertices",
     "vertices", "is not coplanar: its vertices are up to 0.002494 m off their mean plane"},
    {"non_convex_wall", "[0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]]",
     "[0.05, 0.05, 0.0], [0.0, 0.0, 0.0], [-0.05, 0.05, 0.0]]", "walls[0].vertices", "vertices",
     "is not convex: it turns the other way at vertices[3]"},
    {"collinear_wall",
     "[[-0.05, -0.05, 0.0], [0.05, -0.05, 0.0], [0.05, 0.05, 0.0], [-0.05, 0.05, 0.0]]",
     "[[-0.05, 0.0, 0.0], [0.0, 0.0, 0.0], [0.05, 0.0, 0.0]]", "walls[0].vertices", "vertices",
     "has zero area"},
    {"repeated_vertex", "[0.05, 0.05, 0.0], [-0.05", "[0.05, 0.05, 0.0], [0.05, 0.05, 0.0], [-0.05",
     "walls[0].vertices", "vertices", "coincident vertices vertices[2] and vertices[3]"},
    {"negative_remove_at", "remove_at = 0.3", "remove_at = -0.3", "walls[0].remove_at", "remove_at",
     ">= 0 (s), got -0.3"},
    {"box_inverted", "max = [0.04, 0.03, 0.2]", "max = [0.04, 0.03, -0.2]", "walls[1].max",
     "max = [0.04, 0.03, -0.2]", "every component > the same component of walls[1].min"},
    {"unknown_box_face", "open = [\"+z\"]", "open = [\"top\"]", "walls[1].open[0]", "open",
     "expected one of \"-x\", \"+x\", \"-y\", \"+y\", \"-z\", \"+z\", got \"top\""},
    {"box_face_twice", "open = [\"+z\"]", "open = [\"+z\", \"+z\"]", "walls[1].open[1]", "open",
     "\"+z\" is listed twice"},
    {"all_box_faces_open", "open = [\"+z\"]",
     "open = [\"-x\", \"+x\", \"-y\", \"+y\", \"-z\", \"+z\"]", "walls[1].open", "open",
     "all six faces are open"},
    {"duplicate_wall_name", "name = \"floor\"", "name = \"bin.-z\"", "walls[1].name",
     "name = \"bin\"", "wall name \"bin.-z\" is already used by walls[0]"},
};

INSTANTIATE_TEST_SUITE_P(CaseReader, BadCaseTest, ::testing::ValuesIn(kBadInputs),
                         [](const auto& info) { return std::string(info.param.label); });

}  // namespace
}  // namespace grainflow
