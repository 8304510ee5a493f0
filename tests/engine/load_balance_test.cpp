// Load balancing: the cost fit on known data, and a skewed packing that dynamic planes even out
// while static ones do not (a measured cost: thread CPU time).
#include "engine/load_balance.hpp"

#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstdio>
#include <random>
#include <vector>

#include "engine/simulation.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

LoadWindow window(double particles, double contacts, double seconds, std::int64_t steps = 10) {
  const double s = static_cast<double>(steps);
  return {seconds * s, particles * s, contacts * s, steps};
}

TEST(CostFit, RecoversCostsPerParticleAndPerContact) {
  const double a = 2e-7, b = 5e-8;
  std::vector<LoadWindow> w;
  for (const auto& [n, c] : {std::pair{1000.0, 500.0}, {1000.0, 3000.0}, {400.0, 2500.0}})
    w.push_back(window(n, c, a * n + b * c));
  const CostFit fit = fit_cost(w);
  EXPECT_NEAR(fit.per_particle_s, a, 1e-12);
  EXPECT_NEAR(fit.per_contact_s, b, 1e-12);
}

TEST(CostFit, ContactsProportionalToParticlesGiveACostPerParticle) {
  std::vector<LoadWindow> w{window(1000, 3000, 1e-3), window(2000, 6000, 2e-3)};
  const CostFit fit = fit_cost(w);
  EXPECT_NEAR(fit.per_particle_s, 1e-6, 1e-15);
  EXPECT_EQ(fit.per_contact_s, 0);
}

TEST(CostFit, NeverReturnsANegativeCost) {
  // Times that fall as contacts rise: a negative contact cost fits best, which is no cost.
  std::vector<LoadWindow> w{window(1000, 0, 2e-3), window(1000, 3000, 1e-3),
                            window(2000, 500, 4e-3)};
  const CostFit fit = fit_cost(w);
  EXPECT_GE(fit.per_particle_s, 0);
  EXPECT_GE(fit.per_contact_s, 0);
  EXPECT_GT(fit.per_particle_s + fit.per_contact_s, 0);
}

constexpr double kDiameter = 2.2e-3;
constexpr double kDenseSpacing = 0.98 * kDiameter;  // 2 % overlap: every neighbour touches
constexpr int kDenseSide = 8, kDenseLayers = 12;    // tall: many layers per box

// The six walls of a closed box that holds the dense block pressed together, as tight on it as
// its spheres are on each other, so the block keeps its contacts instead of springing apart.
std::vector<WallConfig> dense_block_walls() {
  const double gap = 0.5 * kDenseSpacing;
  const Vec3 lo = Vec3::Constant(-gap);
  const Vec3 hi = Vec3((kDenseSide - 1) * kDenseSpacing, (kDenseSide - 1) * kDenseSpacing,
                       (kDenseLayers - 1) * kDenseSpacing) +
                  Vec3::Constant(gap);
  std::vector<WallConfig> walls;
  for (int axis = 0; axis < 3; ++axis) {
    const int u = (axis + 1) % 3, w = (axis + 2) % 3;
    for (const double at : {lo[axis], hi[axis]}) {
      std::vector<Vec3> quad(4, Vec3::Constant(at));
      const double corners[4][2] = {{lo[u], lo[w]}, {hi[u], lo[w]}, {hi[u], hi[w]}, {lo[u], hi[w]}};
      for (int k = 0; k < 4; ++k) {
        quad[k][u] = corners[k][0];
        quad[k][w] = corners[k][1];
      }
      walls.push_back({"block" + std::to_string(walls.size()), quad, {}});
    }
  }
  return walls;
}

