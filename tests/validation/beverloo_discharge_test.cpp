// The flat-bottomed silo of cases/validation_beverloo.toml against Beverloo's correlation. The
// test fixture `validation_beverloo_run` has run `grainflow run` on 2 ranks; this reads its
// summary.json and discharge.csv and the case itself, and checks: every particle is conserved;
// the case's orifice_side is the hydraulic diameter of the gate that closes the orifice; the
// printed Beverloo rate is the correlation recomputed here; a real share of the bed has passed;
// the steady rate is the fit of discharge.csv and is steady over its window (head-independent,
// as Beverloo's law assumes); and it lies within 20 % of Beverloo's prediction.
//
// GRAINFLOW_VALIDATION_CASE and GRAINFLOW_VALIDATION_OUT in the environment point the checks at
// another case and run directory (to check by hand that a wrong case fails them).
#include <gtest/gtest.h>

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "engine/case_config.hpp"
#include "engine/case_reader.hpp"
#include "support/csv_file.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

// Beverloo, Leniger & van de Velde 1961 with the constants of Mankoc et al. 2007 (Granular
// Matter 9), written out here rather than taken from the engine, which is under test.
constexpr double kC = 0.58;
constexpr double kK = 1.5;
constexpr double kTolerance = 0.20;           // the bound on |W - W_Beverloo| / W_Beverloo
constexpr double kMinPassedShare = 0.30;      // of the particles, so that the window is real
constexpr double kMaxHalfWindowChange = 0.1;  // steady: the two halves' slopes agree this well

fs::path from_env(const char* name, const char* fallback) {
  const char* value = std::getenv(name);
  return fs::path(value != nullptr && *value != '\0' ? value : fallback);
}

// summary.json is one flat object of numbers (and the case name) written by the engine.
double json_number(const std::string& json, const std::string& key) {
  const std::string tag = "\"" + key + "\":";
  const std::size_t at = json.find(tag);
  if (at == std::string::npos) {
    ADD_FAILURE() << "summary.json lacks " << key << ":\n" << json;
    return std::nan("");
  }
  return std::strtod(json.c_str() + at + tag.size(), nullptr);
}

struct Sample {
  double time_s;
  double mass_kg;
};

// Least-squares slope of mass against time (centred sums).
double slope(const std::vector<Sample>& s) {
  double t_mean = 0, m_mean = 0;
  for (const Sample& x : s) {
    t_mean += x.time_s;
    m_mean += x.mass_kg;
  }
  t_mean /= static_cast<double>(s.size());
  m_mean /= static_cast<double>(s.size());
  double stt = 0, stm = 0;
  for (const Sample& x : s) {
    stt += (x.time_s - t_mean) * (x.time_s - t_mean);
    stm += (x.time_s - t_mean) * (x.mass_kg - m_mean);
  }
  return stm / stt;
}

// Hydraulic diameter 4A/P of a planar polygon (area from the vector sum of its edge triangles).
double hydraulic_diameter_m(const std::vector<Vec3>& v) {
  Vec3 twice_area = Vec3::Zero();
  double perimeter = 0;
  for (std::size_t k = 0; k < v.size(); ++k) {
    const Vec3& a = v[k];
    const Vec3& b = v[(k + 1) % v.size()];
    twice_area += (a - v[0]).cross(b - v[0]);
    perimeter += (b - a).norm();
  }
  return 4 * (0.5 * twice_area.norm()) / perimeter;
}

class BeverlooDischarge : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const fs::path case_file = from_env("GRAINFLOW_VALIDATION_CASE", GRAINFLOW_VALIDATION_CASE);
    out_ = from_env("GRAINFLOW_VALIDATION_OUT", GRAINFLOW_VALIDATION_OUT);
    config_ = read_case_file(case_file);
    std::ifstream in(out_ / "summary.json");
    std::stringstream text;
    text << in.rdbuf();
    summary_ = text.str();
    rows_ = testing::read_csv(out_ / "discharge.csv");
  }

  // Every data row of discharge.csv as (time, mass below), after checking the header.
  static std::vector<Sample> samples() {
    std::vector<Sample> s;
    if (rows_.empty() || rows_[0].size() < 5 || rows_[0][0] != "time_s" ||
        rows_[0][4] != "mass_below_kg") {
      ADD_FAILURE() << "discharge.csv in " << out_ << " is missing or has another header";
      return s;
    }
    for (std::size_t r = 1; r < rows_.size(); ++r)
      s.push_back({std::stod(rows_[r][0]), std::stod(rows_[r][4])});
    return s;
  }

  // The samples whose mass passed since the first lies within 20-80 % of the run's, the
  // window docs/case_file.md defines for the steady rate.
  static std::vector<Sample> window() {
    const std::vector<Sample> all = samples();
    std::vector<Sample> w;
    if (all.empty()) return w;
    const double first = all.front().mass_kg;
    const double passed = all.back().mass_kg - first;
    for (const Sample& s : all) {
      const double share = (s.mass_kg - first) / passed;
      if (share >= 0.2 && share <= 0.8) w.push_back(s);
    }
    return w;
  }

  // W = C rho_b sqrt(g) (D0 - k d)^(5/2) for a circular orifice of diameter D0, and its area
  // form (4/pi) C rho_b sqrt(g) (s - k d)^(5/2) for a square of side s (the orifice size is
  // checked below to be the gate's hydraulic diameter); d is the mean diameter.
  static double beverloo_kg_per_s() {
    if (!config_.discharge) {
      ADD_FAILURE() << "the case has no [discharge] table";
      return std::nan("");
    }
    const DischargeConfig& d = *config_.discharge;
    const double bulk_density = d.packing_fraction * config_.particle_material.density_kg_m3;
    const double mean_d =
        0.5 * (config_.particles.diameter_min_m + config_.particles.diameter_max_m);
    const double area_factor =
        d.orifice_shape == OrificeShape::kSquare ? 4 / std::numbers::pi : 1.0;
    return area_factor * kC * bulk_density * std::sqrt(config_.gravity.norm()) *
           std::pow(d.orifice_size_m - kK * mean_d, 2.5);
  }

  static fs::path out_;
  static CaseConfig config_;
  static std::string summary_;
  static std::vector<testing::CsvRow> rows_;
};

