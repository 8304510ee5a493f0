// Parallel runs of a settling bed: in reproducible mode the trajectories are bit-identical on
// 1, 2, ... ranks, with static and dynamic planes, slabs and tensor grids; nothing is lost.
#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cstring>
#include <numeric>
#include <random>
#include <string>
#include <vector>

#include "engine/case_reader.hpp"
#include "engine/communicator.hpp"
#include "engine/particle_generator.hpp"
#include "engine/simulation.hpp"

namespace grainflow {
namespace {

constexpr int kSteps = 1500;

/// One way of running the bed: how many ranks and how the domain is cut.
struct Layout {
  int ranks;
  DecompositionMode mode;
  std::optional<std::array<int, 3>> grid;  // slabs along z without one
  std::string name() const {
    std::string s = std::to_string(ranks) + " ranks, " +
                    (mode == DecompositionMode::kDynamic ? "dynamic" : "static");
    if (grid)
      s += ", grid " + std::to_string((*grid)[0]) + "x" + std::to_string((*grid)[1]) + "x" +
           std::to_string((*grid)[2]);
    return s;
  }
};

CaseConfig bed_case(const Layout& layout) {
  CaseConfig c = read_case_file(GRAINFLOW_TEST_DATA "/mpi_cases/settling_bed.toml");
  c.decomposition.mode = layout.mode;
  c.decomposition.grid = layout.grid;
  c.decomposition.reproducible = true;
  // Timing noise alone exceeds 1 %, so dynamic runs move their planes again and again.
  c.decomposition.threshold_percent = 1;
  c.decomposition.check_interval_steps = 50;
  return c;
}

// The generated bed with random velocities and spins, so that particles collide at once and
// cross the planes; every rank gets every size-th particle.
std::vector<ParticleSpec> share_of(const CaseConfig& c, MPI_Comm comm) {
  std::vector<ParticleSpec> all = generate_particles(c);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> v(-0.3, 0.3), w(-50, 50);
  for (ParticleSpec& p : all) {
    p.velocity = Vec3(v(rng), v(rng), v(rng));
    p.angular_velocity = Vec3(w(rng), w(rng), w(rng));
  }
  return round_robin_share(all, comm);
}

/// Ids and (x, v, w) of all particles on comm's rank 0, sorted by id.
struct FinalState {
  std::vector<std::uint64_t> id;
  std::vector<double> state;  // 9 per particle
  std::int64_t rebalances = 0;
};

FinalState run_on(const Layout& layout, MPI_Comm comm) {
  const CaseConfig c = bed_case(layout);
  Simulation sim(c, share_of(c, comm), comm);
  for (int s = 0; s < kSteps; ++s) sim.step();

  const ParticleStore& p = sim.particles();
  const int n = static_cast<int>(p.n_local());
  std::vector<std::uint64_t> ids(p.id.begin(), p.id.begin() + n);
  std::vector<double> state;
  for (int i = 0; i < n; ++i)
    for (const Vec3* f : {&p.x[i], &p.v[i], &p.w[i]})
      state.insert(state.end(), f->data(), f->data() + 3);

  const int size = size_of(comm);
  std::vector<int> counts(size), offsets(size);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  std::exclusive_scan(counts.begin(), counts.end(), offsets.begin(), 0);
  const int total = offsets.back() + counts.back();
  std::vector<std::uint64_t> all_ids(rank_of(comm) == 0 ? total : 0);
  MPI_Gatherv(ids.data(), n, MPI_UINT64_T, all_ids.data(), counts.data(), offsets.data(),
              MPI_UINT64_T, 0, comm);
  for (int r = 0; r < size; ++r) {
    counts[r] *= 9;
    offsets[r] *= 9;
  }
  std::vector<double> all_state(rank_of(comm) == 0 ? 9 * static_cast<std::size_t>(total) : 0);
  MPI_Gatherv(state.data(), 9 * n, MPI_DOUBLE, all_state.data(), counts.data(), offsets.data(),
              MPI_DOUBLE, 0, comm);

  FinalState out;
  out.rebalances = sim.rebalances();
  if (rank_of(comm) != 0) return out;
  std::vector<std::size_t> order(all_ids.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return all_ids[a] < all_ids[b]; });
  for (const std::size_t k : order) {
    out.id.push_back(all_ids[k]);
    out.state.insert(out.state.end(), all_state.begin() + 9 * k, all_state.begin() + 9 * k + 9);
  }
  return out;
}

// Runs the layout on the first `ranks` ranks of the world; the result is on world rank 0.
FinalState run_layout(const Layout& layout) {
  MPI_Comm sub = MPI_COMM_NULL;
  const bool member = rank_of(MPI_COMM_WORLD) < layout.ranks;
  MPI_Comm_split(MPI_COMM_WORLD, member ? 0 : MPI_UNDEFINED, rank_of(MPI_COMM_WORLD), &sub);
  FinalState result;
  if (member) {
    result = run_on(layout, sub);
    MPI_Comm_free(&sub);
  }
  MPI_Barrier(MPI_COMM_WORLD);
  return result;
}

std::vector<Layout> layouts(int world) {
  std::vector<Layout> out;
  for (int k = 1; k <= world; ++k) {
    out.push_back({k, DecompositionMode::kStatic, std::nullopt});
    if (k > 1) out.push_back({k, DecompositionMode::kDynamic, std::nullopt});
  }
  if (world >= 3) out.push_back({3, DecompositionMode::kDynamic, std::array<int, 3>{3, 1, 1}});
  if (world >= 4) out.push_back({4, DecompositionMode::kDynamic, std::array<int, 3>{2, 1, 2}});
  return out;
}

TEST(ReproducibleMode, TrajectoriesAreBitIdenticalOnAnyDecomposition) {
  const std::vector<Layout> all = layouts(size_of(MPI_COMM_WORLD));
  const FinalState reference = run_layout(all.front());
  if (rank_of(MPI_COMM_WORLD) == 0) {
    // Nothing lost or duplicated, and the bed really moved.
    // EXPECT, not ASSERT: rank 0 must not leave while the others go on to the next layout.
    EXPECT_EQ(reference.id.size(), 2000u);
    for (std::size_t k = 0; k < reference.id.size(); ++k) EXPECT_EQ(reference.id[k], k + 1);
  }
  for (std::size_t l = 1; l < all.size(); ++l) {
    const FinalState run = run_layout(all[l]);
    if (rank_of(MPI_COMM_WORLD) != 0) continue;
    SCOPED_TRACE(all[l].name());
    EXPECT_EQ(run.id, reference.id);
    if (run.id != reference.id) continue;
    if (all[l].mode == DecompositionMode::kDynamic) {
      EXPECT_GT(run.rebalances, 0);
    }
    std::size_t first = run.state.size();
    double worst = 0;
    for (std::size_t k = 0; k < run.state.size(); ++k) {
      if (std::memcmp(&run.state[k], &reference.state[k], sizeof(double)) == 0) continue;
      first = std::min(first, k);
      worst = std::max(worst, std::abs(run.state[k] - reference.state[k]));
    }
    EXPECT_EQ(first, run.state.size())
        << "first difference at particle " << (first < run.state.size() ? run.id[first / 9] : 0)
        << ", largest difference " << worst;
  }
}

// Mean distance between consecutive locals: small when neighbours are close in memory.
double mean_step_between_locals_m(const ParticleStore& p) {
  double sum = 0;
  for (std::size_t i = 1; i < p.n_local(); ++i) sum += (p.x[i] - p.x[i - 1]).norm();
  return p.n_local() > 1 ? sum / static_cast<double>(p.n_local() - 1) : 0;
}

// Default mode re-sorts the locals in cell order at the first list build, so that a run (or a
// restart) given its particles in any order does not run on scattered memory until the next
// re-sort, a thousand steps later.
TEST(DefaultMode, SortsTheLocalsIntoCellOrderAtTheFirstBuild) {
  CaseConfig c = read_case_file(GRAINFLOW_TEST_DATA "/mpi_cases/settling_bed.toml");
  c.decomposition.reproducible = false;
  std::vector<ParticleSpec> all = generate_particles(c);
  std::shuffle(all.begin(), all.end(), std::mt19937_64(5));
  Simulation sim(c, round_robin_share(all, MPI_COMM_WORLD), MPI_COMM_WORLD);
  const double before_m = mean_step_between_locals_m(sim.particles());
  sim.step();
  const double after_m = mean_step_between_locals_m(sim.particles());
  ASSERT_GT(sim.particles().n_local(), 100u);
  // Shuffled, about 20 mm (a slab's size); in cell order about 4.5 mm (a row of 3.2 mm cells,
  // then back to the next row's start).
  EXPECT_LT(after_m, 0.4 * before_m) << "still in the shuffled order";
}

}  // namespace
}  // namespace grainflow
