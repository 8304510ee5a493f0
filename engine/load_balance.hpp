#pragma once
// Dynamic load balancing (Markauskas et al.): measure each rank's compute time, and when a
// load strays from the mean by more than a threshold, move the planes to even it out.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/decomposition.hpp"
#include "engine/particle_store.hpp"

namespace grainflow {

/// One rank's work summed over the steps of a load window.
struct LoadWindow {
  double compute_s = 0;       ///< thread CPU time of predict, forces and correct
  double particle_steps = 0;  ///< sum over steps of the locals
  double contact_steps = 0;   ///< sum over steps of the locals' contact counts
  std::int64_t steps = 0;
};

/// Cost per particle-step and per contact-step, fitted by least squares to the ranks' measured
/// times (the "contacts" cost: the paper found the work follows contacts, not particles).
struct CostFit {
  double per_particle_s = 0;
  double per_contact_s = 0;
};

/// Least-squares fit of time = a * particle_steps + b * contact_steps over the windows given,
/// with a, b >= 0; falls back to one term when the data cannot tell the two apart.
CostFit fit_cost(const std::vector<LoadWindow>& windows);

/// Measures the load every check interval and, in dynamic mode, moves the planes when any
/// rank's compute time differs from the mean by more than the threshold; then it keeps moving
/// them at each check until every load is within half the threshold. When a move did not
/// lower the imbalance (the particle positions or the minimum width allow no better), the
/// next moves wait 1, 3, 7, 15 checks, so a hopeless case does not migrate at every check.
/// Collective calls are made at the same steps on every rank.
class LoadBalancer {
 public:
  LoadBalancer(const DecompositionConfig& config, MPI_Comm comm);

  /// Adds one step of this rank's work.
  void record(double compute_s, const ParticleStore& p);
  /// True where loads are compared: at the first list build after check_interval_steps
  /// (planes moved then migrate in that build, not in one of their own), or after twice the
  /// interval without a build. `building` must be the same on every rank.
  bool due(bool building) const {
    const std::int64_t interval = config_.check_interval_steps;
    return window_.steps >= interval && (building || window_.steps >= 2 * interval);
  }
  /// Collective. Compares the window's loads and starts a new window; in dynamic mode, when
  /// out of balance, moves the planes of d and returns true (the caller then migrates).
  bool rebalance_if_needed(const ParticleStore& p, Decomposition& d);
  /// Collective. Imbalance of the last complete window, or of the steps so far if no window
  /// has completed (a run shorter than one check interval).
  double final_imbalance();

  /// max / mean compute time over ranks in the last measured window (1 = even).
  double imbalance() const { return imbalance_; }
  std::int64_t rebalances() const { return rebalances_; }

 private:
  std::vector<LoadWindow> gather_window();
  std::vector<double> particle_weights(const ParticleStore& p, const std::vector<LoadWindow>& all);
  void move_planes(const ParticleStore& p, const std::vector<double>& weight, Decomposition& d);

  DecompositionConfig config_;
  MPI_Comm comm_;
  int rank_ = 0;
  LoadWindow window_;
  std::vector<LoadWindow> history_;  // past windows of all ranks, for the cost fit
  double imbalance_ = 1;
  std::int64_t rebalances_ = 0;
  std::int64_t windows_ = 0;          // completed windows
  double imbalance_before_move_ = 0;  // measured just before the last plane move (0: none yet)
  int checks_to_skip_ = 0;            // back-off after moves that did not help
  int back_off_ = 0;
  bool refining_ = false;  // moved at the last check: aim for half the threshold
};

}  // namespace grainflow
