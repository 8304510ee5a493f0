#include "engine/run.hpp"

#include <chrono>
#include <fstream>
#include <iomanip>
#include <memory>
#include <optional>
#include <vector>

#include "engine/diagnostics.hpp"
#include "engine/discharge.hpp"
#include "engine/errors.hpp"
#include "engine/particle_generator.hpp"
#include "engine/progress_log.hpp"
#include "engine/simulation.hpp"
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
// rank generates them all (the generator is deterministic) and starts with every size-th one;
// the simulation then sends each to the owner of its box.
std::unique_ptr<Simulation> make_simulation(const CaseConfig& config, MPI_Comm comm) {
  const std::vector<ParticleSpec> all = generate_particles(config);
  require_clear_of_walls(config, all, make_walls(config.walls));
  return std::make_unique<Simulation>(config, round_robin_share(all, comm), comm);
}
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

RunSummary run_case(const CaseConfig& config, MPI_Comm comm,
                    const std::filesystem::path& output_dir, std::span<Observer* const> observers,
                    std::ostream& log) {
  const std::unique_ptr<Simulation> simulation = make_simulation(config, comm);
  Simulation& sim = *simulation;
  ProgressLog progress(log, config.output.progress_interval_s);
  DiagnosticsCsv diagnostics(output_dir / "diagnostics.csv", config.output.diagnostics_interval_s);
  sim.add_observer(progress);
  sim.add_observer(diagnostics);
  std::optional<DischargeMonitor> discharge;
  if (config.discharge) {
    discharge.emplace(output_dir / "discharge.csv", config.discharge->plane_z_m,
                      config.discharge->interval_s);
    sim.add_observer(*discharge);
  }
  for (Observer* o : observers) sim.add_observer(*o);

  RunSummary s;
  s.case_name = config.name;
  MPI_Comm_size(comm, &s.ranks);
  s.grid = sim.decomposition().grid();
  s.particles_initial = sim.particle_count();
  const auto start = std::chrono::steady_clock::now();
  sim.run_until(config.end_time_s);
  s.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  s.particles_final = sim.particle_count();
  s.steps = sim.step_count();
  s.simulated_time_s = sim.time_s();
  s.particle_steps_per_second =
      s.wall_time_s > 0 ? static_cast<double>(s.particles_initial * s.steps) / s.wall_time_s : 0;
  s.kinetic_energy_final_j = sim.kinetic_energy_j();
  s.imbalance_final = sim.final_imbalance();
  s.rebalances = sim.rebalances();
  if (discharge) {
    const DischargeConfig& d = *config.discharge;
    s.has_discharge = true;
    s.discharged_mass_kg = discharge->discharged_mass_kg();
    s.discharge_rate_kg_per_s = discharge->steady_rate_kg_per_s();
    s.beverloo_orifice_diameter_m = hydraulic_diameter_m(d.orifice_side_m);
    const double mean_diameter_m =
        0.5 * (config.particles.diameter_min_m + config.particles.diameter_max_m);
    s.beverloo_rate_kg_per_s = beverloo_rate_kg_per_s(
        d.packing_fraction * config.particle_material.density_kg_m3, config.gravity.norm(),
        s.beverloo_orifice_diameter_m, mean_diameter_m);
  }
  return s;
}

void write_summary_json(const RunSummary& s, const std::filesystem::path& file) {
  std::ofstream out(file);
  if (!out) throw RunError("cannot write " + file.string());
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
      << "  \"rebalances\": " << s.rebalances;
  if (s.has_discharge)
    out << ",\n"
        << "  \"discharged_mass_kg\": " << s.discharged_mass_kg << ",\n"
        << "  \"discharge_rate_kg_per_s\": " << s.discharge_rate_kg_per_s << ",\n"
        << "  \"beverloo_rate_kg_per_s\": " << s.beverloo_rate_kg_per_s;
  out << "\n}\n";
}

}  // namespace grainflow
