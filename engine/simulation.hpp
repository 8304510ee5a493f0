#pragma once
// The time loop: predict; at a neighbour-list build migrate, rebalance, rebuild ghosts and the
// list, otherwise refresh the ghosts while the pairs without ghosts are evaluated; the pairs
// with ghosts; correct; observe.
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/cell_grid.hpp"
#include "engine/contact_forces.hpp"
#include "engine/decomposition.hpp"
#include "engine/exchange.hpp"
#include "engine/integrator.hpp"
#include "engine/load_balance.hpp"
#include "engine/memory_peak_sum.hpp"
#include "engine/neighbor_list.hpp"
#include "engine/observer.hpp"
#include "engine/particle_store.hpp"
#include "engine/phase_clock.hpp"
#include "engine/wall_index.hpp"
#include "engine/walls.hpp"

namespace grainflow {

/// Where a saved run stands: its step, and the largest radius it sized its contact grid for
/// (absent in checkpoints before version 5: then the case's, as at a start).
struct SavedRun {
  std::int64_t step = 0;
  std::optional<double> max_radius_m;
};

/// One rank's part of a simulation of a case: its box, its particles, the walls, the contact
/// grid and the integrator. Every rank constructs one and calls the same methods.
class Simulation {
 public:
  /// `particles` are this rank's share of the initial particles (any share: every particle on
  /// exactly one rank); the planes are placed for equal counts and particles sent to their
  /// owners. Collective. Throws InputError when the case's decomposition does not fit.
  Simulation(const CaseConfig& config, const std::vector<ParticleSpec>& particles, MPI_Comm comm);
  /// The same, freeing `particles` once they are in the store (before any message).
  Simulation(const CaseConfig& config, std::vector<ParticleSpec>&& particles, MPI_Comm comm);
  /// Continues a saved run: `locals` are this rank's share of a checkpoint's particles with
  /// their full integrator state and contact history, at `saved.step`. The initial force
  /// evaluation is skipped (re-evaluating would advance the springs of the saved state), and
  /// the contact grid keeps the saved run's size (a restart adds no particles, so the case's
  /// diameter_max no longer applies), so the run continues bit for bit as the uninterrupted
  /// one would in reproducible mode. Collective.
  Simulation(const CaseConfig& config, ParticleStore locals, SavedRun saved, MPI_Comm comm);
  // The force kernels hold references to the walls and the wall index inside.
  Simulation(const Simulation&) = delete;
  Simulation& operator=(const Simulation&) = delete;

  void add_observer(Observer& observer) { observers_.push_back(&observer); }

  /// Advances until the simulated time reaches end_time_s (to within half a step), then tells
  /// the observers the run has finished.
  void run_until(double end_time_s);
  /// Advances until end_time_s like run_until, without finishing (a phase of a longer run).
  /// Both return early, after the same step on every rank, once any rank was asked to stop.
  void advance_until(double end_time_s);
  /// Why every rank agreed to stop early (engine/stop_request.hpp): 0 while running on.
  int stop_request() const { return stop_; }
  /// Tells the observers the run has finished.
  void finish();
  /// Advances one step. Collective. Throws RunError naming the step and the particle when a
  /// particle leaves the domain or its state stops being finite; the other ranks then throw
  /// PeerFailure at the same step.
  void step();

  /// Collective: sets every particle's layer to its band among `layers` bands of equal height
  /// between the lowest and the highest particle centre (layer 0 at the bottom).
  void assign_layers_by_height(int layers);
  /// Makes the walls named `gate`, or `gate.*` (the faces of a box or STL wall), vanish at
  /// time at_s; returns how many walls that is.
  int schedule_gate_removal(const std::string& gate, double at_s);

