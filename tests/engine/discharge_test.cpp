// Beverloo's correlation against hand arithmetic, and DischargeMonitor driven by hand-made views
// whose particles are moved below the orifice plane on a known schedule: counts, masses, CSV
// rows, upward crossings and the steady rate against the schedule's slope. Each view hands every
// particle to a different rank than the previous one (by id and step), so that under mpirun the
// tests also check that the monitor follows particles across migration; on one rank the store
// is rebuilt in another order at every step.
#include "engine/discharge.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <numbers>
#include <sstream>
#include <string>
#include <vector>

#include "engine/errors.hpp"
#include "support/csv_file.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

using Row = testing::CsvRow;
using testing::read_csv;
using testing::temp_file;

int my_rank() {
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  return rank;
}

int rank_count() {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  return size;
}

/// Rank 0 wrote the file; every rank reads it once that is done.
std::vector<Row> read_csv_everywhere(const std::filesystem::path& file) {
  MPI_Barrier(MPI_COMM_WORLD);
  return read_csv(file);
}

constexpr double kOrificeZ = 0.0;
constexpr double kAbove = 0.05;
constexpr double kBelow = -0.05;

double sphere_mass_kg(double radius_m) {
  return 2500.0 * 4.0 / 3.0 * std::numbers::pi * radius_m * radius_m * radius_m;
}

/// Particles i = 0..n-1 (global id i + 1) whose height at each step a schedule gives.
struct World {
  using Schedule = std::function<double(std::size_t i, std::int64_t step)>;

  explicit World(std::vector<double> radii)
      : config(testing::test_case(testing::test_material(0.5, 0.4), 1e-3)),
        decomposition(config.domain_min, config.domain_max, {1, 1, 1}, 0.01, 0),
        radius_m(std::move(radii)) {
    EXPECT_NE(radius_m.size() % 7, 0u) << "store_at's order is then no permutation";
  }

  /// This rank's share at `step`: particle i lives on rank (i + step) mod ranks, and the store
  /// lists it in an order that changes with the step.
  ParticleStore store_at(std::int64_t step, const Schedule& z) const {
    ParticleStore store;
    const std::size_t n = radius_m.size();
    const int ranks = rank_count();
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = (k * 7 + static_cast<std::size_t>(step)) % n;  // 7 does not divide n
      if (static_cast<int>((i + static_cast<std::size_t>(step)) % ranks) != my_rank()) continue;
      const double x = -0.09 + 0.18 * static_cast<double>(i) / static_cast<double>(n);
      store.add_local(testing::sphere(i + 1, radius_m[i], Vec3(x, 0.0, z(i, step))));
    }
    return store;
  }

  SimulationView view(std::int64_t step, const ParticleStore& store) const {
    return SimulationView{step,
                          static_cast<double>(step) * dt_s,
                          store,
                          walls,
                          config,
                          ContactCounts{},
                          0.0,
                          0.0,
                          decomposition,
                          0,
                          1.0,
                          MPI_COMM_WORLD,
                          {},
                          std::nullopt,
                          ExchangeTraffic{},
                          0,
                          1.0e-3};
  }

  /// on_start at step 0, on_step for 1..steps, then on_finish.
  void run(Observer& o, std::int64_t steps, const Schedule& z) const {
    {
      const ParticleStore s = store_at(0, z);
      o.on_start(view(0, s));
    }
    for (std::int64_t step = 1; step <= steps; ++step) {
      const ParticleStore s = store_at(step, z);
      o.on_step(view(step, s));
    }
    const ParticleStore s = store_at(steps, z);
    o.on_finish(view(steps, s));
  }

  double dt_s = 1e-3;
  CaseConfig config;
  Decomposition decomposition;
  std::vector<PolygonWall> walls;
  std::vector<double> radius_m;
};

