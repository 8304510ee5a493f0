#include "engine/progress_log.hpp"

#include <algorithm>
#include <array>
#include <cstdio>

#include "engine/communicator.hpp"

namespace grainflow {

ProgressLog::ProgressLog(std::ostream& out, double interval_s)
    : out_(out), interval_s_(interval_s) {}

void ProgressLog::on_start(const SimulationView& v) {
  last_wall_s_ = comm::wall_time_s();
  last_step_ = v.step;
  next_s_ = v.time_s + interval_s_;
}

void ProgressLog::on_step(const SimulationView& v) {
  window_compute_s_ += v.compute_time_s;
  window_comm_s_ += v.comm_time_s;
  if (v.time_s + 1e-12 < next_s_) return;
  next_s_ += interval_s_;
  print(v);
}

void ProgressLog::print(const SimulationView& v) {
  const std::size_t n = v.particles.n_local();
  double kinetic = v.particles.kinetic_energy_j();
  std::array<std::int64_t, 3> local{static_cast<std::int64_t>(n), v.contacts.particle_pairs,
                                    v.contacts.wall};
  std::array<std::int64_t, 3> total{};
  double kinetic_total = 0;
  MPI_Reduce(&kinetic, &kinetic_total, 1, MPI_DOUBLE, MPI_SUM, 0, v.comm);
  MPI_Reduce(local.data(), total.data(), 3, MPI_INT64_T, MPI_SUM, 0, v.comm);
  // Per rank: fewest and most particles (the max of -n is -min), and per-step times.
  const std::int64_t steps = std::max<std::int64_t>(1, v.step - last_step_);
  const std::array<double, 4> mine{-static_cast<double>(n), static_cast<double>(n),
                                   window_compute_s_ / steps, window_comm_s_ / steps};
  std::array<double, 4> most{}, sum{};
  MPI_Reduce(mine.data(), most.data(), 4, MPI_DOUBLE, MPI_MAX, 0, v.comm);
  MPI_Reduce(mine.data(), sum.data(), 4, MPI_DOUBLE, MPI_SUM, 0, v.comm);
  window_compute_s_ = window_comm_s_ = 0;
  const double now = comm::wall_time_s();
  const double wall = now - last_wall_s_;
  const double rate = wall > 0 ? static_cast<double>(total[0] * (v.step - last_step_)) / wall : 0;
  last_wall_s_ = now;
  last_step_ = v.step;
  int rank = 0, size = 1;
  MPI_Comm_rank(v.comm, &rank);
  MPI_Comm_size(v.comm, &size);
  if (rank != 0) return;
  std::array<char, 512> line{};
  std::snprintf(line.data(), line.size(),
                "step %9lld  t %.4f s  particles %lld  contacts %lld (+%lld wall)  KE %.3e J  "
                "per rank: particles %.0f-%.0f, compute %.3g ms/step (max %.3g), comm %.3g "
                "ms/step  imbalance %.2f  rebalances %lld  %.3e particle-steps/s",
                static_cast<long long>(v.step), v.time_s, static_cast<long long>(total[0]),
                static_cast<long long>(total[1]), static_cast<long long>(total[2]), kinetic_total,
                -most[0], most[1], 1e3 * sum[2] / size, 1e3 * most[2], 1e3 * sum[3] / size,
                v.imbalance, static_cast<long long>(v.rebalances), rate);
  out_ << line.data() << std::endl;
}

}  // namespace grainflow
