#pragma once
// The validated content of a case file (TOML, SI units); see docs/case_file.md for the keys.
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "engine/vec3.hpp"

namespace grainflow {

/// Elastic and frictional properties of one material.
struct MaterialConfig {
  double youngs_modulus_pa = 0;
  double poisson_ratio = 0;
  double density_kg_m3 = 0;
  double restitution = 0;  ///< normal coefficient of restitution, in (0, 1]
  double friction = 0;     ///< Coulomb friction coefficient, >= 0
};

enum class IntegratorKind { kGear5, kVelocityVerlet };

/// How the tangential spring of a contact is stored and advanced (docs/theory.md, "Tangential
/// models"). The one Vec3 of history per contact holds a displacement (m) for kHistory and
/// kMindlinRescale, and the elastic tangential force (N) for the two *Force models.
enum class TangentialModel {
  kHistory,              ///< total form F = -k_t(a) xi (LIGGGHTS tangential history)
  kMindlinForce,         ///< incremental dF = -k_t(a) v_t dt (LAMMPS mindlin/force)
  kMindlinRescale,       ///< total form, xi scaled by a/a_old on unloading (LAMMPS mindlin_rescale)
  kMindlinRescaleForce,  ///< incremental, F scaled by a/a_old on unloading (mindlin_rescale/force)
};

/// Rolling resistance of every contact (docs/theory.md, "Rolling resistance"). With kEpsd2 each
/// contact keeps a second Vec3 of history, the rolling spring's torque (N m).
enum class RollingModel {
  kNone,   ///< no rolling torque (the default; the benchmarks have none)
  kEpsd2,  ///< elastic-plastic spring (LIGGGHTS rolling_friction epsd2)
};

/// The contact laws' choices that are not properties of one material.
struct ContactsConfig {
  TangentialModel tangential = TangentialModel::kHistory;
  RollingModel rolling = RollingModel::kNone;
  double rolling_friction = 0;  ///< mu_r of the particle-particle pair (kEpsd2 only)
  /// Particle–wall pair; absent: the mean of materials.particle and materials.wall.
  std::optional<double> wall_restitution;
  std::optional<double> wall_friction;
  /// Particle–wall mu_r; absent: rolling_friction.
  std::optional<double> wall_rolling_friction;
};

/// Vec3s of history each contact keeps: the tangential spring, and the rolling spring if any.
inline int history_width(const ContactsConfig& c) {
  return c.rolling == RollingModel::kNone ? 1 : 2;
}

/// A finite planar convex polygon wall; `remove_at_s` makes it a gate that vanishes then.
struct WallConfig {
  std::string name;
  std::vector<Vec3> vertices;  ///< in order around the polygon, at least 3, coplanar
  std::optional<double> remove_at_s;
};

/// Where the initial particles come from: a jittered cubic lattice inside a box (lowest sites
/// first), a LAMMPS data file, or the peers' gen_init.py lattice in the reference hopper.
enum class ParticleSource { kLattice, kFile, kReferenceHopper };

/// The initial particles. Region, lattice, jitter, velocities and seed are the lattice's only
/// (a data file gives each particle's velocities in its Velocities section).
struct ParticleSourceConfig {
  ParticleSource source = ParticleSource::kLattice;
  std::string data_file;  ///< resolved path, for ParticleSource::kFile
  /// A file's deepest overlap allowed, as a fraction of the pair's smaller radius.
  double max_initial_overlap = 0.05;
  std::int64_t count = 0;
  double diameter_min_m = 0;
  double diameter_max_m = 0;
  Vec3 region_min = Vec3::Zero();
  Vec3 region_max = Vec3::Zero();
  double lattice_spacing_m = 0;  ///< must exceed diameter_max_m + 2 * jitter_m
  double jitter_m = 0;
  Vec3 initial_velocity = Vec3::Zero();          ///< m/s, every lattice particle
  Vec3 initial_angular_velocity = Vec3::Zero();  ///< rad/s, every lattice particle
  std::uint64_t seed = 0;
  int layers = 1;  ///< layers by initial height (by settled height with filling), for colouring
};

/// Filling by simulation: the gate stays closed until the bed has settled, then layers are
/// assigned by height, the filled state is saved, and the gate opens.
struct FillingConfig {
  double settled_kinetic_energy_j = 0;  ///< settled once the total KE is below and falling
  double check_interval_s = 0;          ///< simulated seconds between KE checks
  double max_time_s = 0;                ///< not settled by then: the run stops with an error
  std::string gate;                     ///< wall name (or prefix of name.*) removed when settled
  double open_delay_s = 0;              ///< from settling to the gate's opening
  double discharge_time_s = 0;          ///< from the gate's opening to the end of the run
};

/// Output cadences.
struct OutputConfig {
  double progress_interval_s = 0;               ///< simulated seconds between progress lines
  double diagnostics_interval_s = 0;            ///< simulated seconds between diagnostics.csv rows
  std::optional<double> checkpoint_interval_s;  ///< simulated s between checkpoint.h5 writes
  /// Keep the newest K checkpoints, numbered by step (checkpoint-STEP.h5); absent: one file,
  /// checkpoint.h5, rewritten.
  std::optional<int> checkpoint_keep;
};

/// Static planes, or planes moved when the measured load is out of balance.
enum class DecompositionMode { kStatic, kDynamic };
/// What a particle costs when planes are placed: the measured time per particle of its rank
/// (the paper), or a cost per particle and per contact fitted online to the measured times.
enum class LoadCost { kTime, kContacts };

/// How the domain is split over the ranks and kept in balance.
struct DecompositionConfig {
  DecompositionMode mode = DecompositionMode::kDynamic;
  int slab_axis = 2;                       ///< slabs along this axis (0 x, 1 y, 2 z) without grid
  std::optional<std::array<int, 3>> grid;  ///< ranks along x, y, z; the product is the rank count
  double threshold_percent = 10;           ///< rebalance when a load differs from the mean by more
  int check_interval_steps = 100;          ///< steps between load measurements
  LoadCost cost = LoadCost::kTime;
  bool reproducible = false;  ///< bit-identical trajectories on any number of ranks
};

/// The orifice's shape, for Beverloo's prediction.
enum class OrificeShape { kSquare, kCircle };

/// Discharge measurement through a horizontal plane (the orifice's), and Beverloo's prediction.
struct DischargeConfig {
  double plane_z_m = 0;  ///< height of the orifice plane
  OrificeShape orifice_shape = OrificeShape::kSquare;
  double orifice_size_m = 0;      ///< side of a square orifice or diameter of a circular one
  double interval_s = 0;          ///< simulated seconds between discharge.csv rows
  double packing_fraction = 0.6;  ///< bulk density / particle density, for Beverloo
};

/// In-situ visualisation through ParaView Catalyst (insitu/): which pipelines, how often.
/// The engine only carries it; a build without the in-situ layer runs such a case with a note.
struct InsituConfig {
  /// Built-in pipeline names ("layers", "decomposition", "extracts") or paths of the user's
  /// Catalyst scripts (*.py, resolved relative to the case file).
  std::vector<std::string> pipelines;
  std::optional<double> interval_s;            ///< simulated seconds between Catalyst calls
  std::optional<std::int64_t> interval_steps;  ///< or steps; exactly one of the two is set
  std::array<int, 2> image_size{1280, 720};    ///< pixels, width and height, for rendered images
  /// Extra calls at these simulated seconds after the gate opens, ascending (the paper's
  /// snapshots: 0.2, 0.7, 1.2 s), each at the first step at or after it; needs [filling].
  std::vector<double> times_after_opening_s;
};

/// The [neighbours] table: the Verlet list's skin.
struct NeighbourConfig {
  std::optional<double> skin_m;  ///< absent: kDefaultSkinFraction of the largest diameter
};
/// The default skin as a fraction of the largest diameter: 1.06 mm for the reference hopper,
/// the fastest of 0.35-2 mm on its 20k discharge window (docs/performance.md).
inline constexpr double kDefaultSkinFraction = 0.45;

struct CaseConfig {
  std::string source_path;  ///< the file it was read from, for messages
  std::string name;

  double time_step_s = 0;
  double end_time_s = 0;  ///< with filling: the latest possible end, max_time + delay + discharge
  IntegratorKind integrator = IntegratorKind::kGear5;
  bool allow_large_time_step = false;  ///< accept dt above the Rayleigh bound

  Vec3 domain_min = Vec3::Zero();
  Vec3 domain_max = Vec3::Zero();
  Vec3 gravity = Vec3::Zero();

  MaterialConfig particle_material;
  MaterialConfig wall_material;
  ContactsConfig contacts;

  ParticleSourceConfig particles;
  std::vector<WallConfig> walls;
  OutputConfig output;
  DecompositionConfig decomposition;
  NeighbourConfig neighbours;
  std::optional<DischargeConfig> discharge;  ///< absent: no discharge measurement
  std::optional<FillingConfig> filling;      ///< absent: time.end and fixed gate times
  std::optional<InsituConfig> insitu;        ///< absent: no in-situ visualisation
};

}  // namespace grainflow