// A dense block of 768 touching spheres (three contacts each to evaluate, more at the walls)
// below a sparse cloud of 1280 free ones: an equal-count split gives the lowest ranks most of
// the work.
std::vector<ParticleSpec> skewed_packing(MPI_Comm comm) {
  const double d = kDiameter;
  std::vector<ParticleSpec> all;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> jitter(-0.02e-3, 0.02e-3);
  std::uint64_t id = 1;
  for (int k = 0; k < kDenseLayers; ++k)
    for (int j = 0; j < kDenseSide; ++j)
      for (int i = 0; i < kDenseSide; ++i)
        all.push_back(testing::sphere(
            id++, 0.5 * d,
            Vec3(i, j, k) * kDenseSpacing + Vec3(jitter(rng), jitter(rng), jitter(rng))));
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 10; ++i)
        all.push_back(
            testing::sphere(id++, 0.5 * d, Vec3(i, j, k) * 4e-3 + Vec3(0, 0, 0.035 + jitter(rng))));
  return round_robin_share(all, comm);
}

// The imbalance the balancer measured at each of its checks.
class ImbalanceRecorder : public Observer {
 public:
  explicit ImbalanceRecorder(int interval) : interval_(interval) {}
  void on_step(const SimulationView& v) override {
    if (v.step % interval_ == 0) samples.push_back(v.imbalance);
  }
  std::vector<double> samples;

 private:
  int interval_;
};

double median_of_last(std::vector<double> s, std::size_t n) {
  s.erase(s.begin(), s.end() - static_cast<std::ptrdiff_t>(std::min(n, s.size())));
  std::sort(s.begin(), s.end());
  return s[s.size() / 2];
}

// Thread CPU time over windows of 200 steps of ~0.5 ms varies by several percent when four
// ranks share two cores, and max / mean is biased upwards by that noise: hence a threshold of
// 30 %, well below the static imbalance (1.4 to 1.8) and well above the noise.
constexpr double kThresholdPercent = 30;

double settled_imbalance(DecompositionMode mode, LoadCost cost, std::int64_t* rebalances) {
  constexpr int kInterval = 200;
  CaseConfig c = testing::test_case(testing::test_material(0.5, 0.4), 5e-6);
  c.particles.diameter_max_m = kDiameter;
  c.walls = dense_block_walls();
  c.decomposition.mode = mode;
  c.decomposition.cost = cost;
  c.decomposition.threshold_percent = kThresholdPercent;
  c.decomposition.check_interval_steps = kInterval;
  Simulation sim(c, skewed_packing(MPI_COMM_WORLD), MPI_COMM_WORLD);
  ImbalanceRecorder recorder(kInterval);
  sim.add_observer(recorder);
  for (int s = 0; s < 25 * kInterval; ++s) sim.step();
  *rebalances = sim.rebalances();
  // The median of the last windows: one window can be off when the machine is busy.
  return median_of_last(recorder.samples, 9);
}

TEST(DynamicBalancing, EvensOutASkewedPackingThatStaticPlanesLeaveUneven) {
  int size = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &size);
  if (size < 2) GTEST_SKIP() << "needs at least 2 ranks";
  std::int64_t rebalances = 0;
  const double fixed = settled_imbalance(DecompositionMode::kStatic, LoadCost::kTime, &rebalances);
  EXPECT_EQ(rebalances, 0);
  const double limit = 1 + kThresholdPercent / 100;
  EXPECT_GT(fixed, limit) << "the packing is not skewed enough to test anything";
  const double by_time =
      settled_imbalance(DecompositionMode::kDynamic, LoadCost::kTime, &rebalances);
  EXPECT_GT(rebalances, 0);
  EXPECT_LT(by_time, limit) << "static imbalance was " << fixed;
  const double by_contacts =
      settled_imbalance(DecompositionMode::kDynamic, LoadCost::kContacts, &rebalances);
  EXPECT_GT(rebalances, 0);
  EXPECT_LT(by_contacts, limit) << "static imbalance was " << fixed;
  int rank = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  if (rank == 0)
    std::printf(
        "imbalance (max / mean compute time): static %.3f, dynamic by time %.3f, "
        "dynamic by contacts %.3f\n",
        fixed, by_time, by_contacts);
}

}  // namespace
}  // namespace grainflow
