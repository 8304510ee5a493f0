#include "engine/phase_clock.hpp"

#include <cstdio>

#include "engine/communicator.hpp"

namespace grainflow {

std::string_view phase_name(Phase p) {
  constexpr std::array<std::string_view, kPhaseCount> kNames{
      "predict",     "ghost_post", "check",       "reduce",     "rebalance",
      "migrate",     "resort",     "ghost_build", "list_build", "build_agree",
      "local_pairs", "ghost_wait", "ghost_pairs", "correct",    "observers"};
  return kNames[static_cast<std::size_t>(p)];
}

PhaseClock::PhaseClock() : last_s_(comm::wall_time_s()) {}

void PhaseClock::mark() {
  last_s_ = comm::wall_time_s();
}

void PhaseClock::stamp(Phase p) {
  const double now = comm::wall_time_s();
  seconds_[static_cast<std::size_t>(p)] += now - last_s_;
  last_s_ = now;
}

std::array<PhaseSpread, kPhaseCount> phase_spreads(const PhaseClock& clock, MPI_Comm comm) {
  const std::array<double, kPhaseCount>& mine = clock.seconds();
  std::array<double, kPhaseCount> lo{}, hi{}, total{};
  MPI_Allreduce(mine.data(), lo.data(), kPhaseCount, MPI_DOUBLE, MPI_MIN, comm);
  MPI_Allreduce(mine.data(), hi.data(), kPhaseCount, MPI_DOUBLE, MPI_MAX, comm);
  MPI_Allreduce(mine.data(), total.data(), kPhaseCount, MPI_DOUBLE, MPI_SUM, comm);
  const double ranks = size_of(comm);
  std::array<PhaseSpread, kPhaseCount> spreads;
  for (std::size_t k = 0; k < kPhaseCount; ++k) spreads[k] = {lo[k], total[k] / ranks, hi[k]};
  return spreads;
}

void print_phase_table(const std::array<PhaseSpread, kPhaseCount>& spreads, std::ostream& out) {
  double loop_s = 0;
  for (const PhaseSpread& s : spreads) loop_s += s.mean_s;
  out << "phase wall time over ranks (s):\n  phase              min       mean        max   "
         "%mean\n";
  char line[96];
  for (std::size_t k = 0; k < kPhaseCount; ++k) {
    const PhaseSpread& s = spreads[k];
    std::snprintf(line, sizeof line, "  %-12s %10.4f %10.4f %10.4f %7.2f\n",
                  phase_name(static_cast<Phase>(k)).data(), s.min_s, s.mean_s, s.max_s,
                  loop_s > 0 ? 100 * s.mean_s / loop_s : 0.0);
    out << line;
  }
}

}  // namespace grainflow
