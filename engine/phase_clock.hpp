#pragma once
// Where a rank's wall time goes in the time loop, phase by phase (LAMMPS' timer->stamp): each
// stamp charges the time since the previous one to a phase, so the phases add up to the loop.
#include <array>
#include <cstddef>
#include <ostream>
#include <string_view>
#include <vector>

#include <mpi.h>

namespace grainflow {

/// The time loop's phases, in the order a step runs them.
enum class Phase : std::size_t {
  kPredict,     ///< the integrator's predictor
  kGhostPost,   ///< packing and posting the ghost update
  kCheck,       ///< finite state, domain, largest displacement
  kReduce,      ///< the step's one reduction (failures, displacement, stop requests)
  kRebalance,   ///< the load balancer's collective check and plane moves
  kGhostWait,   ///< taking the rest of the ghost update
  kMigrate,     ///< springs back to owners, ghosts dropped, particles to their owners
  kResort,      ///< locals sorted for locality
  kGhostBuild,  ///< the ghosts made anew
  kListBuild,   ///< the cell grid, the wall index and the neighbour list
  kBuildAgree,  ///< the build's failure check and memory sample (two reductions)
  kForces,      ///< gravity, walls and pairs
  kCorrect,     ///< the integrator's corrector
  kObservers,   ///< diagnostics, checkpoints, in-situ output
  kCount
};

inline constexpr std::size_t kPhaseCount = static_cast<std::size_t>(Phase::kCount);

/// The phase's name in the closing table and summary.json.
std::string_view phase_name(Phase p);

/// Wall seconds per phase on this rank: stamp(p) charges the time since the last stamp (or
/// mark) to p.
class PhaseClock {
 public:
  PhaseClock();
  /// Starts the next interval now, charging nothing (time outside the loop).
  void mark();
  void stamp(Phase p);
  const std::array<double, kPhaseCount>& seconds() const { return seconds_; }

 private:
  double last_s_;
  std::array<double, kPhaseCount> seconds_{};
};

/// One phase over the ranks: wall seconds, least, mean and most.
struct PhaseSpread {
  double min_s = 0, mean_s = 0, max_s = 0;
};

/// Wall seconds per phase of every rank, [rank][phase]: which rank waits where, which the
/// spreads' min and max do not say. Collective; every rank gets the whole table.
using PhaseSeconds = std::array<double, kPhaseCount>;
std::vector<PhaseSeconds> phase_seconds_by_rank(const PhaseClock& clock, MPI_Comm comm);

/// Each phase's spread over the ranks of a by-rank table.
std::array<PhaseSpread, kPhaseCount> phase_spreads(const std::vector<PhaseSeconds>& by_rank);

/// The closing table: per phase, least, mean and most wall seconds over ranks and the mean's
/// share of the loop.
void print_phase_table(const std::array<PhaseSpread, kPhaseCount>& spreads, std::ostream& out);

}  // namespace grainflow
