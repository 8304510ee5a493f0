#include "engine/diagnostics.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <numeric>
#include <string>
#include <utility>
#include <vector>

#include "engine/csv_row.hpp"
#include "engine/errors.hpp"

namespace grainflow {

namespace {

constexpr std::array<char, 3> kAxisNames{'x', 'y', 'z'};

}  // namespace

double imbalance_of(std::span<const double> per_rank_times) {
  if (per_rank_times.empty()) return 1.0;
  const double sum = std::accumulate(per_rank_times.begin(), per_rank_times.end(), 0.0);
  const double mean = sum / static_cast<double>(per_rank_times.size());
  if (!(mean > 0)) return 1.0;
  return *std::max_element(per_rank_times.begin(), per_rank_times.end()) / mean;
}

DiagnosticsCsv::DiagnosticsCsv(std::filesystem::path file, double interval_s)
    : out_(std::move(file)), interval_s_(interval_s) {}

void DiagnosticsCsv::on_start(const SimulationView& v) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(v.comm, &rank);
  MPI_Comm_size(v.comm, &ranks);
  // Every rank throws together, so that none waits in a later gather for a rank that stopped.
  out_.open(v.comm);
  if (rank == 0) write_header(v, ranks);
  next_s_ = v.time_s + interval_s_;
  window_compute_s_ = window_comm_s_ = 0;
  window_steps_ = 0;
  sample(v);
}

void DiagnosticsCsv::on_step(const SimulationView& v) {
  window_compute_s_ += v.compute_time_s;
  window_comm_s_ += v.comm_time_s;
  ++window_steps_;
  if (v.time_s + 1e-12 < next_s_) return;
  next_s_ += interval_s_;
  sample(v);
}

void DiagnosticsCsv::on_finish(const SimulationView& v) {
  if (v.step != last_sampled_step_) sample(v);
}

void DiagnosticsCsv::write_header(const SimulationView& v, int ranks) {
  std::string header = "step,time_s,particles,contacts,imbalance,rebalances";
  const auto& grid = v.decomposition.grid();
  for (int axis = 0; axis < 3; ++axis)
    for (int k = 1; k < grid[axis]; ++k)
      header += std::string(",plane_") + kAxisNames[axis] + '_' + std::to_string(k);
  header += ",list_builds_per_step";
  for (int r = 0; r < ranks; ++r) {
    const std::string s = std::to_string(r);
    header += ",particles_" + s + ",contacts_" + s + ",compute_s_" + s + ",comm_s_" + s +
              ",ghosts_" + s + ",messages_" + s + ",message_bytes_" + s;
  }
  out_.write(header + '\n');
}

void DiagnosticsCsv::sample(const SimulationView& v) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(v.comm, &rank);
  MPI_Comm_size(v.comm, &ranks);
  const double steps = static_cast<double>(window_steps_);
  const auto per_step = [&](double total) { return steps > 0 ? total / steps : 0.0; };
  const MessageTally sent = v.traffic.total();
  const std::array<std::int64_t, kCounts> counts{static_cast<std::int64_t>(v.particles.n_local()),
                                                 v.contacts.particle_pairs + v.contacts.wall,
                                                 static_cast<std::int64_t>(v.particles.n_ghost())};
  const std::array<double, kMeans> means{
      per_step(window_compute_s_), per_step(window_comm_s_),
      per_step(static_cast<double>(sent.messages - window_start_.messages)),
      per_step(static_cast<double>(sent.bytes - window_start_.bytes))};
  std::vector<std::int64_t> all_counts(rank == 0 ? kCounts * ranks : 0);
  std::vector<double> all_means(rank == 0 ? kMeans * ranks : 0);
  MPI_Gather(counts.data(), kCounts, MPI_INT64_T, all_counts.data(), kCounts, MPI_INT64_T, 0,
             v.comm);
  MPI_Gather(means.data(), kMeans, MPI_DOUBLE, all_means.data(), kMeans, MPI_DOUBLE, 0, v.comm);
  const double builds_per_step = per_step(static_cast<double>(v.list_builds - window_builds_));
  last_sampled_step_ = v.step;
  window_compute_s_ = window_comm_s_ = 0;
  window_steps_ = 0;
  window_start_ = sent;
  window_builds_ = v.list_builds;
  if (rank == 0) write_row(v, ranks, builds_per_step, all_counts, all_means);
  out_.check(v.comm);  // a failed write stops every rank, here
}

void DiagnosticsCsv::write_row(const SimulationView& v, int ranks, double builds_per_step,
                               const std::vector<std::int64_t>& all_counts,
                               const std::vector<double>& all_means) {
  std::int64_t particles = 0, contacts = 0;
  std::vector<double> compute(ranks);
  for (int r = 0; r < ranks; ++r) {
    particles += all_counts[kCounts * r];
    contacts += all_counts[kCounts * r + 1];
    compute[r] = all_means[kMeans * r];
  }
  std::string row = std::to_string(v.step);
  csv::append(row, v.time_s);
  csv::append(row, particles);
  csv::append(row, contacts);
  csv::append(row, imbalance_of(compute));
  csv::append(row, v.rebalances);
  const auto& grid = v.decomposition.grid();
  for (int axis = 0; axis < 3; ++axis) {
    const auto planes = v.decomposition.planes(axis);
    for (int k = 1; k < grid[axis]; ++k) csv::append(row, planes[k]);
  }
  csv::append(row, builds_per_step);
  for (int r = 0; r < ranks; ++r) {
    const std::int64_t* c = &all_counts[kCounts * r];
    const double* m = &all_means[kMeans * r];
    csv::append(row, c[0]);
    csv::append(row, c[1]);
    csv::append(row, m[0]);
    csv::append(row, m[1]);
    csv::append(row, c[2]);
    csv::append(row, m[2]);
    csv::append(row, m[3]);
  }
  // Flushed row by row: a run that is killed keeps what it sampled.
  out_.write(row + '\n');
}

}  // namespace grainflow
