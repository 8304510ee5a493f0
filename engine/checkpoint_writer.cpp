#include "engine/checkpoint_writer.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

#include "engine/checkpoint.hpp"
#include "engine/checkpoint_series.hpp"
#include "engine/communicator.hpp"

namespace grainflow {

void save_checkpoint(const std::filesystem::path& file, const SimulationView& view,
                     std::optional<double> settled_time_s) {
  CheckpointMeta meta;
  meta.case_name = view.config.name;
  meta.step = view.step;
  meta.time_s = view.time_s;
  meta.settled_time_s = settled_time_s;
  meta.max_radius_m = view.max_radius_m;
  meta.parameters = parameters_of(view.config);
  if (view.store_history) view.store_history();
  write_checkpoint(file, std::move(meta), view.particles, view.comm);
}

CheckpointWriter::CheckpointWriter(std::filesystem::path dir, std::optional<double> interval_s,
                                   double time_step_s, std::optional<int> keep)
    : dir_(std::move(dir)), keep_(keep) {
  if (interval_s)
    interval_steps_ = std::max<std::int64_t>(1, std::llround(*interval_s / time_step_s));
}

void CheckpointWriter::on_step(const SimulationView& v) {
  if (interval_steps_ && v.step % *interval_steps_ == 0) save(v);
}

void CheckpointWriter::on_finish(const SimulationView& v) {
  if (interval_steps_) save(v);
}

std::filesystem::path CheckpointWriter::save(const SimulationView& v) {
  if (written_step_ == v.step) return written_;
  std::filesystem::path file = checkpoint_file(dir_, v.step, keep_.has_value());
  save_checkpoint(file, v, settled_time_s_);
  written_step_ = v.step;
  written_ = file;
  if (keep_) {
    // Only once the new one is complete do the old ones go.
    comm::collectively(v.comm, [&] {
      if (is_root(v.comm)) prune_checkpoints(dir_, *keep_);
    });
  }
  return file;
}

}  // namespace grainflow
