#include "engine/load_balance.hpp"

#include <algorithm>
#include <cmath>

namespace grainflow {

namespace {
// Windows of all ranks kept for the cost fit: enough to average out timing noise, few enough
// to follow a flow whose character changes (filling, then discharge).
constexpr std::size_t kFitWindowsPerRank = 4;

double max_over_mean(const std::vector<LoadWindow>& all) {
  double max = 0, sum = 0;
  for (const LoadWindow& w : all) {
    max = std::max(max, w.compute_s);
    sum += w.compute_s;
  }
  const double mean = sum / static_cast<double>(all.size());
  return mean > 0 ? max / mean : 1.0;
}

// The paper's trigger: some rank's load differs from the mean by more than the threshold.
bool out_of_balance(const std::vector<LoadWindow>& all, double threshold_percent) {
  double sum = 0;
  for (const LoadWindow& w : all) sum += w.compute_s;
  const double mean = sum / static_cast<double>(all.size());
  if (!(mean > 0)) return false;
  for (const LoadWindow& w : all)
    if (std::abs(w.compute_s - mean) > 0.01 * threshold_percent * mean) return true;
  return false;
}
}  // namespace

CostFit fit_cost(const std::vector<LoadWindow>& windows) {
  // Per-step rates, so windows of different lengths weigh alike.
  double nn = 0, nc = 0, cc = 0, nt = 0, ct = 0;
  for (const LoadWindow& w : windows) {
    if (w.steps == 0) continue;
    const double s = static_cast<double>(w.steps);
    const double n = w.particle_steps / s, c = w.contact_steps / s, t = w.compute_s / s;
    nn += n * n;
    nc += n * c;
    cc += c * c;
    nt += n * t;
    ct += c * t;
  }
  CostFit fit;
  const double det = nn * cc - nc * nc;
  // Nearly collinear data (contacts proportional to particles on every rank) cannot separate
  // the two costs: then the per-particle cost alone explains the times.
  // det / (nn cc) is sin^2 of the angle between the two data vectors; below 1e-2 timing noise
  // would be amplified into arbitrary costs.
  if (det > 1e-2 * nn * cc) {
    fit.per_particle_s = (cc * nt - nc * ct) / det;
    fit.per_contact_s = (nn * ct - nc * nt) / det;
    if (fit.per_particle_s >= 0 && fit.per_contact_s >= 0) return fit;
    if (fit.per_particle_s < 0 && cc > 0) return {0, ct / cc};
  }
  return {nn > 0 ? nt / nn : 0, 0};
}

LoadBalancer::LoadBalancer(const DecompositionConfig& config, MPI_Comm comm)
    : config_(config), comm_(comm) {
  MPI_Comm_rank(comm_, &rank_);
}

void LoadBalancer::record(double compute_s, const ParticleStore& p) {
  window_.compute_s += compute_s;
  window_.particle_steps += static_cast<double>(p.n_local());
  std::int64_t contacts = 0;
  for (std::size_t i = 0; i < p.n_local(); ++i) contacts += p.contacts[i];
  window_.contact_steps += static_cast<double>(contacts);
  ++window_.steps;
}

std::vector<LoadWindow> LoadBalancer::gather_window() {
  int size = 1;
  MPI_Comm_size(comm_, &size);
  const double mine[4] = {window_.compute_s, window_.particle_steps, window_.contact_steps,
                          static_cast<double>(window_.steps)};
  std::vector<double> flat(4 * static_cast<std::size_t>(size));
  MPI_Allgather(mine, 4, MPI_DOUBLE, flat.data(), 4, MPI_DOUBLE, comm_);
  std::vector<LoadWindow> all(static_cast<std::size_t>(size));
  for (std::size_t r = 0; r < all.size(); ++r)
    all[r] = {flat[4 * r], flat[4 * r + 1], flat[4 * r + 2],
              static_cast<std::int64_t>(flat[4 * r + 3])};
  window_ = {};
  return all;
}

double LoadBalancer::final_imbalance() {
  if (windows_ > 0) return imbalance_;
  // No check yet: measure the steps so far (every rank has made the same number of them).
  return window_.steps > 0 ? max_over_mean(gather_window()) : 1.0;
}

bool LoadBalancer::rebalance_if_needed(const ParticleStore& p, Decomposition& d) {
  const std::vector<LoadWindow> all = gather_window();
  imbalance_ = max_over_mean(all);
  ++windows_;
  history_.insert(history_.end(), all.begin(), all.end());
  const std::size_t keep = kFitWindowsPerRank * all.size();
  if (history_.size() > keep)
    history_.erase(history_.begin(), history_.end() - static_cast<std::ptrdiff_t>(keep));
  if (config_.mode != DecompositionMode::kDynamic || all.size() < 2) return false;
  if (imbalance_before_move_ > 0) {
    // The first window after a move tells whether it helped.
    const bool helped = imbalance_ < imbalance_before_move_;
    back_off_ = helped ? 0 : std::min(2 * back_off_ + 1, 15);
    checks_to_skip_ = back_off_;
    if (!helped) refining_ = false;
    imbalance_before_move_ = 0;
  }
  // Hysteresis: once the threshold is crossed, keep refining down to half of it, so that the
  // loads do not settle just under the threshold, where noise keeps crossing it.
  const double threshold = (refining_ ? 0.5 : 1.0) * config_.threshold_percent;
  if (!out_of_balance(all, threshold)) {
    refining_ = false;
    return false;
  }
  if (checks_to_skip_ > 0) {
    --checks_to_skip_;
    return false;
  }
  move_planes(p, particle_weights(p, all), d);
  refining_ = true;
  imbalance_before_move_ = imbalance_;
  ++rebalances_;
  return true;
}

std::vector<double> LoadBalancer::particle_weights(const ParticleStore& p,
                                                   const std::vector<LoadWindow>& all) {
  std::vector<double> weight(p.n_local());
  if (config_.cost == LoadCost::kContacts) {
    const CostFit fit = fit_cost(history_);
    for (std::size_t i = 0; i < weight.size(); ++i)
      weight[i] = fit.per_particle_s + fit.per_contact_s * p.contacts[i];
  } else {
    // The paper's load coefficient: this rank's measured time per particle.
    const LoadWindow& w = all[static_cast<std::size_t>(rank_)];
    const double coefficient = w.particle_steps > 0 ? w.compute_s / w.particle_steps : 0;
    std::fill(weight.begin(), weight.end(), coefficient);
  }
  return weight;
}

void LoadBalancer::move_planes(const ParticleStore& p, const std::vector<double>& weight,
                               Decomposition& d) {
  std::vector<double> coord(p.n_local());
  for (int a = 0; a < 3; ++a) {
    if (d.grid()[a] < 2) continue;
    for (std::size_t i = 0; i < coord.size(); ++i) coord[i] = p.x[i][a];
    const std::span<const double> old = d.planes(a);
    d.set_planes(a, balanced_planes(coord, weight, old.front(), old.back(), d.grid()[a],
                                    d.min_width_m(), comm_));
  }
}

}  // namespace grainflow
