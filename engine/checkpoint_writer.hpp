#pragma once
// When checkpoints are written during a run: at a cadence, at the end, and on demand (a stop
// request).
#include <cstdint>
#include <filesystem>
#include <optional>

#include "engine/observer.hpp"

namespace grainflow {

/// Collective: writes the state the view shows to `file` (engine/checkpoint.hpp), recording
/// when filling ended if it has.
void save_checkpoint(const std::filesystem::path& file, const SimulationView& view,
                     std::optional<double> settled_time_s);

/// Keeps the run's checkpoints in `dir` (engine/checkpoint_series.hpp): with an interval,
/// written every interval_s simulated seconds and at the end of the run; with `keep`, numbered
/// by step and the newest `keep` kept, otherwise one file, DIR/checkpoint.h5, rewritten. Every
/// rank must observe (the write is collective).
class CheckpointWriter : public Observer {
 public:
  CheckpointWriter(std::filesystem::path dir, std::optional<double> interval_s, double time_step_s,
                   std::optional<int> keep);
  /// From now on the checkpoints record that filling ended at t_s.
  void set_settled_time(double t_s) { settled_time_s_ = t_s; }
  void on_step(const SimulationView& v) override;
  void on_finish(const SimulationView& v) override;
  /// Collective: writes the state now, unless it was written at this step; returns the file.
  std::filesystem::path save(const SimulationView& v);

 private:
  std::filesystem::path dir_;
  std::optional<std::int64_t> interval_steps_;
  std::optional<int> keep_;
  std::int64_t written_step_ = -1;
  std::filesystem::path written_;
  std::optional<double> settled_time_s_;
};

}  // namespace grainflow
