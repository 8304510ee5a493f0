#pragma once
// The load-balance time series (diagnostics.csv) and the imbalance measure it reports.
#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

#include "engine/observer.hpp"
#include "engine/output_file.hpp"

namespace grainflow {

/// Load imbalance of per-rank times: max / mean, 1 when there are none or the mean is not
/// positive (an idle window is not imbalanced).
double imbalance_of(std::span<const double> per_rank_times);

/// Time series of the load balance, one CSV row per sample, for the docs' plots. Rows are
/// written at on_start, every `interval_s` simulated seconds after it, and at on_finish unless
/// the last step was just sampled. Each row holds the totals, the interior planes, the list
/// builds per step and, per rank, particles, contacts, the mean compute and communication time
/// per step since the previous row, ghosts, and the point-to-point messages and bytes sent per
/// step since the previous row (the scaling model's inputs). Every rank must call it (samples
/// gather to rank 0); only rank 0 writes `file`.
class DiagnosticsCsv : public Observer {
 public:
  DiagnosticsCsv(std::filesystem::path file, double interval_s);
  /// Creates or truncates the file and writes the header and the step-0 row. Throws RunError on
  /// every rank when rank 0 cannot open the file, or at the sample where a write failed.
  void on_start(const SimulationView& v) override;
  void on_step(const SimulationView& v) override;
  void on_finish(const SimulationView& v) override;

 private:
  void write_header(const SimulationView& v, int ranks);
  void sample(const SimulationView& v);
  // Per rank: particles, contacts, ghosts; and window means per step: compute s, comm s,
  // messages, bytes.
  static constexpr int kCounts = 3;
  static constexpr int kMeans = 4;
  void write_row(const SimulationView& v, int ranks, double builds_per_step,
                 const std::vector<std::int64_t>& all_counts, const std::vector<double>& all_means);

  OutputFile out_;  // written by rank 0
  double interval_s_;
  double next_s_ = 0;
  std::int64_t last_sampled_step_ = -1;
  // This rank's window since the last row.
  double window_compute_s_ = 0;
  double window_comm_s_ = 0;
  std::int64_t window_steps_ = 0;
  MessageTally window_start_;       // traffic at the last row
  std::int64_t window_builds_ = 0;  // list builds at the last row
};

}  // namespace grainflow
