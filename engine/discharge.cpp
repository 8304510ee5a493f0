#include "engine/discharge.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <string>
#include <utility>

#include "engine/csv_row.hpp"
#include "engine/errors.hpp"

namespace grainflow {

namespace {

// Every rank's ids, concatenated in rank order, on every rank.
std::vector<std::uint64_t> all_gather_ids(const std::vector<std::uint64_t>& mine, MPI_Comm comm) {
  int ranks = 1;
  MPI_Comm_size(comm, &ranks);
  const int count = static_cast<int>(mine.size());
  std::vector<int> counts(ranks), offsets(ranks);
  MPI_Allgather(&count, 1, MPI_INT, counts.data(), 1, MPI_INT, comm);
  int total = 0;
  for (int r = 0; r < ranks; ++r) {
    offsets[r] = total;
    total += counts[r];
  }
  std::vector<std::uint64_t> all(total);
  MPI_Allgatherv(mine.data(), count, MPI_UINT64_T, all.data(), counts.data(), offsets.data(),
                 MPI_UINT64_T, comm);
  return all;
}

}  // namespace

double beverloo_rate_kg_per_s(double bulk_density_kg_m3, double gravity_m_s2,
                              double orifice_diameter_m, double particle_diameter_m, double C,
                              double k) {
  const double open_m = orifice_diameter_m - k * particle_diameter_m;
  if (!(open_m > 0)) return 0.0;
  return C * bulk_density_kg_m3 * std::sqrt(gravity_m_s2) * std::pow(open_m, 2.5);
}

double beverloo_square_rate_kg_per_s(double bulk_density_kg_m3, double gravity_m_s2, double side_m,
                                     double particle_diameter_m, double C, double k) {
  return 4 / std::numbers::pi *
         beverloo_rate_kg_per_s(bulk_density_kg_m3, gravity_m_s2, side_m, particle_diameter_m, C,
                                k);
}

double hydraulic_diameter_m(double side_m) {
  const double area = side_m * side_m;
  const double perimeter = 4 * side_m;
  return 4 * area / perimeter;
}

double equivalent_circle_diameter_m(double side_m) {
  return side_m * std::sqrt(4 / std::numbers::pi);
}

DischargeMonitor::DischargeMonitor(std::filesystem::path csv_file, double orifice_z_m,
                                   double interval_s)
    : out_(std::move(csv_file)), orifice_z_m_(orifice_z_m), interval_s_(interval_s) {}

void DischargeMonitor::on_start(const SimulationView& v) {
  if (!out_.path().empty()) {
    // Every rank throws together, so that none waits in a later reduction for one that stopped.
    out_.open(v.comm);
    out_.write(
        "time_s,step,particles_above,particles_below,mass_below_kg,total_particles,"
        "upward_crossings,particles_crossed\n");
  }
  next_s_ = v.time_s + interval_s_;
  last_sampled_step_ = -1;
  upward_crossings_ = 0;
  below_.clear();
  crossed_.clear();
  samples_.clear();
  sample(v);
}

void DischargeMonitor::on_step(const SimulationView& v) {
  if (v.time_s + 1e-12 < next_s_) return;
  next_s_ += interval_s_;
  sample(v);
}

void DischargeMonitor::on_finish(const SimulationView& v) {
  if (v.step != last_sampled_step_) sample(v);
}

void DischargeMonitor::sample(const SimulationView& v) {
  const ParticleStore& p = v.particles;
  std::array<std::int64_t, 2> counts{};  // above, below
  std::array<double, 2> masses{};        // below, all
  std::vector<std::uint64_t> went_down, went_up;
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    const bool below = below_orifice_plane(p.x[i], orifice_z_m_);
    const bool was_below = below_.contains(p.id[i]);
    ++counts[below ? 1 : 0];
    masses[1] += p.mass_kg(i);
    if (below) masses[0] += p.mass_kg(i);
    if (below && !was_below) went_down.push_back(p.id[i]);
    if (!below && was_below) went_up.push_back(p.id[i]);
  }
  MPI_Allreduce(MPI_IN_PLACE, counts.data(), 2, MPI_INT64_T, MPI_SUM, v.comm);
  MPI_Allreduce(MPI_IN_PLACE, masses.data(), 2, MPI_DOUBLE, MPI_SUM, v.comm);
  // Each particle is local on exactly one rank at a sample, so the changes every rank sees are
  // the whole set's, wherever its particles migrated since the last sample.
  for (std::uint64_t id : all_gather_ids(went_down, v.comm)) {
    below_.insert(id);
    crossed_.insert(id);
  }
  for (std::uint64_t id : all_gather_ids(went_up, v.comm)) {
    below_.erase(id);
    ++upward_crossings_;
  }

  DischargeSample s;
  s.time_s = v.time_s;
  s.step = v.step;
  s.particles_above = counts[0];
  s.particles_below = counts[1];
  s.mass_below_kg = masses[0];
  s.upward_crossings = upward_crossings_;
  s.particles_crossed = static_cast<std::int64_t>(crossed_.size());
  samples_.push_back(s);
  total_mass_kg_ = masses[1];
  last_sampled_step_ = v.step;

  if (out_.path().empty()) return;
  write_row(s);
  out_.check(v.comm);  // a failed write stops every rank, here
}

void DischargeMonitor::write_row(const DischargeSample& s) {
  std::string row;
  {
    std::array<char, 32> text{};
    std::snprintf(text.data(), text.size(), "%.9g", s.time_s);
    row = text.data();
  }
  csv::append(row, s.step);
  csv::append(row, s.particles_above);
  csv::append(row, s.particles_below);
  csv::append(row, s.mass_below_kg);
  csv::append(row, s.particles_above + s.particles_below);
  csv::append(row, s.upward_crossings);
  csv::append(row, s.particles_crossed);
  // Flushed row by row: a run that is killed keeps what it sampled (rank 0 writes).
  out_.write(row + '\n');
}

double DischargeMonitor::discharged_mass_kg() const {
  return samples_.empty() ? 0.0 : samples_.back().mass_below_kg;
}

double DischargeMonitor::steady_rate_kg_per_s() const {
  if (samples_.size() < 3) return 0.0;
  const double m_first = samples_.front().mass_below_kg;
  const double passed = samples_.back().mass_below_kg - m_first;
  if (!(passed > 0)) return 0.0;
  // Centred sums: the slope of a long run's late, nearly equal times keeps its digits.
  std::vector<std::pair<double, double>> middle;
  double t_mean = 0, m_mean = 0;
  for (const DischargeSample& s : samples_) {
    const double fraction = (s.mass_below_kg - m_first) / passed;
    if (fraction < 0.2 || fraction > 0.8) continue;
    middle.emplace_back(s.time_s, s.mass_below_kg);
    t_mean += s.time_s;
    m_mean += s.mass_below_kg;
  }
  if (middle.size() < 3) return 0.0;
  t_mean /= static_cast<double>(middle.size());
  m_mean /= static_cast<double>(middle.size());
  double stt = 0, stm = 0;
  for (const auto& [t, m] : middle) {
    stt += (t - t_mean) * (t - t_mean);
    stm += (t - t_mean) * (m - m_mean);
  }
  return stt > 0 ? stm / stt : 0.0;
}

}  // namespace grainflow
