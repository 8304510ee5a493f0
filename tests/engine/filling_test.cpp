// Filling by simulation: the bed settles by the kinetic-energy criterion, layers follow the
// settled heights, the gate opens when told, and a bed that cannot settle in time is an error.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <string>
#include <vector>

#include "engine/case_reader.hpp"
#include "engine/errors.hpp"
#include "engine/filling.hpp"
#include "engine/particle_generator.hpp"
#include "engine/simulation.hpp"

namespace grainflow {
namespace {

CaseConfig fill_case() {
  return read_case_file(GRAINFLOW_TEST_DATA "/run_cases/tiny_fill.toml");
}

std::int64_t steps_of(double t_s, double dt_s) {
  return std::llround(t_s / dt_s);
}

TEST(Filling, StopsAtTheFirstCheckWithTheEnergyBelowTheCriterionAndFalling) {
  const CaseConfig c = fill_case();
  Simulation sim(c, generate_particles(c), MPI_COMM_SELF);
  const FillingOutcome out = fill_until_settled(sim, *c.filling);
  EXPECT_LT(out.kinetic_energy_j, c.filling->settled_kinetic_energy_j);
  EXPECT_DOUBLE_EQ(out.kinetic_energy_j, sim.kinetic_energy_j());
  EXPECT_EQ(out.settled_time_s, sim.time_s());
  // On a check: a multiple of check_interval.
  const std::int64_t check = steps_of(c.filling->check_interval_s, c.time_step_s);
  EXPECT_EQ(sim.step_count() % check, 0);
  // Four layers of spheres falling 1-4 cm and coming to rest take longer than a few checks.
  EXPECT_GT(out.settled_time_s, 0.05);
  EXPECT_LT(out.settled_time_s, c.filling->max_time_s);

  // Replaying the run check by check, no earlier check met the criterion.
  Simulation replay(c, generate_particles(c), MPI_COMM_SELF);
  double previous = replay.kinetic_energy_j();
  while (replay.step_count() + check < sim.step_count()) {
    replay.advance_until(static_cast<double>(replay.step_count() + check) * c.time_step_s);
    const double ke = replay.kinetic_energy_j();
    EXPECT_FALSE(ke < c.filling->settled_kinetic_energy_j && ke < previous)
        << "settled already at t = " << replay.time_s();
    previous = ke;
  }
}

TEST(Filling, AFallFromRestIsNotMistakenForASettledBed) {
  // Slow at the first check but speeding up: with a criterion far above the first checks'
  // energy, filling still waits for the energy to fall.
  CaseConfig c = fill_case();
  c.filling->settled_kinetic_energy_j = 1.0;
  Simulation sim(c, generate_particles(c), MPI_COMM_SELF);
  const FillingOutcome out = fill_until_settled(sim, *c.filling);
  EXPECT_GT(out.settled_time_s, 2 * c.filling->check_interval_s);
}

TEST(Filling, ABedThatHasNotSettledByMaxTimeStopsTheRun) {
  CaseConfig c = fill_case();
  c.filling->max_time_s = 0.03;
  Simulation sim(c, generate_particles(c), MPI_COMM_SELF);
  try {
    fill_until_settled(sim, *c.filling);
    FAIL() << "expected a RunError";
  } catch (const RunError& e) {
    EXPECT_NE(std::string(e.what()).find("filling.max_time = 0.03 s"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(sim.step_count(), steps_of(0.03, c.time_step_s));
}

TEST(Filling, LayersAreBandsOfEqualHeightOfTheSettledBed) {
  const CaseConfig c = fill_case();
  Simulation sim(c, generate_particles(c), MPI_COMM_SELF);
  sim.advance_until(0.1);
  constexpr int kLayers = 5;
  sim.assign_layers_by_height(kLayers);
  const ParticleStore& p = sim.particles();
  std::vector<double> lo(kLayers, std::numeric_limits<double>::infinity());
  std::vector<double> hi(kLayers, -std::numeric_limits<double>::infinity());
  double z_min = lo[0], z_max = hi[0];
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    ASSERT_GE(p.layer[i], 0);
    ASSERT_LT(p.layer[i], kLayers);
    lo[p.layer[i]] = std::min(lo[p.layer[i]], p.x[i].z());
    hi[p.layer[i]] = std::max(hi[p.layer[i]], p.x[i].z());
    z_min = std::min(z_min, p.x[i].z());
    z_max = std::max(z_max, p.x[i].z());
  }
  const double band = (z_max - z_min) / kLayers;
  for (int k = 0; k < kLayers; ++k) {
    SCOPED_TRACE("layer " + std::to_string(k));
    ASSERT_LE(lo[k], hi[k]) << "empty layer";
    EXPECT_GE(lo[k], z_min + k * band - 1e-12);
    EXPECT_LE(hi[k], z_min + (k + 1) * band + 1e-12);
    if (k > 0) {
      EXPECT_LE(hi[k - 1], lo[k]);
    }
  }
}

TEST(Filling, TheGateOpensWhenScheduled) {
  const CaseConfig c = fill_case();
  Simulation sim(c, generate_particles(c), MPI_COMM_SELF);
  EXPECT_EQ(sim.schedule_gate_removal("hopper.gate", 0.25), 1);
  EXPECT_EQ(sim.schedule_gate_removal("nothing", 0.25), 0);
  int gates = 0;
  for (const PolygonWall& w : sim.walls()) {
    if (w.name() != "hopper.gate") {
      EXPECT_FALSE(w.remove_at_s().has_value()) << w.name();
      continue;
    }
    ++gates;
    EXPECT_TRUE(w.present_at(0.2499));
    EXPECT_FALSE(w.present_at(0.25));
  }
  EXPECT_EQ(gates, 1);
}

}  // namespace
}  // namespace grainflow