TEST(Beverloo, ReferenceHopperByHand) {
  // The reference hopper: glass-like spheres of 2500 kg/m^3 at an assumed random packing
  // fraction of 0.6, so rho_b = 0.6 * 2500 = 1500 kg/m^3; g = 9.81 m/s^2; the 40 mm square
  // orifice by its hydraulic diameter D0 = 0.04 m; d = 2.15e-3 m, the mean of 1.95-2.35 mm.
  //   D0 - k d        = 0.04 - 1.5 * 2.15e-3      = 0.036775 m
  //   (D0 - k d)^2    = 1.352400625e-3
  //   sqrt(D0 - k d)  = 0.191768089
  //   (D0 - k d)^5/2  = 1.352400625e-3 * 0.191768089 = 2.59347284e-4 m^(5/2)
  //   sqrt(g)         = 3.13209195
  //   W = 0.58 * 1500 * 3.13209195 * 2.59347284e-4 = 2724.91999 * 2.59347284e-4
  //     = 0.706700600 kg/s
  const double w = beverloo_rate_kg_per_s(0.6 * 2500.0, 9.81, hydraulic_diameter_m(0.04), 2.15e-3);
  EXPECT_NEAR(w, 0.706700600, 1e-8);
  // Other constants enter as written: C doubles W; k = 0 opens the whole orifice,
  // 0.58 * 1500 * 3.13209195 * 0.04^2.5 = 2724.91999 * 3.2e-4 = 0.871974397 kg/s.
  EXPECT_NEAR(beverloo_rate_kg_per_s(1500.0, 9.81, 0.04, 2.15e-3, 1.16), 2 * 0.706700600, 2e-8);
  EXPECT_NEAR(beverloo_rate_kg_per_s(1500.0, 9.81, 0.04, 2.15e-3, 0.58, 0.0), 0.871974397, 1e-8);
}

TEST(Beverloo, ZeroWhenTheOrificeIsNoWiderThanTheEmptyAnnulus) {
  EXPECT_EQ(beverloo_rate_kg_per_s(1500.0, 9.81, 1.5 * 2e-3, 2e-3), 0.0);  // D0 = k d
  EXPECT_EQ(beverloo_rate_kg_per_s(1500.0, 9.81, 2e-3, 2e-3), 0.0);        // D0 < k d
  EXPECT_EQ(beverloo_rate_kg_per_s(1500.0, 9.81, 0.0, 2e-3), 0.0);
  EXPECT_GT(beverloo_rate_kg_per_s(1500.0, 9.81, 3.1e-3, 2e-3), 0.0);  // just wider
}

TEST(OrificeDiameter, HydraulicIsTheSideAndTheCircleHasTheSquaresArea) {
  EXPECT_DOUBLE_EQ(hydraulic_diameter_m(0.04), 0.04);
  EXPECT_DOUBLE_EQ(hydraulic_diameter_m(0.025), 0.025);
  // sqrt(4 / pi) = 1.1283791671
  EXPECT_NEAR(equivalent_circle_diameter_m(0.04), 0.04 * 1.1283791671, 1e-12);
  const double d = equivalent_circle_diameter_m(0.03);
  EXPECT_NEAR(std::numbers::pi * d * d / 4, 0.03 * 0.03, 1e-15);
}

