#include "engine/run.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <iomanip>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "engine/checkpoint.hpp"
#include "engine/checkpoint_series.hpp"
#include "engine/checkpoint_writer.hpp"
#include "engine/communicator.hpp"
#include "engine/diagnostics.hpp"
#include "engine/discharge.hpp"
#include "engine/errors.hpp"
#include "engine/filling.hpp"
#include "engine/memory_usage.hpp"
#include "engine/particle_generator.hpp"
#include "engine/progress_log.hpp"
#include "engine/simulation.hpp"
#include "engine/stop_request.hpp"
#include "engine/walls.hpp"

namespace grainflow {

namespace {
// The case name is the only free text in the summary.
std::string json_string(const std::string& text) {
  std::string out = "\"";
  for (const char ch : text) {
    if (ch == '"' || ch == '\\') out += '\\';
    if (static_cast<unsigned char>(ch) >= 0x20) out += ch;
  }
  return out + "\"";
}

// A particle that starts inside a wall would be shot out by a huge overlap force.
void require_clear_of_walls(const CaseConfig& config, const std::vector<ParticleSpec>& particles,
                            const std::vector<PolygonWall>& walls) {
  for (const ParticleSpec& p : particles)
    for (const PolygonWall& w : walls)
      if (w.present_at(0) && w.distance(p.position) < p.radius_m)
        throw InputError(config.source_path + ": particles: particle " + std::to_string(p.id) +
                         " starts overlapping wall \"" + w.name() +
                         "\"; keep particles.region_min/region_max a radius clear of the walls");
}

// The simulation of a case from its generated particles, checked against its walls. Every
// rank makes only its share, a block of consecutive ones (the generator is deterministic);
// the simulation then sends each to the owner of its box.
std::unique_ptr<Simulation> make_simulation(const CaseConfig& config, MPI_Comm comm) {
  std::vector<ParticleSpec> share;
  comm::collectively(comm, [&] {
    share = generate_particles(config, ParticleShare{rank_of(comm), size_of(comm)});
    require_clear_of_walls(config, share, make_walls(config.walls));
  });
  return std::make_unique<Simulation>(config, std::move(share), comm);
}

// A simulation and what the run knows of its past.
struct Start {
  std::unique_ptr<Simulation> simulation;
  std::optional<double> settled_time_s;
  std::filesystem::path restarted_from;
};

// A checkpoint as read, before it is checked against the case.
struct Saved {
  std::filesystem::path file;
  CheckpointMeta meta;
  ParticleStore locals;
};

Saved read_saved(const std::filesystem::path& file, MPI_Comm comm) {
  Saved saved{file, {}, {}};
  saved.meta = read_checkpoint(file, saved.locals, comm);
  return saved;
}

// The simulation a checkpoint saved, checked against the case it is to continue under.
Start restart_simulation(const CaseConfig& config, Saved saved, MPI_Comm comm) {
  const std::filesystem::path& file = saved.file;
  const CheckpointMeta& meta = saved.meta;
  require_compatible(file, meta, config);
  if (meta.settled_time_s && !config.filling)
    throw InputError(file.string() + ": the checkpoint is of a filled bed (settled at t = " +
                     std::to_string(*meta.settled_time_s) + " s), but " + config.source_path +
                     " has no [filling] table to say when its gate opens");
  return {std::make_unique<Simulation>(config, std::move(saved.locals),
                                       SavedRun{meta.step, meta.max_radius_m}, comm),
          meta.settled_time_s, file};
}

// --restart DIR: the newest checkpoint in DIR that reads, saying which were skipped and why
// (read_checkpoint refuses a damaged one alike on every rank).
Saved read_newest(const std::filesystem::path& dir, MPI_Comm comm, std::ostream& log) {
  std::string names;  // rank 0's list, one a line, so that every rank tries the same files
  if (is_root(comm))
    for (const std::filesystem::path& f : restart_candidates(dir)) names += f.string() + "\n";
  names = comm::broadcast(names, 0, comm);
  std::string skipped;
  for (std::size_t at = 0, next = 0; at < names.size(); at = next + 1) {
    next = names.find('\n', at);
    const std::filesystem::path file = names.substr(at, next - at);
    try {
      Saved saved = read_saved(file, comm);
      if (is_root(comm)) {
        if (!skipped.empty()) log << "restart: skipped " << skipped << std::endl;
        log << "restart: " << dir.string() << ": continuing from the newest readable checkpoint, "
            << file.string() << " (step " << saved.meta.step << ")" << std::endl;
      }
      return saved;
    } catch (const InputError& e) {
      skipped += (skipped.empty() ? "" : "; ") + std::string(e.what());
    }
  }
  throw InputError(
      "--restart " + dir.string() + ": no readable checkpoint in the directory" +
      (skipped.empty() ? " (no checkpoint*.h5 or filled.h5 there)" : " (skipped " + skipped + ")"));
}

// Particles from a file may overlap within particles.max_initial_overlap: a run says how deep,
// as `grainflow check` does. Rank 0 reads the file again (it has left memory by now); a failure
// there stops every rank.
void log_initial_overlap(const CaseConfig& config, MPI_Comm comm, std::ostream& log) {
  std::string note;
  comm::collectively(comm, [&] {
    if (is_root(comm)) note = initial_overlap_note(config);
  });
  if (!note.empty()) log << note << std::endl;
}

Start begin_run(const CaseConfig& config, const std::optional<std::filesystem::path>& restart,
                MPI_Comm comm, std::ostream& log) {
  if (!restart) {
    Start start{make_simulation(config, comm), std::nullopt, {}};
    log_initial_overlap(config, comm, log);
    return start;
  }
  const bool dir =
      comm::broadcast(is_root(comm) && std::filesystem::is_directory(*restart), 0, comm) != 0;
  return restart_simulation(
      config, dir ? read_newest(*restart, comm, log) : read_saved(*restart, comm), comm);
}

using comm::seconds_since;
using comm::sum;
}  // namespace

int default_check_ranks(const CaseConfig& config, MPI_Comm comm) {
  if (config.decomposition.grid) {
    const std::array<int, 3>& g = *config.decomposition.grid;
    return g[0] * g[1] * g[2];
  }
  int size = 1;
  MPI_Comm_size(comm, &size);
  return size;
}

void check_case(const CaseConfig& config, int ranks) {
  // The particles, walls and grid are checked by building the simulation; the decomposition
  // is checked for the rank count the case will run on.
  // Each rank builds the whole case on its own (MPI_COMM_SELF), whatever the rank count at hand.
  CaseConfig here = config;
  here.decomposition.grid.reset();
  const std::unique_ptr<Simulation> sim = make_simulation(here, MPI_COMM_SELF);
  if (ranks < 1)
    throw InputError("--ranks " + std::to_string(ranks) + ": expected at least 1 rank");
  rank_grid(config, ranks, sim->cell_size_m());
}

namespace {

// The run's own observers: progress, diagnostics, discharge and checkpoints.
struct RunObservers {
  RunObservers(const CaseConfig& config, const std::filesystem::path& output_dir, std::ostream& log)
      : progress(log, config.output.progress_interval_s),
        diagnostics(output_dir / "diagnostics.csv", config.output.diagnostics_interval_s),
        checkpoints(output_dir, config.output.checkpoint_interval_s, config.time_step_s,
                    config.output.checkpoint_keep) {
    if (config.discharge)
      discharge.emplace(output_dir / "discharge.csv", config.discharge->plane_z_m,
                        config.discharge->interval_s);
  }
  void attach(Simulation& sim) {
    sim.add_observer(progress);
    sim.add_observer(diagnostics);
    if (discharge) sim.add_observer(*discharge);
    sim.add_observer(checkpoints);
  }