fs::path BeverlooDischarge::out_;
CaseConfig BeverlooDischarge::config_;
std::string BeverlooDischarge::summary_;
std::vector<testing::CsvRow> BeverlooDischarge::rows_;

TEST_F(BeverlooDischarge, EveryParticleIsConservedAndCountedOnce) {
  const double n = static_cast<double>(config_.particles.count);
  EXPECT_EQ(json_number(summary_, "particles_initial"), n);
  EXPECT_EQ(json_number(summary_, "particles_final"), n);
  EXPECT_EQ(json_number(summary_, "ranks"), 2);
  ASSERT_GT(rows_.size(), 2u);
  for (std::size_t r = 1; r < rows_.size(); ++r) {
    const std::int64_t above = std::stoll(rows_[r][2]), below = std::stoll(rows_[r][3]);
    const std::int64_t total = std::stoll(rows_[r][5]);
    ASSERT_EQ(above + below, config_.particles.count) << "discharge.csv row " << r;
    ASSERT_EQ(total, config_.particles.count) << "discharge.csv row " << r;
  }
}

TEST_F(BeverlooDischarge, OrificeSideIsTheGatesHydraulicDiameter) {
  ASSERT_TRUE(config_.discharge.has_value());
  const WallConfig* gate = nullptr;
  for (const WallConfig& w : config_.walls)
    if (w.name == "gate") gate = &w;
  ASSERT_NE(gate, nullptr) << "the case has no wall named \"gate\"";
  ASSERT_TRUE(gate->remove_at_s.has_value());
  EXPECT_LT(*gate->remove_at_s, config_.end_time_s);
  for (const Vec3& v : gate->vertices) EXPECT_DOUBLE_EQ(v.z(), config_.discharge->plane_z_m);
  const double d_h = hydraulic_diameter_m(gate->vertices);
  EXPECT_NEAR(config_.discharge->orifice_size_m, d_h, 1e-6 * d_h)
      << "the orifice size is not the hydraulic diameter 4A/P of the gate";
  // A square gate is a square orifice, and a many-sided one a circle's stand-in.
  EXPECT_EQ(config_.discharge->orifice_shape == OrificeShape::kSquare, gate->vertices.size() == 4);
}

TEST_F(BeverlooDischarge, PrintedBeverlooRateIsTheCorrelation) {
  const double expected = beverloo_kg_per_s();
  EXPECT_NEAR(json_number(summary_, "beverloo_rate_kg_per_s"), expected, 1e-8 * expected);
}

TEST_F(BeverlooDischarge, AMeaningfulShareOfTheBedHasPassed) {
  ASSERT_GT(rows_.size(), 2u);
  const double below = std::stod(rows_.back()[3]);
  const double share = below / static_cast<double>(config_.particles.count);
  EXPECT_GE(share, kMinPassedShare) << "only " << below << " particles passed the orifice";
  EXPECT_GE(window().size(), 20u) << "too few samples in the fitted window";
}

TEST_F(BeverlooDischarge, SteadyRateIsTheFitOfDischargeCsvAndSteady) {
  const std::vector<Sample> w = window();
  ASSERT_GE(w.size(), 6u);
  const double rate = slope(w);
  // discharge.csv keeps nine digits, summary.json ten.
  EXPECT_NEAR(json_number(summary_, "discharge_rate_kg_per_s"), rate, 1e-6 * rate);
  // Beverloo's law holds for a rate independent of the head: the bed must not have run low
  // during the window, which would bend the curve.
  const std::size_t half = w.size() / 2;
  const double early = slope({w.begin(), w.begin() + static_cast<std::ptrdiff_t>(half)});
  const double late = slope({w.begin() + static_cast<std::ptrdiff_t>(half), w.end()});
  std::cout << "fitted window " << w.front().time_s << "-" << w.back().time_s << " s: " << rate
            << " kg/s; halves " << early << " and " << late << " kg/s\n";
  EXPECT_LE(std::abs(late - early), kMaxHalfWindowChange * rate)
      << "first half " << early << " kg/s, second half " << late << " kg/s";
}

TEST_F(BeverlooDischarge, SteadyRateIsWithin20PercentOfBeverloo) {
  const double rate = json_number(summary_, "discharge_rate_kg_per_s");
  const double beverloo = beverloo_kg_per_s();
  ASSERT_GT(beverloo, 0);
  std::cout << "steady rate " << rate << " kg/s, Beverloo " << beverloo << " kg/s, ratio "
            << rate / beverloo << "\n";
  EXPECT_LE(std::abs(rate - beverloo), kTolerance * beverloo)
      << "steady rate " << rate << " kg/s against Beverloo's " << beverloo << " kg/s";
}

}  // namespace
}  // namespace grainflow
