#include "engine/checkpoint_writer.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "engine/checkpoint.hpp"

namespace grainflow {

void save_checkpoint(const std::filesystem::path& file, const SimulationView& view,
                     std::optional<double> settled_time_s) {
  CheckpointMeta meta;
  meta.case_name = view.config.name;
  meta.step = view.step;
  meta.time_s = view.time_s;
  meta.settled_time_s = settled_time_s;
  meta.parameters = parameters_of(view.config);
  if (view.store_history) view.store_history();
  write_checkpoint(file, std::move(meta), view.particles, view.comm);
}

CheckpointWriter::CheckpointWriter(std::filesystem::path file, double interval_s,
                                   double time_step_s)
    : file_(std::move(file)),
      interval_steps_(std::max<std::int64_t>(1, std::llround(interval_s / time_step_s))) {}

void CheckpointWriter::on_step(const SimulationView& v) {
  if (v.step % interval_steps_ != 0) return;
  save_checkpoint(file_, v, settled_time_s_);
  written_step_ = v.step;
}

void CheckpointWriter::on_finish(const SimulationView& v) {
  if (written_step_ == v.step) return;
  save_checkpoint(file_, v, settled_time_s_);
  written_step_ = v.step;
}

}  // namespace grainflow
