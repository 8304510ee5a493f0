// Restarts from a checkpoint: in reproducible mode a restarted run is bit-identical to the
// uninterrupted one, on the same or another number of ranks, and a restart carries every
// particle with its layer, integrator state and contact history; with rolling resistance too
// (a second spring per contact).
#include <gtest/gtest.h>
#include <mpi.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <map>
#include <numeric>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "engine/case_reader.hpp"
#include "engine/checkpoint.hpp"
#include "engine/checkpoint_writer.hpp"
#include "engine/communicator.hpp"
#include "engine/errors.hpp"
#include "engine/particle_generator.hpp"
#include "engine/simulation.hpp"

namespace grainflow {
namespace {

constexpr int kStepsBefore = 730;  // not a multiple of the re-sort or load-check intervals
constexpr int kStepsAfter = 520;

CaseConfig bed_case(bool rolling = false) {
  CaseConfig c = read_case_file(GRAINFLOW_TEST_DATA "/mpi_cases/settling_bed.toml");
  c.decomposition.mode = DecompositionMode::kDynamic;
  c.decomposition.reproducible = true;
  c.decomposition.threshold_percent = 1;  // planes move again and again
  c.decomposition.check_interval_steps = 50;
  if (rolling) {
    c.contacts.rolling = RollingModel::kEpsd2;
    c.contacts.rolling_friction = 0.05;
    c.contacts.wall_rolling_friction = 0.1;
  }
  return c;
}

// Random velocities and spins so that contacts (and springs) form at once.
std::vector<ParticleSpec> share_of(const CaseConfig& c, MPI_Comm comm) {
  std::vector<ParticleSpec> all = generate_particles(c);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> v(-0.3, 0.3), w(-50, 50);
  for (ParticleSpec& p : all) {
    p.velocity = Vec3(v(rng), v(rng), v(rng));
    p.angular_velocity = Vec3(w(rng), w(rng), w(rng));
  }
  return round_robin_share(all, comm);
}

// One particle's whole state as bytes: id, layer, sizes, every derivative, and its springs
// sorted by partner, so that two states compare with ==.
std::vector<std::byte> particle_bytes(const ParticleStore& p, std::size_t i) {
  std::vector<std::byte> out;
  const auto put = [&out](const void* data, std::size_t n) {
    const auto* b = static_cast<const std::byte*>(data);
    out.insert(out.end(), b, b + n);
  };
  put(&p.id[i], sizeof p.id[i]);
  put(&p.layer[i], sizeof p.layer[i]);
  put(&p.radius[i], sizeof p.radius[i]);
  for (const auto* f : {&p.x, &p.v, &p.a, &p.x3, &p.x4, &p.x5, &p.w, &p.dw, &p.w3, &p.w4, &p.w5})
    put((*f)[i].data(), 3 * sizeof(double));
  // Each entry's springs: the tangential one, then the rolling one if the case has it.
  const auto width = static_cast<std::size_t>(p.history.width());
  std::vector<std::pair<std::uint64_t, std::vector<Vec3>>> springs;
  for (std::size_t k = 0; k < static_cast<std::size_t>(p.history.count(i)); ++k) {
    const auto all = p.history.springs(i);
    springs.emplace_back(p.history.partners(i)[k],
                         std::vector<Vec3>(all.begin() + k * width, all.begin() + (k + 1) * width));
  }
  std::sort(springs.begin(), springs.end(),
            [](const auto& a, const auto& b) { return a.first < b.first; });
  for (const auto& [partner, entry] : springs) {
    put(&partner, sizeof partner);
    for (const Vec3& spring : entry) put(spring.data(), 3 * sizeof(double));
  }
  return out;
}

/// Every particle's state by id, gathered on comm's rank 0 (empty elsewhere).
using State = std::map<std::uint64_t, std::vector<std::byte>>;

State gather_state(const ParticleStore& p, MPI_Comm comm) {
  std::vector<std::byte> mine;
  std::vector<int> sizes;
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    std::vector<std::byte> b = particle_bytes(p, i);
    sizes.push_back(static_cast<int>(b.size()));
    mine.insert(mine.end(), b.begin(), b.end());
  }
  const int size = size_of(comm);
  const int n = static_cast<int>(sizes.size()), bytes = static_cast<int>(mine.size());
  std::vector<int> counts(size), byte_counts(size), offsets(size), byte_offsets(size);
  MPI_Gather(&n, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, comm);
  MPI_Gather(&bytes, 1, MPI_INT, byte_counts.data(), 1, MPI_INT, 0, comm);
  std::exclusive_scan(counts.begin(), counts.end(), offsets.begin(), 0);
  std::exclusive_scan(byte_counts.begin(), byte_counts.end(), byte_offsets.begin(), 0);
  const bool root = rank_of(comm) == 0;
  std::vector<int> all_sizes(root ? offsets.back() + counts.back() : 0);
  std::vector<std::byte> all(root ? byte_offsets.back() + byte_counts.back() : 0);
  MPI_Gatherv(sizes.data(), n, MPI_INT, all_sizes.data(), counts.data(), offsets.data(), MPI_INT, 0,
              comm);
  MPI_Gatherv(mine.data(), bytes, MPI_BYTE, all.data(), byte_counts.data(), byte_offsets.data(),
              MPI_BYTE, 0, comm);
  State state;
  std::size_t at = 0;
  for (const int s : all_sizes) {
    std::uint64_t id = 0;
    std::memcpy(&id, all.data() + at, sizeof id);
    const bool fresh =
        state
            .emplace(id, std::vector<std::byte>(all.begin() + static_cast<std::ptrdiff_t>(at),
                                                all.begin() + static_cast<std::ptrdiff_t>(at + s)))
            .second;
    EXPECT_TRUE(fresh) << "particle " << id << " is held twice";
    at += static_cast<std::size_t>(s);
  }
  return state;
}

// The first particle whose state differs, for the failure message.
std::string first_difference(const State& a, const State& b) {
  if (a.size() != b.size())
    return std::to_string(a.size()) + " against " + std::to_string(b.size()) + " particles";
  for (const auto& [id, bytes] : a) {
    const auto it = b.find(id);
    if (it == b.end()) return "particle " + std::to_string(id) + " is missing";
    if (it->second != bytes) return "particle " + std::to_string(id) + " differs";
  }
  return "none";
}

// A path every rank agrees on.
std::filesystem::path shared_path(const std::string& name) {
  int id = rank_of(MPI_COMM_WORLD) == 0 ? static_cast<int>(getpid()) : 0;
  MPI_Bcast(&id, 1, MPI_INT, 0, MPI_COMM_WORLD);
  return std::filesystem::temp_directory_path() / (name + "-" + std::to_string(id) + ".h5");
}

// The first `ranks` ranks of the world, or MPI_COMM_NULL on the others.
MPI_Comm first_ranks(int ranks) {
  MPI_Comm sub = MPI_COMM_NULL;
  const int rank = rank_of(MPI_COMM_WORLD);
  MPI_Comm_split(MPI_COMM_WORLD, rank < ranks ? 0 : MPI_UNDEFINED, rank, &sub);
  return sub;
}

struct Saved {
  State at_checkpoint;  // on world rank 0
  State at_end;         // the uninterrupted run's, on world rank 0
};

// Runs the bed on the whole world, saving a checkpoint after kStepsBefore steps, and on to the
// end without interruption.
Saved run_uninterrupted(const CaseConfig& c, const std::filesystem::path& file) {
  Simulation sim(c, share_of(c, MPI_COMM_WORLD), MPI_COMM_WORLD);
  for (int s = 0; s < kStepsBefore; ++s) sim.step();
  save_checkpoint(file, sim.view(), std::nullopt);
  Saved saved;
  saved.at_checkpoint = gather_state(sim.particles(), MPI_COMM_WORLD);
  for (int s = 0; s < kStepsAfter; ++s) sim.step();
  saved.at_end = gather_state(sim.particles(), MPI_COMM_WORLD);
  EXPECT_GT(sim.rebalances(), 0);
  return saved;
}

// One uninterrupted run of the bed (with or without rolling resistance), checkpointed, shared
// by the suite's tests.
template <bool kRolling>
class RestartOf : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    file_ = new std::filesystem::path(
        shared_path(kRolling ? "grainflow-restart-rolling" : "grainflow-restart"));
    saved_ = new Saved(run_uninterrupted(config(), *file_));
  }
  static CaseConfig config() { return bed_case(kRolling); }
  static void TearDownTestSuite() {
    MPI_Barrier(MPI_COMM_WORLD);
    if (rank_of(MPI_COMM_WORLD) == 0) std::filesystem::remove(*file_);
    delete file_;
    delete saved_;
  }
  // From the world's rank count down to 1: the restored state is the saved one, and the run
  // continued from it ends as the uninterrupted run did, bit for bit.
  static void expect_continues_bit_identically_on_every_rank_count(
      const CaseConfig& continued_under = config()) {
    const int world = size_of(MPI_COMM_WORLD);
    for (int ranks = world; ranks >= 1; --ranks) {
      SCOPED_TRACE(std::to_string(ranks) + " ranks continuing");
      MPI_Comm sub = first_ranks(ranks);
      if (sub != MPI_COMM_NULL) {
        ParticleStore locals;
        const CheckpointMeta meta = read_checkpoint(*file_, locals, sub);
        EXPECT_EQ(locals.history.width(), kRolling ? 2 : 1);
        Simulation sim(continued_under, std::move(locals), SavedRun{meta.step, meta.max_radius_m},
                       sub);
        const State restored = gather_state(sim.particles(), sub);
        for (int s = 0; s < kStepsAfter; ++s) sim.step();
        const State end = gather_state(sim.particles(), sub);
        if (rank_of(sub) == 0) {
          EXPECT_EQ(restored, saved_->at_checkpoint)
              << "first difference: " << first_difference(restored, saved_->at_checkpoint);
          EXPECT_EQ(end.size(), 2000u);
          EXPECT_EQ(end, saved_->at_end)
              << "first difference: " << first_difference(end, saved_->at_end);
        }
        MPI_Comm_free(&sub);
      }
      MPI_Barrier(MPI_COMM_WORLD);
    }
  }
  static std::filesystem::path* file_;
  static Saved* saved_;
};
template <bool kRolling>
std::filesystem::path* RestartOf<kRolling>::file_ = nullptr;
template <bool kRolling>
Saved* RestartOf<kRolling>::saved_ = nullptr;
using Restart = RestartOf<false>;

