#pragma once
// The read-only view of the simulation that later layers (diagnostics, Catalyst) observe.
#include <cstdint>
#include <functional>
#include <optional>
#include <vector>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/contact_forces.hpp"
#include "engine/decomposition.hpp"
#include "engine/exchange.hpp"
#include "engine/particle_store.hpp"
#include "engine/walls.hpp"

namespace grainflow {

/// Everything an observer may read at the end of a step. Counters are this rank's.
struct SimulationView {
  std::int64_t step;
  double time_s;
  const ParticleStore& particles;  ///< read locals [0, n_local)
  const std::vector<PolygonWall>& walls;
  const CaseConfig& config;
  ContactCounts contacts;
  double compute_time_s;  ///< thread CPU time of the last step's predict, forces and correct
  double comm_time_s;     ///< wall time of the last step's migration, rebalancing and halo,
                          ///< including waits for slower ranks
  const Decomposition& decomposition;  ///< the planes and this rank's box
  std::int64_t rebalances;             ///< plane moves so far (the same on every rank)
  double imbalance;  ///< max / mean compute time over ranks in the last load window (1: even)
  MPI_Comm comm;
  /// Makes particles.history current (the springs live in the neighbour list between builds);
  /// call it before reading the history, as checkpoints do.
  std::function<void()> store_history;
  /// When the gate opens (schedule_gate_removal); absent before it is scheduled or without one.
  std::optional<double> gate_open_time_s;
  ExchangeTraffic traffic;   ///< this rank's messages sent so far
  std::int64_t list_builds;  ///< neighbour-list builds so far (the same on every rank)
  double max_radius_m;       ///< the largest radius the contact grid is sized for (all ranks)
};

/// Hooks called by the time loop on every rank; an observer chooses its own cadence.
class Observer {
 public:
  virtual ~Observer() = default;
  virtual void on_start(const SimulationView&) {}
  virtual void on_step(const SimulationView&) {}
  virtual void on_finish(const SimulationView&) {}
};

}  // namespace grainflow