// 270 equal spheres; none falls during the first 10 steps (gate closed), then 3 per step pass
// the plane (steps 11..100), then none is left above (steps 101..130).
TEST(DischargeMonitor, LinearDischargeGivesCountsMassesRowsAndTheScheduleSlope) {
  const std::size_t n = 270;
  const double r = 1e-3;
  World world(std::vector<double>(n, r));
  auto falls_at = [](std::size_t i) { return static_cast<std::int64_t>(11 + i / 3); };
  auto z = [&](std::size_t i, std::int64_t step) { return step >= falls_at(i) ? kBelow : kAbove; };
  auto below_at = [](std::int64_t step) {
    return std::min<std::int64_t>(270, std::max<std::int64_t>(0, 3 * (step - 10)));
  };
  const auto file = temp_file("discharge_linear.csv");
  DischargeMonitor monitor(file, kOrificeZ, 0.01);
  world.run(monitor, 130, z);

  const double m = sphere_mass_kg(r);
  const auto rows = read_csv_everywhere(file);
  const Row header{"time_s",           "step",
                   "particles_above",  "particles_below",
                   "mass_below_kg",    "total_particles",
                   "upward_crossings", "particles_crossed"};
  ASSERT_FALSE(rows.empty());
  EXPECT_EQ(rows[0], header);
  // Steps 0, 10, ..., 130; the last step was sampled, so on_finish adds none.
  ASSERT_EQ(rows.size(), 1u + 14u);
  ASSERT_EQ(monitor.samples().size(), 14u);
  for (std::size_t k = 0; k < 14; ++k) {
    const Row& row = rows[k + 1];
    ASSERT_EQ(row.size(), header.size());
    const std::int64_t step = 10 * static_cast<std::int64_t>(k);
    const std::int64_t below = below_at(step);
    EXPECT_NEAR(std::stod(row[0]), 1e-3 * static_cast<double>(step), 1e-12);
    EXPECT_EQ(std::stoll(row[1]), step);
    EXPECT_EQ(std::stoll(row[2]), 270 - below) << "step " << step;
    EXPECT_EQ(std::stoll(row[3]), below) << "step " << step;
    EXPECT_NEAR(std::stod(row[4]), static_cast<double>(below) * m, 1e-8 * 270 * m);
    EXPECT_EQ(std::stoll(row[5]), 270);
    EXPECT_EQ(std::stoll(row[2]) + std::stoll(row[3]), 270);
    EXPECT_EQ(std::stoll(row[6]), 0);
    EXPECT_EQ(std::stoll(row[7]), below);
    const DischargeSample& s = monitor.samples()[k];
    EXPECT_EQ(s.step, step);
    EXPECT_EQ(s.particles_below, below);
    EXPECT_NEAR(s.mass_below_kg, static_cast<double>(below) * m, 1e-12 * 270 * m);
  }
  EXPECT_NEAR(monitor.discharged_mass_kg(), 270 * m, 1e-12 * 270 * m);
  EXPECT_NEAR(monitor.total_mass_kg(), 270 * m, 1e-12 * 270 * m);
  // Fractions of the final mass at the samples are 0, 0, 1/9, ..., 8/9, 1, 1, 1, 1, 1: the
  // window 20-80 % holds steps 30..80, on the schedule's line of 3 m per step. A fit over all
  // samples, or over every sample with a non-zero fraction, would give a smaller slope.
  const double slope = 3 * m / world.dt_s;
  EXPECT_NEAR(monitor.steady_rate_kg_per_s(), slope, 1e-9 * slope);
}

TEST(DischargeMonitor, MassBelowIsTheMassOfTheParticlesBelow) {
  // Radii 1.0, 1.1, ..., 1.9 mm; particles 1, 4, 5 and 8 below; 6 exactly on the plane (above).
  std::vector<double> radii;
  for (int i = 0; i < 10; ++i) radii.push_back(1e-3 * (1.0 + 0.1 * i));
  World world(radii);
  auto z = [](std::size_t i, std::int64_t) {
    if (i == 6) return kOrificeZ;
    return (i == 1 || i == 4 || i == 5 || i == 8) ? kBelow : kAbove;
  };
  DischargeMonitor monitor({}, kOrificeZ, 1.0);
  world.run(monitor, 3, z);
  ASSERT_EQ(monitor.samples().size(), 2u);  // start, finish
  const DischargeSample& s = monitor.samples().back();
  EXPECT_EQ(s.particles_below, 4);
  EXPECT_EQ(s.particles_above, 6);
  const double expected = sphere_mass_kg(1.1e-3) + sphere_mass_kg(1.4e-3) + sphere_mass_kg(1.5e-3) +
                          sphere_mass_kg(1.8e-3);
  EXPECT_NEAR(s.mass_below_kg, expected, 1e-12 * expected);
  double total = 0;
  for (double r : radii) total += sphere_mass_kg(r);
  EXPECT_NEAR(monitor.total_mass_kg(), total, 1e-12 * total);
  EXPECT_NEAR(monitor.discharged_mass_kg(), expected, 1e-12 * expected);
}

