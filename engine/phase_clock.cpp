#include "engine/phase_clock.hpp"

#include <algorithm>
#include <cstdio>

#include "engine/communicator.hpp"

namespace grainflow {

std::string_view phase_name(Phase p) {
  constexpr std::array<std::string_view, kPhaseCount> kNames{
      "predict",     "ghost_post", "check",   "reduce",      "rebalance",
      "ghost_wait",  "migrate",    "resort",  "ghost_build", "list_build",
      "build_agree", "forces",     "correct", "observers"};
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

std::vector<PhaseSeconds> phase_seconds_by_rank(const PhaseClock& clock, MPI_Comm comm) {
  std::vector<PhaseSeconds> all(static_cast<std::size_t>(size_of(comm)));
  MPI_Allgather(clock.seconds().data(), kPhaseCount, MPI_DOUBLE, all.data(), kPhaseCount,
                MPI_DOUBLE, comm);
  return all;
}

std::array<PhaseSpread, kPhaseCount> phase_spreads(const std::vector<PhaseSeconds>& by_rank) {
  std::array<PhaseSpread, kPhaseCount> spreads{};
  if (by_rank.empty()) return spreads;
  for (std::size_t k = 0; k < kPhaseCount; ++k) {
    PhaseSpread& s = spreads[k];
    s.min_s = s.max_s = by_rank.front()[k];
    double total = 0;
    for (const PhaseSeconds& rank : by_rank) {
      s.min_s = std::min(s.min_s, rank[k]);
      s.max_s = std::max(s.max_s, rank[k]);
      total += rank[k];
    }
    s.mean_s = total / static_cast<double>(by_rank.size());
  }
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
