#include "engine/simulation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <ctime>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "engine/communicator.hpp"
#include "engine/errors.hpp"
#include "engine/grid_region.hpp"
#include "engine/material.hpp"
#include "engine/memory_usage.hpp"
#include "engine/state_check.hpp"
#include "engine/stop_request.hpp"

namespace grainflow {

namespace {
// Thread CPU time, which stays a fair measure of work when ranks share cores.
double thread_cpu_time_s() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// The largest radius anywhere: the case's largest diameter (or, continuing a saved run, the one
// it was sized for), or the largest particle given.
double global_max_radius(const CaseConfig& c, const ParticleStore& locals,
                         std::optional<double> saved_m, MPI_Comm comm) {
  double local = saved_m.value_or(0.5 * c.particles.diameter_max_m);
  for (std::size_t i = 0; i < locals.n_local(); ++i) local = std::max(local, locals.radius[i]);
  double r = 0;
  MPI_Allreduce(&local, &r, 1, MPI_DOUBLE, MPI_MAX, comm);
  if (!(r > 0)) throw InputError(c.source_path + ": no particles, so no size for the contact grid");
  return r;
}

// The store of the case's integrator from the start: a store holding Gear's arrays that are
// then dropped would need 192 bytes a particle more for a moment.
ParticleStore store_of(const CaseConfig& c, const std::vector<ParticleSpec>& particles) {
  ParticleStore store;
  store.set_gear_derivatives(c.integrator == IntegratorKind::kGear5);
  store.reserve(particles.size());
  for (const ParticleSpec& p : particles) store.add_local(p);
  return store;
}

ParticleStore store_of(const CaseConfig& c, std::vector<ParticleSpec>&& particles) {
  ParticleStore store = store_of(c, particles);
  std::vector<ParticleSpec>().swap(particles);
  return store;
}

CellGrid make_grid(const CaseConfig& c, const Vec3& lo, const Vec3& hi, double cell_m) {
  try {
    return CellGrid(lo, hi, cell_m);
  } catch (const std::length_error&) {
    throw InputError(c.source_path + ": domain: too large for the contact grid (more than " +
                     std::to_string(static_cast<std::int64_t>(kMaxGridCells)) + " cells of " +
                     std::to_string(cell_m) + " m); shrink domain.min/domain.max");
  }
}

double skin_of(const CaseConfig& c, double max_radius_m) {
  return c.neighbours.skin_m.value_or(kDefaultSkinFraction * 2 * max_radius_m);
}

// Wall time, for communication: waiting for a message burns no CPU in the model of the paper,
// but Open MPI polls, so thread CPU time would count waiting as work.
using comm::wall_time_s;
// Reproducible mode sums the pairs exactly (engine/exact_sum); the default mode in list order.
std::optional<ExactPairSums> exact_pair_sums(const CaseConfig& c, double max_radius_m) {
  if (!c.decomposition.reproducible) return std::nullopt;
  return ExactPairSums::for_law(particle_pair(c), max_radius_m);
}
}  // namespace

std::vector<ParticleSpec> round_robin_share(const std::vector<ParticleSpec>& all, MPI_Comm comm) {
  const auto rank = static_cast<std::size_t>(rank_of(comm));
  const auto size = static_cast<std::size_t>(size_of(comm));
  std::vector<ParticleSpec> share;
  share.reserve(all.size() / size + 1);
  for (std::size_t i = rank; i < all.size(); i += size) share.push_back(all[i]);
  return share;
}

double max_radius(const std::vector<ParticleSpec>& particles) {
  double r = 0;
  for (const ParticleSpec& p : particles) r = std::max(r, p.radius_m);
  return r;
}

Simulation::Simulation(const CaseConfig& config, const std::vector<ParticleSpec>& particles,
                       MPI_Comm comm)
    : Simulation(config, store_of(config, particles), SavedRun{}, false, comm) {}

Simulation::Simulation(const CaseConfig& config, std::vector<ParticleSpec>&& particles,
                       MPI_Comm comm)
    : Simulation(config, store_of(config, std::move(particles)), SavedRun{}, false, comm) {}

Simulation::Simulation(const CaseConfig& config, ParticleStore locals, SavedRun saved,
                       MPI_Comm comm)
    : Simulation(config, std::move(locals), saved, true, comm) {}

Simulation::Simulation(const CaseConfig& config, ParticleStore locals, SavedRun saved,
                       bool restarted, MPI_Comm comm)
    : config_(config),
      comm_(comm),
      dt_s_(config.time_step_s),
      max_radius_m_(global_max_radius(config, locals, saved.max_radius_m, comm)),
      cell_size_m_(contact_cell_size_m(max_radius_m_) + skin_of(config, max_radius_m_)),
      decomposition_(config.domain_min, config.domain_max,
                     rank_grid(config, size_of(comm), cell_size_m_), cell_size_m_, rank_of(comm)),
      store_(std::move(locals)),
      walls_(make_walls(config.walls)),
      list_(skin_of(config, max_radius_m_), history_width(config.contacts)),
      forces_(HertzMindlin(particle_pair(config)), HertzMindlin(wall_pair(config)), config.gravity,
              walls_, exact_pair_sums(config, max_radius_m_)),
      integrator_(make_integrator(config.integrator, particle_pair(config).restitution < 1 ||
                                                         wall_pair(config).restitution < 1)),
      exchange_(comm),
      balancer_(config.decomposition, comm),
      memory_peak_(comm),
      step_(saved.step),
      time_s_(static_cast<double>(saved.step) * config.time_step_s),
      last_resort_step_(saved.step - kResortInterval),  // the first build sorts
      restarted_(restarted) {
  if (store_.n_ghost() != 0) throw std::logic_error("Simulation: initial particles with ghosts");
  store_.set_gear_derivatives(config.integrator == IntegratorKind::kGear5);
  // A rank that starts empty takes in migrants: their masses follow from the density.
  store_.set_density_kg_m3(config.particle_material.density_kg_m3);
  store_.history.set_width(history_width(config.contacts));
  // The whole domain must fit the grid's cell indices, whatever part of it a box covers later.
  make_grid(config, config.domain_min, config.domain_max, cell_size_m_);
  place_initial_planes();
  exchange_.migrate(store_, decomposition_);
}

void Simulation::place_initial_planes() {
  // Equal particle counts per box, as the paper's master process splits the domain.
  const std::vector<double> unit(store_.n_local(), 1.0);
  std::vector<double> coord(store_.n_local());
  for (int a = 0; a < 3; ++a) {
    if (decomposition_.grid()[a] < 2) continue;
    for (std::size_t i = 0; i < coord.size(); ++i) coord[i] = store_.x[i][a];
    decomposition_.set_planes(
        a, balanced_planes(coord, unit, config_.domain_min[a], config_.domain_max[a],
                           decomposition_.grid()[a], cell_size_m_, comm_));
  }
}

void Simulation::collectively(const std::function<void()>& work) const {
  // A failure on one rank must stop every rank at the same step: a rank that went on alone
  // would wait forever in the next exchange.
  comm::collectively(comm_, work, step_context());
}

void Simulation::fit_grid_to_particles() {
  const std::optional<Box> region = grid_region(
      store_.x, grid_ ? std::optional<Box>(grid_box_) : std::nullopt, decomposition_.my_box(),
      Box{config_.domain_min, config_.domain_max}, cell_size_m_);
  if (!region) return;
  // The old grid goes first: emplace would build the new one while the old is still held.
  wall_index_.reset();
  grid_.reset();
  grid_.emplace(make_grid(config_, region->lo, region->hi, cell_size_m_));
  wall_index_.emplace(*grid_, walls_,
                      NeighborList::wall_index_reach_m(max_radius_m_, list_.skin_m()));
  grid_box_ = *region;
}

void Simulation::exchange_for_build(double& comm_s) {
  // The springs go back to their owners, which may now move to other ranks.
  list_.hand_history_back(store_);
  store_.clear_ghosts();
  double start = wall_time_s();
  exchange_.migrate(store_, decomposition_);
  comm_s += wall_time_s() - start;
  clock_.stamp(Phase::kMigrate);
  if (step_ - last_resort_step_ >= kResortInterval) {
    resort();
    last_resort_step_ = step_;
  }
  clock_.stamp(Phase::kResort);
  start = wall_time_s();
  exchange_.build_ghosts(store_, decomposition_, cell_size_m_, list_.idle_storage());
  comm_s += wall_time_s() - start;
  clock_.stamp(Phase::kGhostBuild);
}

void Simulation::build_list() {
  fit_grid_to_particles();
  // Migration's and the ghost build's buffers are gone; the list is about to be made anew.
  release_free_heap_pages();
  list_.build(store_, *grid_, *wall_index_, walls_, time_s_);
}

void Simulation::rebuild(double& comm_s) {
  collectively([&] { exchange_for_build(comm_s); });
  clock_.stamp(Phase::kBuildAgree);
  // The list is this rank's own work, with no message: a failure in it is reported at the next
  // step's reduction, as a force evaluation's is. A rank whose build takes longer (more
  // particles, fewer contacts) then catches up in the forces instead of holding the others
  // here, so that the build's imbalance and the forces' cancel rather than add up.
  try {
    build_list();
  } catch (const std::exception& e) {
    pending_failure_ = step_context() + e.what();
  }
  clock_.stamp(Phase::kListBuild);
  memory_peak_.start_sample();
  clock_.stamp(Phase::kBuildAgree);
}

double Simulation::peak_total_anonymous_bytes() {
  return memory_peak_.peak_bytes();
}

void Simulation::evaluate_forces(double spring_dt_s) {
  last_contacts_ = forces_.compute(store_, list_, time_s_, spring_dt_s);
  clock_.stamp(Phase::kForces);
}

void Simulation::notify_start() {
  started_ = true;
  clock_.mark();
  double comm_s = 0;
  rebuild(comm_s);
  collectively([&] {
    if (!pending_failure_.empty()) throw RunError(std::exchange(pending_failure_, {}));
  });
  if (restarted_) {
    // The saved accelerations and springs are those the uninterrupted run had after its last
    // correction; evaluating forces here would rotate every spring once more.
    for (Observer* o : observers_) o->on_start(view());
    return;
  }
  // Forces of the initial state, without advancing the springs: a start in contact (or a
  // restart) must not add a spring increment that the uninterrupted run never made.
  collectively([&] {
    try {
      evaluate_forces(0.0);
    } catch (const RunError& e) {
      throw RunError("at the start: " + std::string(e.what()));
    }
  });
  integrator_->initialise(store_);
  for (Observer* o : observers_) o->on_start(view());
}

Displacements Simulation::agree_on_failures_and_displacement(const std::string& failure,
                                                             const Displacements& moved) {
  // One reduction a step: whether any rank failed (here or in the last force evaluation), how
  // far the particles have moved since the list was built, and whether any rank was asked to
  // stop (a signal, the wall-time limit): every rank then stops after this same step.
  constexpr int kMoved = Displacements::kDoubles;
  std::array<double, 2 + kMoved> mine{failure.empty() ? 0.0 : 1.0,
                                      static_cast<double>(local_stop_request())};
  const std::array<double, kMoved> m = moved.as_doubles();
  std::copy(m.begin(), m.end(), mine.begin() + 2);
  std::array<double, 2 + kMoved> all{};
  MPI_Allreduce(mine.data(), all.data(), 2 + kMoved, MPI_DOUBLE, MPI_MAX, comm_);
  if (!failure.empty()) throw RunError(failure);
  if (all[0] > 0) throw PeerFailure(step_context() + "another rank failed");
  if (stop_ == 0) stop_ = static_cast<int>(all[1]);
  std::array<double, kMoved> merged;
  std::copy(all.begin() + 2, all.end(), merged.begin());
  return Displacements::from_doubles(merged);
}

bool Simulation::rebuild_due(const Displacements& moved) {
  // The list measures displacements from its build positions rounded to single precision,
  // each off by at most kBuildPositionRounding |x|, and |x| is bounded by the domain's corners.
  const double largest_x_m =
      config_.domain_min.cwiseAbs().cwiseMax(config_.domain_max.cwiseAbs()).norm();
  const double rounding_m = kBuildPositionRounding * largest_x_m;
  const bool building = list_.outdated(moved, rounding_m);
  if (!building) list_.activate_tiers_if_due(moved, rounding_m);
  list_.follow(moved);  // a build makes the shift zero again
  // Moved planes need migration and new ghosts; balancing is collective, at the same steps.
  // It waits for a build that is due anyway, so that a move costs no build of its own.
  bool planes_moved = false;
  if (balancer_.due(building))
    collectively([&] { planes_moved = balancer_.rebalance_if_needed(store_, decomposition_); });
  clock_.stamp(Phase::kRebalance);
  return building || planes_moved;
}

void Simulation::step() {
  if (!started_) notify_start();
  clock_.mark();
  double compute_s = thread_cpu_time_s();
  integrator_->predict(store_, dt_s_);
  ++step_;
  time_s_ = static_cast<double>(step_) * dt_s_;  // not a running sum, which drifts
  compute_s = thread_cpu_time_s() - compute_s;
  clock_.stamp(Phase::kPredict);
  // The ghosts' new x, v, w travel while this rank checks its state and waits in the reduction
  // (MPI moves them there, both ranks being in an MPI call).
  double start = wall_time_s();
  exchange_.start_ghost_update(store_);
  double comm_s = wall_time_s() - start;
  clock_.stamp(Phase::kGhostPost);

  const double check_start = thread_cpu_time_s();
  Displacements moved;
  std::string failure = std::exchange(pending_failure_, {});
  if (failure.empty()) failure = check_state(moved);
  compute_s += thread_cpu_time_s() - check_start;
  clock_.stamp(Phase::kCheck);

  // Compute time excludes every MPI call: waiting ranks poll, which thread CPU time would count
  // as work.
  start = wall_time_s();
  bool rebuilding = false;
  try {
    moved = agree_on_failures_and_displacement(failure, moved);
    comm_s += wall_time_s() - start;
    clock_.stamp(Phase::kReduce);
    rebuilding = rebuild_due(moved);
  } catch (...) {
    exchange_.finish_ghost_update(store_);  // no message left pending
    throw;
  }
  // The update has mostly arrived in the reduction; taken whole now, it makes the reduction
  // the step's one meeting. Waited for after the pairs of two locals instead, it made two: a
  // rank with more particles and fewer contacts waited at one, the other rank at the other
  // (docs/performance_history_17.md). Superseded by the new ghosts at a build.
  start = wall_time_s();
  exchange_.finish_ghost_update(store_);
  comm_s += wall_time_s() - start;
  clock_.stamp(Phase::kGhostWait);
  if (rebuilding) {
    // The CPU time of a build less its messages (polled, so CPU time there is wall time).
    const double build_start = thread_cpu_time_s();
    double build_comm_s = 0;
    rebuild(build_comm_s);
    comm_s += build_comm_s;
    compute_s += std::max(0.0, thread_cpu_time_s() - build_start - build_comm_s);
  }
  const double forces_start = thread_cpu_time_s();
  // A failure here is reported at the next step's reduction (or at finish), with this step
  // named, so that a step stays one collective.
  try {
    if (pending_failure_.empty()) evaluate_forces(dt_s_);  // else no list
  } catch (const std::exception& e) {
    pending_failure_ = step_context() + e.what();
  }
  if (pending_failure_.empty()) integrator_->correct(store_, dt_s_);
  clock_.stamp(Phase::kCorrect);
  last_compute_time_s_ = compute_s + (thread_cpu_time_s() - forces_start);
  last_comm_time_s_ = comm_s;
  balancer_.record(last_compute_time_s_, store_);
  for (Observer* o : observers_) o->on_step(view());
  clock_.stamp(Phase::kObservers);
}

void Simulation::run_until(double end_time_s) {
  advance_until(end_time_s);
  finish();
}

void Simulation::advance_until(double end_time_s) {
  if (!started_) notify_start();
  const auto steps = static_cast<std::int64_t>(std::llround(end_time_s / dt_s_));
  while (step_ < steps && stop_ == 0) step();
}

void Simulation::finish() {
  if (!started_) notify_start();
  agree_on_failures_and_displacement(std::exchange(pending_failure_, {}), Displacements{});
  for (Observer* o : observers_) o->on_finish(view());
}

void Simulation::assign_layers_by_height(int layers) {
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (std::size_t i = 0; i < store_.n_local(); ++i) {
    lo = std::min(lo, store_.x[i].z());
    hi = std::max(hi, store_.x[i].z());
  }
  MPI_Allreduce(MPI_IN_PLACE, &lo, 1, MPI_DOUBLE, MPI_MIN, comm_);
  MPI_Allreduce(MPI_IN_PLACE, &hi, 1, MPI_DOUBLE, MPI_MAX, comm_);
  const double band = (hi - lo) / layers;
  for (std::size_t i = 0; i < store_.n_local(); ++i)
    store_.layer[i] =
        band > 0 ? std::min(layers - 1, static_cast<int>((store_.x[i].z() - lo) / band)) : 0;
}

int Simulation::schedule_gate_removal(const std::string& gate, double at_s) {
  int count = 0;
  for (PolygonWall& w : walls_) {
    if (w.name() != gate && !w.name().starts_with(gate + ".")) continue;
    w.set_remove_at_s(at_s);
    ++count;
  }
  if (count > 0) gate_open_time_s_ = at_s;
  return count;
}

std::string Simulation::step_context() const {
  std::ostringstream out;
  out << "step " << step_ << " (t = " << time_s_ << " s): ";
  return out.str();
}

std::string Simulation::check_state(Displacements& moved) const {
  moved = list_.displacements(store_);
  // Walls keep particles in; the domain box only bounds the cell grid, so leaving it is an
  // error. The fast pass (engine/state_check); only when it fails is each particle looked at
  // closely.
  const std::size_t n = store_.n_local();
  const Vec3 lo = config_.domain_min, hi = config_.domain_max;
  if (all_finite_and_inside(std::span(store_.x).first(n), std::span(store_.v).first(n),
                            std::span(store_.w).first(n), lo, hi))
    return {};
  for (std::size_t i = 0; i < n; ++i) {
    const bool finite =
        store_.x[i].allFinite() && store_.v[i].allFinite() && store_.w[i].allFinite();
    if (finite && inside_closed_box(store_.x[i], lo, hi)) continue;
    std::ostringstream msg;
    msg << step_context() << "particle " << store_.id[i];
    if (!finite)
      msg << " has a non-finite state (the run went unstable; is time.step too large?)";
    else
      msg << " left the domain at (" << store_.x[i].x() << ", " << store_.x[i].y() << ", "
          << store_.x[i].z() << ") m with velocity (" << store_.v[i].x() << ", " << store_.v[i].y()
          << ", " << store_.v[i].z() << ") m/s";
    return msg.str();
  }
  // Not reached: the fast pass fails only where the loop above finds a particle. Reported, not
  // thrown, so that every rank still stops at this step's reduction.
  return step_context() + "the state check failed where no particle does (a bug in grainflow)";
}

void Simulation::resort() {
  // Called between migration and the ghost build, when the store holds no ghosts: the cells of
  // this rank's grid (z, then y, then x), so that neighbours are close in memory.
  if (!grid_) fit_grid_to_particles();  // the first build: no grid yet
  if (!grid_) return;                   // no local particle
  const std::size_t n = store_.n_local();
  std::vector<std::size_t> order = faulted_in_vector<std::size_t>(n);
  // The grid's counting sort (stable: ties in index order), binned again at the list build.
  grid_->bin(std::span(store_.x).first(n));
  const std::span<const std::uint32_t> sorted = grid_->sorted();
  std::copy(sorted.begin(), sorted.end(), order.begin());
  store_.permute_locals(order);
}

void Simulation::store_history() const {
  // The histories are a copy of the list's springs, not part of the simulated state.
  list_.store_history(const_cast<ParticleStore&>(store_));
}

std::size_t Simulation::memory_bytes() const {
  return store_.memory_bytes() + list_.memory_bytes();
}

SimulationView Simulation::view() const {
  return SimulationView{step_,
                        time_s_,
                        store_,
                        walls_,
                        config_,
                        last_contacts_,
                        last_compute_time_s_,
                        last_comm_time_s_,
                        decomposition_,
                        balancer_.rebalances(),
                        balancer_.imbalance(),
                        comm_,
                        [this] { store_history(); },
                        gate_open_time_s_,
                        exchange_.traffic(),
                        list_builds(),
                        max_radius_m_};
}

double Simulation::kinetic_energy_j() const {
  double local = store_.kinetic_energy_j(), total = 0;
  MPI_Allreduce(&local, &total, 1, MPI_DOUBLE, MPI_SUM, comm_);
  return total;
}

std::int64_t Simulation::particle_count() const {
  std::int64_t local = static_cast<std::int64_t>(store_.n_local()), total = 0;
  MPI_Allreduce(&local, &total, 1, MPI_INT64_T, MPI_SUM, comm_);
  return total;
}

}  // namespace grainflow