TEST(DischargeMonitor, ReboundsAreCountedAsUpwardCrossingsAndMassFollowsThePresentState) {
  // Samples every 10 steps. Particle 0 falls at step 5, bounces up at 15 and falls again at 25;
  // particle 1 is below from the start and never moves; particle 2 goes down at 32 and back up
  // at 38, between two samples, which the monitor cannot see; particle 3 falls at 42; particle 4
  // starts below, goes up at step 5 and stays up (one crossing, however many samples follow).
  const double r = 1e-3;
  World world(std::vector<double>(5, r));
  auto z = [](std::size_t i, std::int64_t step) {
    switch (i) {
      case 0:
        return (step >= 5 && step < 15) || step >= 25 ? kBelow : kAbove;
      case 1:
        return kBelow;
      case 2:
        return step >= 32 && step < 38 ? kBelow : kAbove;
      case 3:
        return step >= 42 ? kBelow : kAbove;
      default:
        return step < 5 ? kBelow : kAbove;
    }
  };
  const auto file = temp_file("discharge_rebound.csv");
  DischargeMonitor monitor(file, kOrificeZ, 0.01);
  world.run(monitor, 45, z);
  const double m = sphere_mass_kg(r);
  // step: below, upward crossings so far, distinct particles seen below
  struct Expected {
    std::int64_t step, below, upward, crossed;
  };
  const std::vector<Expected> expected{{0, 2, 0, 2},  {10, 2, 1, 3}, {20, 1, 2, 3},
                                       {30, 2, 2, 3}, {40, 2, 2, 3}, {45, 3, 2, 4}};
  const auto& samples = monitor.samples();
  ASSERT_EQ(samples.size(), expected.size());
  const auto rows = read_csv_everywhere(file);
  ASSERT_EQ(rows.size(), 1 + expected.size());
  for (std::size_t k = 0; k < expected.size(); ++k) {
    const Expected& e = expected[k];
    EXPECT_EQ(samples[k].step, e.step);
    EXPECT_EQ(samples[k].particles_below, e.below) << "step " << e.step;
    EXPECT_EQ(samples[k].particles_above, 5 - e.below) << "step " << e.step;
    EXPECT_EQ(samples[k].upward_crossings, e.upward) << "step " << e.step;
    EXPECT_EQ(samples[k].particles_crossed, e.crossed) << "step " << e.step;
    EXPECT_NEAR(samples[k].mass_below_kg, static_cast<double>(e.below) * m, 1e-12);
    EXPECT_EQ(std::stoll(rows[k + 1][1]), e.step);
    EXPECT_EQ(std::stoll(rows[k + 1][5]), 5);
    EXPECT_EQ(std::stoll(rows[k + 1][6]), e.upward);
    EXPECT_EQ(std::stoll(rows[k + 1][7]), e.crossed);
  }
  EXPECT_NEAR(monitor.discharged_mass_kg(), 3 * m, 1e-12);
}

TEST(DischargeMonitor, SteadyRateNeedsThreeSamplesInTheMiddleWindow) {
  // Everything falls in one step: the samples' fractions are only 0 and 1.
  World world(std::vector<double>(20, 1e-3));
  auto z = [](std::size_t, std::int64_t step) { return step >= 25 ? kBelow : kAbove; };
  DischargeMonitor monitor({}, kOrificeZ, 0.01);
  world.run(monitor, 60, z);
  EXPECT_EQ(monitor.samples().back().particles_below, 20);
  EXPECT_EQ(monitor.steady_rate_kg_per_s(), 0.0);
  // Nothing discharged at all.
  DischargeMonitor idle({}, kOrificeZ, 0.01);
  world.run(idle, 60, [](std::size_t, std::int64_t) { return kAbove; });
  EXPECT_EQ(idle.discharged_mass_kg(), 0.0);
  EXPECT_EQ(idle.steady_rate_kg_per_s(), 0.0);
}