// Every rank count from the world's down to 1: the same count and others.
TEST_F(Restart, RestoresEveryParticleWithLayerStateAndHistoryOnAnyRankCount) {
  const int world = size_of(MPI_COMM_WORLD);
  if (rank_of(MPI_COMM_WORLD) == 0) {
    EXPECT_EQ(saved_->at_checkpoint.size(), 2000u);
  }
  for (int ranks = world; ranks >= 1; --ranks) {
    SCOPED_TRACE(std::to_string(ranks) + " ranks reading");
    MPI_Comm sub = first_ranks(ranks);
    if (sub != MPI_COMM_NULL) {
      ParticleStore locals;
      const CheckpointMeta meta = read_checkpoint(*file_, locals, sub);
      Simulation sim(config(), std::move(locals), SavedRun{meta.step, meta.max_radius_m}, sub);
      EXPECT_EQ(sim.step_count(), kStepsBefore);
      const State restored = gather_state(sim.particles(), sub);
      if (rank_of(sub) == 0) {
        EXPECT_EQ(restored, saved_->at_checkpoint)
            << "first difference: " << first_difference(restored, saved_->at_checkpoint);
      }
      MPI_Comm_free(&sub);
    }
    MPI_Barrier(MPI_COMM_WORLD);
  }
}

