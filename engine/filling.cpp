#include "engine/filling.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "engine/communicator.hpp"
#include "engine/errors.hpp"

namespace grainflow {

FillingOutcome fill_until_settled(Simulation& sim, const FillingConfig& filling) {
  const double start = comm::wall_time_s();
  // Checks fall on multiples of the interval, so a restart mid-filling checks at the same
  // times as the uninterrupted run.
  const double dt = sim.time_step_s();
  const auto check_steps = std::max<std::int64_t>(1, std::llround(filling.check_interval_s / dt));
  const std::int64_t max_steps = std::llround(filling.max_time_s / dt);
  // A bed released from rest has no energy at the start: the first check sees it rising.
  double previous = sim.kinetic_energy_j();
  for (;;) {
    const std::int64_t next =
        std::min((sim.step_count() / check_steps + 1) * check_steps, max_steps);
    sim.advance_until(static_cast<double>(next) * dt);
    if (sim.stop_request() != 0) return {sim.time_s(), 0, comm::seconds_since(start), true};
    const double ke = sim.kinetic_energy_j();
    if (ke < filling.settled_kinetic_energy_j && ke < previous) {
      return {sim.time_s(), ke, comm::seconds_since(start), false};
    }
    previous = ke;
    if (sim.step_count() >= max_steps) {
      std::ostringstream msg;
      msg << "filling: the bed has not settled by filling.max_time = " << filling.max_time_s
          << " s: kinetic energy " << ke << " J, expected below filling.settled_kinetic_energy = "
          << filling.settled_kinetic_energy_j << " J (raise max_time or the criterion)";
      throw RunError(msg.str());
    }
  }
}

}  // namespace grainflow
