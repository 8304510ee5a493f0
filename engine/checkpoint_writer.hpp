#pragma once
// When checkpoints are written during a run: at a cadence, at the end, and on demand.
#include <cstdint>
#include <filesystem>
#include <optional>

#include "engine/observer.hpp"

namespace grainflow {

/// Collective: writes the state the view shows to `file` (engine/checkpoint.hpp), recording
/// when filling ended if it has.
void save_checkpoint(const std::filesystem::path& file, const SimulationView& view,
                     std::optional<double> settled_time_s);

/// Keeps `file` holding the latest state: rewritten every interval_s simulated seconds and at
/// the end of the run. Every rank must observe (the write is collective).
class CheckpointWriter : public Observer {
 public:
  CheckpointWriter(std::filesystem::path file, double interval_s, double time_step_s);
  /// From now on the checkpoints record that filling ended at t_s.
  void set_settled_time(double t_s) { settled_time_s_ = t_s; }
  void on_step(const SimulationView& v) override;
  void on_finish(const SimulationView& v) override;

 private:
  std::filesystem::path file_;
  std::int64_t interval_steps_;
  std::int64_t written_step_ = -1;
  std::optional<double> settled_time_s_;
};

}  // namespace grainflow
