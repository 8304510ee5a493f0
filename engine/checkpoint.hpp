#pragma once
// Checkpoints in parallel HDF5: every particle with its integrator state and contact history,
// the step, and the case parameters a restart must share. Written atomically, readable on any
// number of ranks. The layout is documented in docs/checkpoint.md.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/particle_store.hpp"

namespace grainflow {

/// Bumped whenever the file layout changes; other versions are refused, never guessed at.
inline constexpr int kCheckpointVersion = 5;
inline constexpr int kOldestReadableCheckpointVersion = 1;
/// Version 1 had no contact-model attributes: it is read as the tangential "history" model with
/// the particle-wall pair at the mean of the two materials, what grainflow then always ran.
inline constexpr int kFirstVersionWithContactModel = 2;
/// Versions 1 and 2 had no rolling resistance: they are read as rolling "none".
inline constexpr int kFirstVersionWithRolling = 3;
/// Versions 1 to 3 stored particles/mass and particles/inertia, after the radius. They are
/// derived from the radius and the density now, and not read: the checksum covers them as
/// derived, which are the values those versions stored, to the bit.
inline constexpr int kLastVersionWithStoredMass = 3;
/// Versions 1 to 4 had no max_radius_m: a restart from one sizes its grid from the case.
inline constexpr int kFirstVersionWithMaxRadius = 5;

/// The case values that the stored state depends on: a restart under different ones would
/// continue another simulation than the one that was saved.
struct CheckpointParameters {
  double time_step_s = 0;
  IntegratorKind integrator = IntegratorKind::kGear5;
  MaterialConfig particle_material;
  MaterialConfig wall_material;
  TangentialModel tangential = TangentialModel::kHistory;  ///< the springs' meaning depends on it
  double wall_pair_restitution = 0;                        ///< of the particle-wall pair in use
  double wall_pair_friction = 0;
  RollingModel rolling = RollingModel::kNone;  ///< with a rolling model, contacts/rolling exists
  double rolling_friction = 0;                 ///< mu_r of the particle-particle pair
  double wall_pair_rolling_friction = 0;
  Vec3 gravity = Vec3::Zero();
  Vec3 domain_min = Vec3::Zero();
  Vec3 domain_max = Vec3::Zero();
};

/// The case-file (and checkpoint) name of an integrator: "gear5" or "velocity_verlet".
const char* integrator_name(IntegratorKind kind);

/// The parameters of a case, as a checkpoint records them.
CheckpointParameters parameters_of(const CaseConfig& config);

/// What a checkpoint records besides the particles.
struct CheckpointMeta {
  int version = kCheckpointVersion;
  std::string case_name;
  std::int64_t step = 0;
  double time_s = 0;
  std::int64_t particle_count = 0;       ///< total over ranks; set by write_checkpoint
  int ranks = 0;                         ///< ranks that wrote it; set by write_checkpoint
  std::optional<double> settled_time_s;  ///< when filling ended (absent: not filled yet)
  /// The largest radius the run sized its contact cells, skin and exact sums for (absent in
  /// files before version 5); a restart keeps it (Simulation's SavedRun).
  std::optional<double> max_radius_m;
  CheckpointParameters parameters;
};

/// Collective. Writes the locals [0, n_local) of every rank, with `meta`, to `path`: first to
/// a temporary file beside it, renamed over `path` only once complete, so a reader never sees
/// a partial checkpoint. Throws RunError on every rank if any rank fails.
void write_checkpoint(const std::filesystem::path& path, CheckpointMeta meta,
                      const ParticleStore& store, MPI_Comm comm);

/// Collective. Reads a checkpoint into `store` (which must be empty): each rank receives a
/// contiguous share of the particles as locals, with every field and contact spring as
/// written. Throws InputError, the same on every rank and naming the file, when it is missing,
/// not a checkpoint, of another version, truncated or damaged (checksum); nothing is half-read.
CheckpointMeta read_checkpoint(const std::filesystem::path& path, ParticleStore& store,
                               MPI_Comm comm);

/// Throws InputError naming the checkpoint file and the first case key whose value differs
/// from the one the checkpoint was written with (e.g. time.step, materials.particle.friction).
void require_compatible(const std::filesystem::path& path, const CheckpointMeta& meta,
                        const CaseConfig& config);

}  // namespace grainflow
