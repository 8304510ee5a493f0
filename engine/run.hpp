#pragma once
// A whole run of a case: set-up, the time loop, and the closing summary.
#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <ostream>
#include <span>
#include <string>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/observer.hpp"
#include "engine/phase_clock.hpp"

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
  std::int64_t list_builds = 0;  ///< neighbour-list builds in this run
  /// Wall time of each phase of the time loop over the ranks (engine/phase_clock.hpp), and
  /// each rank's.
  std::array<PhaseSpread, kPhaseCount> phases{};
  std::vector<PhaseSeconds> phases_by_rank;
  // Memory, summed over ranks: the peak resident size, what was resident before the particles
  // were made (libraries, MPI), the same two of the anonymous memory (heap and private
  // mappings, without the shared libraries' pages), and the engine's particle, contact and
  // list arrays at the end. The anonymous peak is the largest sum at one list build; each
  // rank's own peak, summed, is also kept (the ranks reach theirs at different steps, when
  // moved planes have shifted particles between them).
  double peak_resident_bytes = 0;
  double resident_before_particles_bytes = 0;
  double peak_anonymous_bytes = 0;
  double peak_anonymous_sum_of_ranks_bytes = 0;
  double anonymous_before_particles_bytes = 0;
  double engine_bytes = 0;
  /// (anonymous peak - anonymous before) / particles: what each particle costs at the peak, B.
  double bytes_per_particle = 0;
  /// As bytes_per_particle, from each rank's own peak, summed.
  double bytes_per_particle_sum_of_ranks = 0;
  // Set only with a [discharge] table; otherwise 0 and left out of summary.json.
  bool has_discharge = false;
  double discharged_mass_kg = 0;       ///< mass below the orifice plane at the end
  double discharge_rate_kg_per_s = 0;  ///< steady rate, fitted over 20-80 % of that mass
  double beverloo_rate_kg_per_s = 0;   ///< C = 0.58, k = 1.5; a square's area form (discharge.hpp)
  double beverloo_orifice_diameter_m = 0;  ///< D0: the circle's diameter or the square's side
  bool circular_orifice = false;
  // Set only with a [filling] table.
  bool has_filling = false;
  double settled_time_s = 0;         ///< when the bed was found settled
  double gate_open_time_s = 0;       ///< when the gate opened
  double filling_wall_time_s = 0;    ///< wall time of the filling in this run (0 after a restart)
  double discharge_wall_time_s = 0;  ///< wall time from the gate's opening to the end
  std::string restarted_from;        ///< the checkpoint this run continued, if any
  /// Why the run stopped before its end (engine/stop_request.hpp), 0 if it did not; then
  /// stop_checkpoint is the checkpoint it wrote, which --restart continues.
  int stop_request = 0;
  std::string stop_checkpoint;
  std::int64_t start_step = 0;  ///< the step it started at (0 unless restarted)
};

/// Checks that a case can run on `ranks` ranks: builds the initial particles, the walls and the
/// grid, and lays out the decomposition (throws InputError).
void check_case(const CaseConfig& config, int ranks);
/// The rank count `grainflow check` assumes: the case's decomposition.grid, or the ranks at hand.
int default_check_ranks(const CaseConfig& config, MPI_Comm comm);

/// Runs the case to its end time with the given extra observers; rank 0 logs to `log` and
/// writes output_dir/diagnostics.csv. Throws InputError for a case that cannot start (or a
/// checkpoint that cannot be continued) and RunError for a run that fails. With
/// config.discharge, it also writes output_dir/discharge.csv and fills the discharge fields of
/// the summary. With config.filling it fills until settled, writes output_dir/filled.h5, and
/// opens the gate; with output.checkpoint_interval it keeps output_dir/checkpoint.h5 current
/// (or numbered ones, output.checkpoint_keep). A stop request (a signal, the wall-time limit)
/// ends the run early on every rank after the same step, with a checkpoint (stop_request and
/// stop_checkpoint in the summary). With `restart` (a checkpoint, or a directory: its newest
/// readable one), the run continues from it instead of the case's particles.
RunSummary run_case(const CaseConfig& config, MPI_Comm comm,
                    const std::filesystem::path& output_dir, std::span<Observer* const> observers,
                    std::ostream& log, const std::optional<std::filesystem::path>& restart = {});

/// Writes the summary as JSON (rank 0 only should call it).
void write_summary_json(const RunSummary& s, const std::filesystem::path& file);

}  // namespace grainflow
