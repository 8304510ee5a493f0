#pragma once
// A whole run of a case: set-up, the time loop, and the closing summary.
#include <array>
#include <cstdint>
#include <filesystem>
#include <ostream>
#include <span>
#include <string>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/observer.hpp"

namespace grainflow {

/// What DIR/summary.json records of a run.
struct RunSummary {
  std::string case_name;
  int ranks = 0;
  std::array<int, 3> grid{1, 1, 1};  ///< ranks along x, y, z
  std::int64_t particles_initial = 0;
  std::int64_t particles_final = 0;
  std::int64_t steps = 0;
  double simulated_time_s = 0;
  double wall_time_s = 0;
  double particle_steps_per_second = 0;
  double kinetic_energy_final_j = 0;
  double imbalance_final = 1;  ///< max / mean compute time over ranks, last load window
  std::int64_t rebalances = 0;
  // Set only with a [discharge] table; otherwise 0 and left out of summary.json.
  bool has_discharge = false;
  double discharged_mass_kg = 0;           ///< mass below the orifice plane at the end
  double discharge_rate_kg_per_s = 0;      ///< steady rate, fitted over 20-80 % of that mass
  double beverloo_rate_kg_per_s = 0;       ///< C = 0.58, k = 1.5, D0 = the hydraulic diameter
  double beverloo_orifice_diameter_m = 0;  ///< the D0 used: hydraulic diameter of the orifice
};

/// Checks that a case can run on `ranks` ranks: builds the initial particles, the walls and the
/// grid, and lays out the decomposition (throws InputError).
void check_case(const CaseConfig& config, int ranks);
/// The rank count `grainflow check` assumes: the case's decomposition.grid, or the ranks at hand.
int default_check_ranks(const CaseConfig& config, MPI_Comm comm);

/// Runs the case to its end time with the given extra observers; rank 0 logs to `log` and
/// writes output_dir/diagnostics.csv. Throws InputError for a case that cannot start and
/// RunError for a run that fails. With config.discharge, it also writes output_dir/discharge.csv
/// and fills the discharge fields of the summary.
RunSummary run_case(const CaseConfig& config, MPI_Comm comm,
                    const std::filesystem::path& output_dir, std::span<Observer* const> observers,
                    std::ostream& log);

/// Writes the summary as JSON (rank 0 only should call it).
void write_summary_json(const RunSummary& s, const std::filesystem::path& file);

}  // namespace grainflow
