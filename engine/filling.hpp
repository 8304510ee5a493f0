#pragma once
// Filling by simulation: the bed falls and settles with the gate closed.
#include "engine/case_config.hpp"
#include "engine/simulation.hpp"

namespace grainflow {

/// When and how the bed settled.
struct FillingOutcome {
  double settled_time_s = 0;
  double kinetic_energy_j = 0;  ///< total, at the check that found the bed settled
  double wall_time_s = 0;       ///< of this call
  bool stopped = false;         ///< a stop request ended it before the bed settled
};

/// Collective. Advances `sim` in steps of check_interval until the bed has settled: its total
/// kinetic energy is below settled_kinetic_energy and lower than at the previous check (so the
/// first instants of a fall from rest, slow but speeding up, do not count), or until a stop
/// request (Simulation::stop_request) ends it early. Throws RunError
/// naming the time and the energy reached when it has not settled by max_time.
FillingOutcome fill_until_settled(Simulation& sim, const FillingConfig& filling);

}  // namespace grainflow
