// Reproducible mode's exact pair sums (engine/exact_sum, ContactForces with ExactPairSums):
// terms land on a grid of one power of two, their sums are exact and so the same in any order;
// a bed's forces with exact sums do not depend on the order of its particles, while its default
// sums do; a pair term beyond the grid's limit stops the run naming the pair.
#include "engine/exact_sum.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <map>
#include <numeric>
#include <optional>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/contact_forces.hpp"
#include "engine/errors.hpp"
#include "engine/material.hpp"

namespace grainflow {
namespace {

TEST(ExactSumGrid, LimitIsThePowerOfTwoAboveTheLargestTerm) {
  for (const double largest : {1e-12, 0.75, 1.0, 3.0, 8.3, 1e9}) {
    const ExactSumGrid grid(largest);
    EXPECT_GT(grid.limit(), largest);
    EXPECT_LE(grid.limit(), 2 * largest);
    EXPECT_EQ(grid.quantum(), std::ldexp(grid.limit(), -46));
    int e = 0;
    EXPECT_EQ(std::frexp(grid.quantum(), &e), 0.5) << "not a power of two";
  }
  EXPECT_THROW(ExactSumGrid(0.0), std::invalid_argument);
  EXPECT_THROW(ExactSumGrid(-1.0), std::invalid_argument);
  EXPECT_THROW(ExactSumGrid(std::numeric_limits<double>::infinity()), std::invalid_argument);
  EXPECT_THROW(ExactSumGrid(std::nan("")), std::invalid_argument);
}

TEST(ExactSumGrid, RoundsToTheNearestMultipleOfTheQuantum) {
  const ExactSumGrid grid(10.0);
  const double q = grid.quantum();
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 10000; ++k) {
    // Magnitudes from the quantum's to the limit's.
    const double t = u(rng) * std::ldexp(grid.limit(), -static_cast<int>(rng() % 60));
    const double r = grid.round(t);
    EXPECT_LE(std::abs(r - t), 0.5 * q) << t;
    EXPECT_EQ(std::fmod(r, q), 0.0) << t;
    Lanes pack = broadcast(t);
    pack = grid.round(pack);
    for (int l = 0; l < kLanes; ++l) EXPECT_EQ(pack[l], r) << "a lane rounds otherwise";
  }
}

// kMaxTerms terms near the limit, of both signs, summed in many orders: one result, the exact
// sum (the terms as integer multiples of the quantum, summed in 64-bit integers).
TEST(ExactSumGrid, SumsOfTermsOnTheGridDoNotDependOnTheirOrder) {
  const ExactSumGrid grid(1.0);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<double> terms(ExactSumGrid::kMaxTerms);
  for (double& t : terms) t = grid.round(u(rng) * grid.limit() * 0.999);
  std::int64_t exact = 0;
  for (const double t : terms) exact += static_cast<std::int64_t>(t / grid.quantum());
  const double expected = static_cast<double>(exact) * grid.quantum();
  for (int order = 0; order < 200; ++order) {
    std::shuffle(terms.begin(), terms.end(), rng);
    EXPECT_EQ(std::accumulate(terms.begin(), terms.end(), 0.0), expected);
  }
  // The same terms off the grid: the order shows (the test above could fail).
  std::vector<double> raw(ExactSumGrid::kMaxTerms);
  for (double& t : raw) t = u(rng);
  const double first = std::accumulate(raw.begin(), raw.end(), 0.0);
  bool differs = false;
  for (int order = 0; order < 200 && !differs; ++order) {
    std::shuffle(raw.begin(), raw.end(), rng);
    differs = std::accumulate(raw.begin(), raw.end(), 0.0) != first;
  }
  EXPECT_TRUE(differs);
}

TEST(ExactSumGrid, BeyondFlagsLanesAtTheLimitButNotNaN) {
  const ExactSumGrid grid(1.0);
  Lanes3 t{Lanes{}, Lanes{}, Lanes{}};
  t.x[0] = grid.limit();
  t.y[1] = -grid.limit();
  t.z[2] = std::nextafter(grid.limit(), 0.0);
  t.x[3] = std::nan("");
  const LaneMask beyond = grid.beyond(t);
  EXPECT_NE(beyond[0], 0);
  EXPECT_NE(beyond[1], 0);
  EXPECT_EQ(beyond[2], 0);
  EXPECT_EQ(beyond[3], 0);
  // One vector (a rolling contact's torque term) alike.
  EXPECT_TRUE(grid.beyond(Vec3(0, -grid.limit(), 0)));
  EXPECT_FALSE(grid.beyond(Vec3(0, 0, std::nextafter(grid.limit(), 0.0))));
  EXPECT_FALSE(grid.beyond(Vec3(std::nan(""), 0, 0)));
  EXPECT_EQ(grid.round(Vec3(0.3, -0.7, 1e-15)),
            Vec3(grid.round(0.3), grid.round(-0.7), grid.round(1e-15)));
}

// ---------------------------------------------------------------------------------------------
// ContactForces with exact sums on a random bed.

constexpr double kSkin = 0.4e-3;
constexpr double kMaxRadius = 1.2e-3;
const Vec3 kLo = Vec3::Zero(), kHi = Vec3::Constant(0.02);

PairMaterial bead_pair() {
  MaterialConfig glass_beads{1.0e6, 0.3, 2500.0, 0.5, 0.4};
  return combine(glass_beads, glass_beads);
}

// Overlapping spheres packed in a cube (about four contacts each), with random velocities.
std::vector<ParticleSpec> bed(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<ParticleSpec> specs;
  for (int k = 0; k < 700; ++k) {
    ParticleSpec s;
    s.id = 1 + 7 * static_cast<std::uint64_t>(k);
    s.radius_m = 0.8e-3 + 0.4e-3 * u(rng);
    s.density_kg_m3 = 2500;
    s.position = Vec3(u(rng), u(rng), u(rng)) * 0.012 + Vec3::Constant(0.004);
    s.velocity = Vec3(u(rng) - 0.5, u(rng) - 0.5, u(rng) - 0.5) * 0.2;
    specs.push_back(s);
  }
  return specs;
}

struct Sums {
  std::map<std::uint64_t, std::pair<Vec3, Vec3>> by_id;  // force, torque
  std::int64_t pairs = 0;
};

// Three force evaluations (the springs advancing) of the bed stored in `order`.
Sums evaluate(const std::vector<ParticleSpec>& specs, const std::vector<std::size_t>& order,
              std::optional<ExactPairSums> exact) {
  ParticleStore s;
  for (const std::size_t k : order) s.add_local(specs[k]);
  const std::vector<PolygonWall> walls;
  CellGrid grid(kLo, kHi, 2 * kMaxRadius + kSkin);
  WallIndex index(grid, walls, kMaxRadius + 1.5 * kSkin);
  NeighborList list(kSkin);
  list.build(s, grid, index, walls, 0.0);
  const HertzMindlin law(bead_pair());
  const ContactForces forces(law, law, Vec3(0, 0, -9.81), walls, exact);
  Sums out;
  for (int step = 0; step < 3; ++step)
    out.pairs = forces.compute(s, list, 0.0, 1e-5).particle_pairs;
  for (std::size_t i = 0; i < s.n_local(); ++i)
    out.by_id[s.id[i]] = {s.force_sums()[i], s.torque_sums()[i]};
  return out;
}

TEST(ExactPairSums, ForcesDoNotDependOnTheOrderOfTheParticles) {
  const std::vector<ParticleSpec> specs = bed(3);
  std::vector<std::size_t> order(specs.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::vector<std::size_t> shuffled = order;
  std::shuffle(shuffled.begin(), shuffled.end(), std::mt19937_64(4));
  const auto exact = ExactPairSums::for_law(bead_pair(), kMaxRadius);
  const Sums a = evaluate(specs, order, exact), b = evaluate(specs, shuffled, exact);
  ASSERT_GT(a.pairs, 1000) << "too few contacts to prove anything";
  EXPECT_EQ(a.by_id, b.by_id) << "exact sums depend on the order";
  // The default sums: the order shows in some particle's last bits (the check above can
  // fail), and the exact sums agree with them to rounding.
  const Sums c = evaluate(specs, order, std::nullopt), d = evaluate(specs, shuffled, std::nullopt);
  EXPECT_NE(c.by_id, d.by_id);
  for (const auto& [id, sums] : a.by_id) {
    const auto& [force, torque] = sums;
    EXPECT_LE((force - c.by_id.at(id).first).norm(), 1e-9 * c.by_id.at(id).first.norm()) << id;
    EXPECT_LE((torque - c.by_id.at(id).second).norm(), 1e-12 + 1e-9 * c.by_id.at(id).second.norm())
        << id;
  }
}

// A pair driven together at 10 km/s: its damping force is beyond any stable run's, and the
// exact sums' limit; the run stops naming both particles.
TEST(ExactPairSums, ATermBeyondTheLimitStopsTheRunNamingThePair) {
  std::vector<ParticleSpec> specs(2);
  for (int k = 0; k < 2; ++k) {
    specs[k].id = 40 + static_cast<std::uint64_t>(k);
    specs[k].radius_m = 1e-3;
    specs[k].density_kg_m3 = 2500;
    specs[k].position = Vec3(0.01 + 1.9e-3 * k, 0.01, 0.01);
    specs[k].velocity = Vec3(k == 0 ? 1e4 : -1e4, 0, 0);
  }
  try {
    evaluate(specs, {0, 1}, ExactPairSums::for_law(bead_pair(), 1e-3));
    FAIL() << "no error";
  } catch (const RunError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("particles 40 and 41"), std::string::npos) << what;
    EXPECT_NE(what.find("exact-sum limit"), std::string::npos) << what;
  }
  EXPECT_NO_THROW(evaluate(specs, {0, 1}, std::nullopt)) << "default mode has no such limit";
}

}  // namespace
}  // namespace grainflow