  SimulationView view() const;
  std::int64_t step_count() const { return step_; }
  double time_s() const { return time_s_; }
  double time_step_s() const { return dt_s_; }
  const ParticleStore& particles() const { return store_; }
  const std::vector<PolygonWall>& walls() const { return walls_; }
  const Decomposition& decomposition() const { return decomposition_; }
  /// Width of a contact-grid cell, the halo's reach and the thinnest box: the largest
  /// diameter plus the skin, m.
  double cell_size_m() const { return cell_size_m_; }
  double skin_m() const { return list_.skin_m(); }
  /// Neighbour-list builds so far on this rank (the same on every rank).
  std::int64_t list_builds() const { return list_.builds(); }
  /// Heap bytes this rank holds for its particles, their contacts and the neighbour list.
  std::size_t memory_bytes() const;
  /// Collective: the largest sum over ranks of the anonymous memory sampled at one list build
  /// (or now), bytes: the run's peak, counting each particle once however the planes moved.
  double peak_total_anonymous_bytes();
  /// Writes the contact springs, which live in the neighbour list between builds, back into
  /// the particles' histories, so that particles().history is current (for checkpoints).
  void store_history() const;
  /// Sum over ranks of the kinetic energy of all particles, J.
  double kinetic_energy_j() const;
  /// Sum over ranks of the particle count.
  std::int64_t particle_count() const;
  std::int64_t rebalances() const { return balancer_.rebalances(); }
  /// Collective: max / mean compute time over ranks in the last complete load window (the
  /// current one if none has completed).
  double final_imbalance() { return balancer_.final_imbalance(); }
  /// This rank's wall time in each phase of the time loop so far.
  const PhaseClock& phase_clock() const { return clock_; }

  /// Steps between re-sorts of the locals in cell order (memory locality), at the first
  /// neighbour-list build after that many steps: LAMMPS' and LIGGGHTS' `atom_modify sort`
  /// default. A bed's particles keep their neighbours for far longer (docs/performance.md,
  /// eighteenth round).
  static constexpr int kResortInterval = 1000;

 private:
  Simulation(const CaseConfig& config, ParticleStore locals, SavedRun saved, bool restarted,
             MPI_Comm comm);
  void place_initial_planes();
  bool rebuild_due(const Displacements& moved);
  /// Migration, ghosts and lists anew. A
  /// failure in the messages stops every rank at once; one in the list is left in
  /// pending_failure_ for the next reduction. The ranks' memory at the build goes to
  /// memory_peak_.
  void rebuild(double& comm_s);
  /// The build's messages: springs back to their owners, migration, the re-sort, ghosts.
  void exchange_for_build(double& comm_s);
  /// The grid and the neighbour list over the locals and ghosts.
  void build_list();
  /// Makes the cell grid (and wall index) anew when the particles have outgrown it or need
  /// far less of it (grid_region).
  void fit_grid_to_particles();
  /// Gravity, the contacts and their springs, with the ghosts up to date.
  void evaluate_forces(double spring_dt_s);
  void collectively(const std::function<void()>& work) const;
  Displacements agree_on_failures_and_displacement(const std::string& failure,
                                                   const Displacements& moved);
  std::string step_context() const;
  std::string check_state(Displacements& moved) const;
  void resort();
  void notify_start();

  CaseConfig config_;
  MPI_Comm comm_;
  double dt_s_;
  double max_radius_m_;  // over all ranks: sets the cell size, the same everywhere
  double cell_size_m_;
  Decomposition decomposition_;
  ParticleStore store_;
  std::vector<PolygonWall> walls_;
  // Over this rank's particles and a margin (grid_region), not the whole box.
  std::optional<CellGrid> grid_;
  std::optional<WallIndex> wall_index_;
  Box grid_box_;
  mutable NeighborList list_;  // store_history() writes its springs into the store
  ContactForces forces_;
  std::unique_ptr<Integrator> integrator_;
  Exchange exchange_;
  LoadBalancer balancer_;
  MemoryPeakSum memory_peak_;
  std::vector<Observer*> observers_;
  std::int64_t step_ = 0;
  double time_s_ = 0;
  std::int64_t last_resort_step_ = 0;
  std::string pending_failure_;  // this rank's failure in the last list build or forces
  ContactCounts last_contacts_;
  std::optional<double> gate_open_time_s_;  // schedule_gate_removal's time, for observers
  double last_compute_time_s_ = 0;
  double last_comm_time_s_ = 0;
  bool started_ = false;
  bool restarted_ = false;  // the state came from a checkpoint, forces and all
  int stop_ = 0;            // the stop request every rank agreed on
  PhaseClock clock_;
};

/// Every size-th particle of `all`, starting at this rank's index: a share for the Simulation
/// constructor when every rank holds the whole list.
std::vector<ParticleSpec> round_robin_share(const std::vector<ParticleSpec>& all, MPI_Comm comm);

/// Largest radius of a list of particle specs (sets the cell size).
double max_radius(const std::vector<ParticleSpec>& particles);

}  // namespace grainflow
