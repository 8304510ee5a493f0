#pragma once
// Rank 0's progress line at a cadence of simulated time.
#include <cstdint>
#include <ostream>

#include "engine/observer.hpp"

namespace grainflow {

/// Prints step, time, kinetic energy, contacts, the spread of particles and time over ranks,
/// the load imbalance, rebalances and throughput every `interval_s` simulated seconds. Every rank
/// must call it (it reduces over ranks); only rank 0 prints.
class ProgressLog : public Observer {
 public:
  ProgressLog(std::ostream& out, double interval_s);
  void on_start(const SimulationView& v) override;
  void on_step(const SimulationView& v) override;

 private:
  void print(const SimulationView& v);
  std::ostream& out_;
  double interval_s_;
  double next_s_ = 0;
  std::int64_t last_step_ = 0;
  double window_compute_s_ = 0;  // this rank's compute and comm time since the last line
  double window_comm_s_ = 0;
  double last_wall_s_ = 0;  // comm::wall_time_s() at the last line
};

}  // namespace grainflow