TEST(DischargeMonitor, SteadyRateIsMeasuredFromTheMassAtTheStart) {
  // A window that starts mid-discharge (a restart): 100 particles below throughout and 10 more
  // at step 0; none passes in steps 1..10, then 2 per step in steps 11..105. The 190 that pass
  // after the start give the samples (every 10 steps) fractions 0, 0, 0.105, 0.21, ..., 0.947,
  // 1, 1: the window holds steps 30..80, on the line. Fractions of the final mass below would
  // take in steps 0..20 (110/300 = 0.37 at the start) and with them the flat start.
  const std::size_t n = 300;
  World world(std::vector<double>(n, 1e-3));
  auto z = [](std::size_t i, std::int64_t step) {
    if (i < 110) return kBelow;
    const auto falls_at = static_cast<std::int64_t>(11 + (i - 110) / 2);
    return step >= falls_at ? kBelow : kAbove;
  };
  DischargeMonitor monitor({}, kOrificeZ, 0.01);
  world.run(monitor, 110, z);
  const double m = sphere_mass_kg(1e-3);
  EXPECT_EQ(monitor.samples().front().particles_below, 110);
  EXPECT_EQ(monitor.samples()[2].particles_below, 130);
  EXPECT_EQ(monitor.samples().back().particles_below, 300);
  const double slope = 2 * m / world.dt_s;
  EXPECT_NEAR(monitor.steady_rate_kg_per_s(), slope, 1e-9 * slope);
}

TEST(DischargeMonitor, FinishSamplesAnUnsampledLastStepOnce) {
  World world(std::vector<double>(4, 1e-3));
  auto z = [](std::size_t i, std::int64_t step) {
    return static_cast<std::int64_t>(i) * 4 < step ? kBelow : kAbove;
  };
  const auto file = temp_file("discharge_finish.csv");
  DischargeMonitor monitor(file, kOrificeZ, 0.01);
  world.run(monitor, 15, z);
  ASSERT_EQ(monitor.samples().size(), 3u);  // steps 0, 10, 15
  EXPECT_EQ(monitor.samples().back().step, 15);
  EXPECT_EQ(monitor.samples().back().particles_below, 4);
  // A second on_finish at the same step (run_until called again with nothing to do) adds none.
  const ParticleStore s = world.store_at(15, z);
  monitor.on_finish(world.view(15, s));
  EXPECT_EQ(monitor.samples().size(), 3u);
  EXPECT_EQ(read_csv_everywhere(file).size(), 4u);
}

TEST(DischargeMonitor, StartTruncatesAnOldFile) {
  const auto file = temp_file("discharge_truncate.csv");
  if (my_rank() == 0) std::ofstream(file) << "old\nold\nold\nold\nold\n";
  World world(std::vector<double>(3, 1e-3));
  DischargeMonitor monitor(file, kOrificeZ, 1.0);
  const auto z = [](std::size_t, std::int64_t) { return kAbove; };
  const ParticleStore s = world.store_at(0, z);
  monitor.on_start(world.view(0, s));
  const auto rows = read_csv_everywhere(file);
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0][0], "time_s");
  EXPECT_EQ(std::stoll(rows[1][5]), 3);
}

TEST(DischargeMonitor, UnwritableFileIsARunError) {
  World world(std::vector<double>(3, 1e-3));
  const auto file = temp_file("no_such_directory") / "sub" / "discharge.csv";
  DischargeMonitor monitor(file, kOrificeZ, 0.1);
  const ParticleStore s = world.store_at(0, [](std::size_t, std::int64_t) { return kAbove; });
  try {
    monitor.on_start(world.view(0, s));
    FAIL() << "expected RunError";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write " + file.string()), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace grainflow