TEST_F(Restart, ContinuesBitIdenticallyToTheUninterruptedRunOnAnyRankCount) {
  expect_continues_bit_identically_on_every_rank_count();
}

// A restart adds no particles, so it keeps the contact grid its run was sized for: under a case
// whose particles.diameter_max is twice the saved run's, which alone would double the contact
// cells and make the exact sums' grid four times coarser, it still continues bit for bit.
TEST_F(Restart, KeepsTheSavedRunsGridUnderAnotherDiameterMax) {
  CaseConfig larger = config();
  larger.particles.diameter_max_m *= 2;
  expect_continues_bit_identically_on_every_rank_count(larger);
}

// The uninterrupted run really changed the state after the checkpoint, so the comparison above
// is not of two copies of the saved state.
TEST_F(Restart, TheStateMovesAfterTheCheckpoint) {
  if (rank_of(MPI_COMM_WORLD) != 0) return;
  std::size_t changed = 0;
  for (const auto& [id, bytes] : saved_->at_end) changed += saved_->at_checkpoint.at(id) != bytes;
  EXPECT_EQ(changed, saved_->at_end.size());
}

// Evaluating the forces of the saved state again, as a fresh start does, advances the springs
// and accelerations: a restart that did so would not be the uninterrupted run.
TEST_F(Restart, AFreshStartFromTheSavedStateWouldDiffer) {
  ParticleStore locals;
  const CheckpointMeta meta = read_checkpoint(*file_, locals, MPI_COMM_WORLD);
  std::vector<ParticleSpec> specs;
  for (std::size_t i = 0; i < locals.n_local(); ++i) {
    ParticleSpec p;
    p.id = locals.id[i];
    p.radius_m = locals.radius[i];
    p.density_kg_m3 = config().particle_material.density_kg_m3;
    p.position = locals.x[i];
    p.velocity = locals.v[i];
    p.angular_velocity = locals.w[i];
    p.layer = locals.layer[i];
    specs.push_back(p);
  }
  Simulation fresh(config(), specs, MPI_COMM_WORLD);
  for (int s = 0; s < kStepsAfter; ++s) fresh.step();
  const State end = gather_state(fresh.particles(), MPI_COMM_WORLD);
  (void)meta;
  if (rank_of(MPI_COMM_WORLD) == 0) {
    EXPECT_NE(end, saved_->at_end);
  }
}