  ProgressLog progress;
  DiagnosticsCsv diagnostics;
  std::optional<DischargeMonitor> discharge;
  CheckpointWriter checkpoints;  // with no interval, it writes only when a run is stopped
};

// The filling phase (unless the checkpoint was filled already), then when the gate opens and
// the run ends; false when a stop request ended the filling.
bool fill(const CaseConfig& config, Simulation& sim, Start& begin, RunObservers& o,
          const std::filesystem::path& output_dir, RunSummary& s, double& end_time_s,
          std::ostream& log) {
  const FillingConfig& f = *config.filling;
  const MPI_Comm comm = sim.view().comm;
  s.has_filling = true;
  if (!begin.settled_time_s) {
    const FillingOutcome filled = fill_until_settled(sim, f);
    if (filled.stopped) return false;
    begin.settled_time_s = filled.settled_time_s;
    s.filling_wall_time_s = filled.wall_time_s;
    sim.assign_layers_by_height(config.particles.layers);
    o.checkpoints.set_settled_time(filled.settled_time_s);
    save_checkpoint(output_dir / "filled.h5", sim.view(), filled.settled_time_s);
    if (is_root(comm))
      log << "filled: settled at t = " << filled.settled_time_s << " s (kinetic energy "
          << filled.kinetic_energy_j << " J) after " << filled.wall_time_s
          << " s wall; layers assigned by height; saved " << (output_dir / "filled.h5").string()
          << std::endl;
  }
  s.settled_time_s = *begin.settled_time_s;
  s.gate_open_time_s = s.settled_time_s + f.open_delay_s;
  sim.schedule_gate_removal(f.gate, s.gate_open_time_s);
  end_time_s = s.gate_open_time_s + f.discharge_time_s;
  if (is_root(comm))
    log << "gate \"" << f.gate << "\" opens at t = " << s.gate_open_time_s
        << " s; the run ends at t = " << end_time_s << " s" << std::endl;
  return true;
}

void summarise_discharge(const CaseConfig& config, const DischargeMonitor& discharge,
                         RunSummary& s) {
  const DischargeConfig& d = *config.discharge;
  s.has_discharge = true;
  s.discharged_mass_kg = discharge.discharged_mass_kg();
  s.discharge_rate_kg_per_s = discharge.steady_rate_kg_per_s();
  const double mean_diameter_m =
      0.5 * (config.particles.diameter_min_m + config.particles.diameter_max_m);
  const double bulk_density = d.packing_fraction * config.particle_material.density_kg_m3;
  s.circular_orifice = d.orifice_shape == OrificeShape::kCircle;
  s.beverloo_orifice_diameter_m =
      s.circular_orifice ? d.orifice_size_m : hydraulic_diameter_m(d.orifice_size_m);
  s.beverloo_rate_kg_per_s =
      s.circular_orifice ? beverloo_rate_kg_per_s(bulk_density, config.gravity.norm(),
                                                  d.orifice_size_m, mean_diameter_m)
                         : beverloo_square_rate_kg_per_s(bulk_density, config.gravity.norm(),
                                                         d.orifice_size_m, mean_diameter_m);
}

// Resident and anonymous memory summed over ranks, bytes.
struct MemoryNow {
  double resident = 0, anonymous = 0;
};

MemoryNow memory_before_particles(MPI_Comm comm) {
  return {sum(static_cast<double>(resident_bytes()), comm),
          sum(static_cast<double>(anonymous_resident_bytes()), comm)};
}

void summarise_end(Simulation& sim, const MemoryNow& before, RunSummary& s) {
  const MPI_Comm comm = sim.view().comm;
  s.particles_final = sim.particle_count();
  s.steps = sim.step_count();
  s.simulated_time_s = sim.time_s();
  s.particle_steps_per_second =
      s.wall_time_s > 0
          ? static_cast<double>(s.particles_initial * (s.steps - s.start_step)) / s.wall_time_s
          : 0;
  s.kinetic_energy_final_j = sim.kinetic_energy_j();
  s.rebalances = sim.rebalances();
  s.phases_by_rank = phase_seconds_by_rank(sim.phase_clock(), comm);
  s.phases = phase_spreads(s.phases_by_rank);
  s.resident_before_particles_bytes = before.resident;
  s.peak_resident_bytes = sum(static_cast<double>(peak_resident_bytes()), comm);
  s.anonymous_before_particles_bytes = before.anonymous;
  s.peak_anonymous_bytes = sim.peak_total_anonymous_bytes();
  s.peak_anonymous_sum_of_ranks_bytes = sum(static_cast<double>(peak_anonymous_bytes()), comm);
  s.engine_bytes = sum(static_cast<double>(sim.memory_bytes()), comm);
  const auto per_particle = [&](double peak) {
    return s.particles_initial > 0
               ? (peak - before.anonymous) / static_cast<double>(s.particles_initial)
               : 0;
  };
  s.bytes_per_particle = per_particle(s.peak_anonymous_bytes);
  s.bytes_per_particle_sum_of_ranks = per_particle(s.peak_anonymous_sum_of_ranks_bytes);
}

}  // namespace

RunSummary run_case(const CaseConfig& config, MPI_Comm comm,
                    const std::filesystem::path& output_dir, std::span<Observer* const> observers,
                    std::ostream& log, const std::optional<std::filesystem::path>& restart) {
  return_large_blocks_when_freed();
  const MemoryNow before = memory_before_particles(comm);
  if (is_root(comm))
    for (const std::filesystem::path& f : remove_stale_temporaries(output_dir))
      log << "removed " << f.string() << ", left by a run killed while writing a checkpoint"
          << std::endl;
  Start begin = begin_run(config, restart, comm, log);
  Simulation& sim = *begin.simulation;
  RunObservers own(config, output_dir, log);
  if (begin.settled_time_s) own.checkpoints.set_settled_time(*begin.settled_time_s);
  own.attach(sim);
  for (Observer* o : observers) sim.add_observer(*o);

  RunSummary s;
  s.case_name = config.name;
  s.ranks = size_of(comm);
  s.grid = sim.decomposition().grid();
  s.particles_initial = sim.particle_count();
  s.start_step = sim.step_count();
  const std::int64_t builds_before = sim.list_builds();
  s.restarted_from = begin.restarted_from.string();
  const double start = comm::wall_time_s();
  double end_time_s = config.end_time_s;
  const bool filled =
      !config.filling || fill(config, sim, begin, own, output_dir, s, end_time_s, log);
  if (filled && restart && sim.time_s() >= end_time_s - 0.5 * config.time_step_s)
    throw InputError(restart->string() + ": the checkpoint is at t = " +
                     std::to_string(sim.time_s()) + " s, at or past the end of " +
                     config.source_path + " (t = " + std::to_string(end_time_s) + " s)");
  if (filled && config.filling && sim.time_s() < s.gate_open_time_s)
    sim.advance_until(s.gate_open_time_s);
  const double discharge_start = comm::wall_time_s();
  if (filled && sim.stop_request() == 0) sim.advance_until(end_time_s);
  // Stopped: the checkpoint first, before the observers' closing work (a final image, movies),
  // since a second signal, or mpirun's SIGKILL a second after its SIGTERM, may follow.
  s.stop_request = sim.stop_request();
  if (s.stop_request != 0) s.stop_checkpoint = own.checkpoints.save(sim.view()).string();
  sim.finish();
  if (config.filling && filled) s.discharge_wall_time_s = seconds_since(discharge_start);
  s.wall_time_s = seconds_since(start);
  summarise_end(sim, before, s);
  s.imbalance_final = sim.final_imbalance();
  s.list_builds = sim.list_builds() - builds_before;
  if (own.discharge) summarise_discharge(config, *own.discharge, s);
  return s;
}

namespace {
// {"predict": [min, mean, max], ...}: each phase's wall seconds over the ranks.
std::string phases_json(const std::array<PhaseSpread, kPhaseCount>& phases) {
  std::ostringstream out;
  out << std::setprecision(6) << "{";
  for (std::size_t k = 0; k < kPhaseCount; ++k)
    out << (k ? ", " : "") << '"' << phase_name(static_cast<Phase>(k)) << "\": [" << phases[k].min_s
        << ", " << phases[k].mean_s << ", " << phases[k].max_s << "]";
  out << "}";
  return out.str();
}

// {"phase": [rank 0's seconds, rank 1's, ...], ...}
std::string phases_by_rank_json(const std::vector<PhaseSeconds>& by_rank) {
  std::ostringstream out;
  out << std::setprecision(6) << "{";
  for (std::size_t k = 0; k < kPhaseCount; ++k) {
    out << (k ? ", " : "") << '"' << phase_name(static_cast<Phase>(k)) << "\": [";
    for (std::size_t r = 0; r < by_rank.size(); ++r) out << (r ? ", " : "") << by_rank[r][k];
    out << "]";
  }
  out << "}";
  return out.str();
}

// Writes `text` as the whole of `file`, or throws RunError with the reason: a full disk must
// not leave an empty summary behind a run that says it is done.
void write_whole_file(const std::filesystem::path& file, const std::string& text) {
  errno = 0;  // before the open, so that its reason is the one reported
  std::FILE* f = std::fopen(file.c_str(), "w");
  bool ok = f && std::fwrite(text.data(), 1, text.size(), f) == text.size();
  const int write_errno = errno;
  if (f && std::fclose(f) != 0) ok = false;
  if (!ok)
    throw RunError("cannot write " + file.string() + ": " +
                   std::strerror(write_errno ? write_errno
                                 : errno     ? errno
                                             : EIO));
}

std::string summary_json(const RunSummary& s) {
  std::ostringstream out;
  out << std::setprecision(10);
  out << "{\n"
      << "  \"case\": " << json_string(s.case_name) << ",\n"
      << "  \"ranks\": " << s.ranks << ",\n"
      << "  \"rank_grid\": [" << s.grid[0] << ", " << s.grid[1] << ", " << s.grid[2] << "],\n"
      << "  \"particles_initial\": " << s.particles_initial << ",\n"
      << "  \"particles_final\": " << s.particles_final << ",\n"
      << "  \"steps\": " << s.steps << ",\n"
      << "  \"simulated_time_s\": " << s.simulated_time_s << ",\n"
      << "  \"wall_time_s\": " << s.wall_time_s << ",\n"
      << "  \"particle_steps_per_second\": " << s.particle_steps_per_second << ",\n"
      << "  \"kinetic_energy_final_J\": " << s.kinetic_energy_final_j << ",\n"
      << "  \"imbalance_final\": " << s.imbalance_final << ",\n"
      << "  \"rebalances\": " << s.rebalances << ",\n"
      << "  \"neighbour_list_builds\": " << s.list_builds << ",\n"
      << "  \"phase_wall_time_s\": " << phases_json(s.phases) << ",\n"
      << "  \"phase_wall_time_by_rank_s\": " << phases_by_rank_json(s.phases_by_rank) << ",\n"
      << "  \"peak_resident_bytes\": " << s.peak_resident_bytes << ",\n"
      << "  \"resident_before_particles_bytes\": " << s.resident_before_particles_bytes << ",\n"
      << "  \"peak_anonymous_bytes\": " << s.peak_anonymous_bytes << ",\n"
      << "  \"peak_anonymous_sum_of_ranks_bytes\": " << s.peak_anonymous_sum_of_ranks_bytes << ",\n"
      << "  \"anonymous_before_particles_bytes\": " << s.anonymous_before_particles_bytes << ",\n"
      << "  \"engine_bytes\": " << s.engine_bytes << ",\n"
      << "  \"bytes_per_particle\": " << s.bytes_per_particle << ",\n"
      << "  \"bytes_per_particle_sum_of_ranks\": " << s.bytes_per_particle_sum_of_ranks;
  if (s.has_discharge)
    out << ",\n"
        << "  \"discharged_mass_kg\": " << s.discharged_mass_kg << ",\n"
        << "  \"discharge_rate_kg_per_s\": " << s.discharge_rate_kg_per_s << ",\n"
        << "  \"beverloo_rate_kg_per_s\": " << s.beverloo_rate_kg_per_s;
  if (s.has_filling)
    out << ",\n"
        << "  \"settled_time_s\": " << s.settled_time_s << ",\n"
        << "  \"gate_open_time_s\": " << s.gate_open_time_s << ",\n"
        << "  \"filling_wall_time_s\": " << s.filling_wall_time_s << ",\n"
        << "  \"discharge_wall_time_s\": " << s.discharge_wall_time_s;
  out << ",\n  \"interrupted\": " << (s.stop_request != 0 ? "true" : "false");
  if (s.stop_request != 0)
    out << ",\n"
        << "  \"stopped_by\": " << json_string(stop_reason(s.stop_request)) << ",\n"
        << "  \"checkpoint\": " << json_string(s.stop_checkpoint);
  if (!s.restarted_from.empty())
    out << ",\n"
        << "  \"restarted_from\": " << json_string(s.restarted_from) << ",\n"
        << "  \"start_step\": " << s.start_step;
  out << "\n}\n";
  return out.str();
}
}  // namespace

void write_summary_json(const RunSummary& s, const std::filesystem::path& file) {
  write_whole_file(file, summary_json(s));
}

}  // namespace grainflow