// The same bed with rolling resistance: each contact carries a rolling spring through the
// list's slots, migration, ghosts, re-sorts, the checkpoint's contacts/rolling and the restart.
using RestartRolling = RestartOf<true>;

TEST_F(RestartRolling, ContinuesBitIdenticallyWithItsRollingSpringsOnAnyRankCount) {
  expect_continues_bit_identically_on_every_rank_count();
}

// The rolling springs are really in use (not all zero), so the comparison above covers them, and
// the checkpoint cannot continue a case without rolling resistance.
TEST_F(RestartRolling, TheRollingSpringsCarryTorqueAndTheirModelIsRequired) {
  ParticleStore locals;
  const CheckpointMeta meta = read_checkpoint(*file_, locals, MPI_COMM_WORLD);
  double largest = 0;
  for (std::size_t i = 0; i < locals.n_local(); ++i) {
    const auto springs = locals.history.springs(i);
    for (std::size_t k = 1; k < springs.size(); k += 2)
      largest = std::max(largest, springs[k].norm());
  }
  MPI_Allreduce(MPI_IN_PLACE, &largest, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_GT(largest, 0) << "every rolling spring is zero";
  EXPECT_THROW(require_compatible(*file_, meta, bed_case(false)), InputError);
  EXPECT_NO_THROW(require_compatible(*file_, meta, bed_case(true)));
}

}  // namespace
}  // namespace grainflow
