// The grainflow program: `grainflow run CASE`, `grainflow check CASE`.
#include <CLI/CLI.hpp>
#include <algorithm>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include <mpi.h>

#include "engine/case_reader.hpp"
#include "engine/communicator.hpp"
#include "engine/discharge.hpp"
#include "engine/errors.hpp"
#include "engine/material.hpp"
#include "engine/particle_generator.hpp"
#include "engine/run.hpp"
#include "engine/stop_request.hpp"
#ifdef GRAINFLOW_HAVE_INSITU
#include "insitu/catalyst_adaptor.hpp"
#endif

namespace {

using grainflow::rank_of;

// Runs `body` and maps its failure to the exit code every rank returns. A failure on one rank
// reaches the others through the comm layer's first-failure agreement, so no rank waits
// forever; the first failure is printed once (by rank 0), so that an error every rank meets (a
// bad case file) is printed once too.
template <class F>
int guarded(MPI_Comm comm, F&& body) {
  namespace comm_layer = grainflow::comm;
  // Its own communicator, so that the reductions below can never pair with a collective that
  // another rank is still inside.
  MPI_Comm guard = MPI_COMM_NULL;
  MPI_Comm_dup(comm, &guard);
  const comm_layer::Failure first = comm_layer::first_failure(comm_layer::attempt(body), guard);
  if (first.failed() && rank_of(guard) == 0)
    std::cerr << (first.exit_code == grainflow::kExitBadInput ? "grainflow: error: "
                                                              : "grainflow: run failed: ")
              << first.message << std::endl;
  MPI_Comm_free(&guard);
  return first.exit_code;
}

int check(const std::string& case_path, int ranks, MPI_Comm comm) {
  return guarded(comm, [&] {
    const grainflow::CaseConfig config = grainflow::read_case_file(case_path);
    if (ranks == 0) ranks = grainflow::default_check_ranks(config, comm);
    grainflow::check_case(config, ranks);
    const std::string overlap = grainflow::initial_overlap_note(config);
    if (rank_of(comm) == 0)
      std::cout << grainflow::describe_pairs(config) << (overlap.empty() ? "" : overlap + "\n")
                << case_path << ": ok for " << ranks << (ranks == 1 ? " rank" : " ranks")
                << std::endl;
  });
}

// The closing lines of a run that reached its end.
void print_done(const grainflow::RunSummary& s) {
  std::cout << "done: " << s.steps << " steps, " << s.simulated_time_s << " s simulated in "
            << s.wall_time_s << " s wall on " << s.ranks << (s.ranks == 1 ? " rank" : " ranks")
            << ", imbalance " << s.imbalance_final << ", " << s.rebalances << " rebalances, "
            << s.particle_steps_per_second << " particle-steps/s, " << s.list_builds
            << " neighbour-list builds" << std::endl;
  std::cout << std::setprecision(3) << "memory: " << s.bytes_per_particle
            << " B per particle (anonymous memory at its peak less before the particles";
  if (s.ranks > 1)
    std::cout << ", summed over ranks at one list build; " << s.bytes_per_particle_sum_of_ranks
              << " B from each rank's own peak";
  std::cout << "; peak RSS " << s.peak_resident_bytes / 1e9 << " GB on " << s.ranks
            << (s.ranks == 1 ? " rank, " : " ranks, ") << s.resident_before_particles_bytes / 1e9
            << " GB of it before the particles; engine arrays "
            << s.engine_bytes / std::max<double>(1, s.particles_final) << " B per particle)"
            << std::setprecision(6) << std::endl;
  if (s.has_discharge)
    std::cout << "discharge: " << s.discharged_mass_kg << " kg passed, steady rate "
              << s.discharge_rate_kg_per_s << " kg/s; Beverloo (C " << grainflow::kBeverlooC
              << ", k " << grainflow::kBeverlooK << ", "
              << (s.circular_orifice ? "circular orifice, D0 = " : "square orifice of side s = ")
              << s.beverloo_orifice_diameter_m << " m"
              << (s.circular_orifice ? "" : ", W = (4/pi) C rho_b sqrt(g) (s - k d)^2.5")
              << "): " << s.beverloo_rate_kg_per_s << " kg/s" << std::endl;
  if (s.has_filling)
    std::cout << "filling: settled at t = " << s.settled_time_s << " s, " << s.filling_wall_time_s
              << " s wall" << (s.restarted_from.empty() ? "" : " (restarted: filled before)")
              << "; discharge from t = " << s.gate_open_time_s << " s, " << s.discharge_wall_time_s
              << " s wall" << std::endl;
  grainflow::print_phase_table(s.phases, std::cout);
}

// The one line a stopped run ends with: why, the checkpoint, and the command that continues it.
void print_stop(const grainflow::RunSummary& s, const std::string& program,
                const std::string& case_path, const std::filesystem::path& output_dir) {
  std::cout << "grainflow: stopped by " << grainflow::stop_reason(s.stop_request) << " at step "
            << s.steps << " (t = " << s.simulated_time_s << " s); checkpoint " << s.stop_checkpoint
            << "; continue with: "
            << (s.ranks > 1 ? "mpirun -np " + std::to_string(s.ranks) + " " : std::string())
            << program << " run " << case_path << " --output " << output_dir.string()
            << " --restart " << s.stop_checkpoint << std::endl;
}

int run(const std::string& case_path, const std::filesystem::path& output_dir,
        const std::optional<std::filesystem::path>& restart, const std::string& program,
        MPI_Comm comm) {
  int stopped_code = grainflow::kExitSuccess;
  const int code = guarded(comm, [&] {
    const grainflow::CaseConfig config = grainflow::read_case_file(case_path);
    // Rank 0 creates the directory; every rank learns whether it could, so all stop together.
    std::string failure;
    if (rank_of(comm) == 0) {
      std::error_code ec;
      std::filesystem::create_directories(output_dir, ec);
      if (ec) failure = ec.message();
    }
    if (grainflow::comm::broadcast(failure.empty() ? 0 : 1, 0, comm))
      throw grainflow::InputError("--output " + output_dir.string() +
                                  ": cannot create the directory" +
                                  (failure.empty() ? "" : ": " + failure));
    if (rank_of(comm) == 0)
      std::cout << "grainflow " << GRAINFLOW_VERSION << ": case '" << config.name << "' from "
                << case_path << ", output in " << output_dir.string()
                << (restart ? ", restarting from " + restart->string() : std::string())
                << std::endl;
    // The in-situ adaptor lives in this scope, so Catalyst is finalised before MPI_Finalize.
    std::vector<grainflow::Observer*> observers;
#ifdef GRAINFLOW_HAVE_INSITU
    std::unique_ptr<grainflow::insitu::CatalystAdaptor> insitu;
    if (config.insitu) {
      insitu =
          std::make_unique<grainflow::insitu::CatalystAdaptor>(config, comm, output_dir, std::cout);
      observers.push_back(insitu.get());
    }
#else
    if (config.insitu && rank_of(comm) == 0)
      std::cout << "grainflow: note: " << case_path
                << " asks for in-situ output ([insitu]), but this grainflow was built without "
                   "the in-situ layer (GRAINFLOW_INSITU=OFF): the physics runs, no images or "
                   "extracts are written"
                << std::endl;
#endif
    const grainflow::RunSummary summary =
        grainflow::run_case(config, comm, output_dir, observers, std::cout, restart);
    if (summary.stop_request != 0) stopped_code = grainflow::stop_exit_code(summary.stop_request);
    // Rank 0 writes the summary; every rank learns whether it could.
    grainflow::comm::collectively(comm, [&] {
      if (rank_of(comm) == 0) grainflow::write_summary_json(summary, output_dir / "summary.json");
    });
    if (rank_of(comm) == 0 && summary.stop_request != 0)
      print_stop(summary, program, case_path, output_dir);
    else if (rank_of(comm) == 0)
      print_done(summary);
  });
  return code != grainflow::kExitSuccess ? code : stopped_code;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  CLI::App app{"grainflow: parallel DEM simulation of hopper discharge"};
  app.set_version_flag("--version", std::string("grainflow ") + GRAINFLOW_VERSION);
  app.require_subcommand(1);

  std::string case_path;
  std::filesystem::path output_dir = "output";
  CLI::App* run_cmd = app.add_subcommand("run", "run a case");
  run_cmd->add_option("CASE", case_path, "case file (TOML)")->required();
  run_cmd->add_option("--output,-o", output_dir, "directory for summary.json and outputs")
      ->capture_default_str();
  std::string restart_path;
  run_cmd->add_option("--restart", restart_path,
                      "continue from this checkpoint (e.g. DIR/filled.h5 of an earlier run), or "
                      "from the newest readable checkpoint in this directory");
  std::string max_wall_time;
  run_cmd->add_option("--max-wall-time", max_wall_time,
                      "stop with a checkpoint once this much wall time has passed (90, 90s, 30m, "
                      "2h, H:MM:SS), exit 0; set it a little below the batch limit");
  CLI::App* check_cmd = app.add_subcommand("check", "validate a case without running it");
  check_cmd->add_option("CASE", case_path, "case file (TOML)")->required();
  int check_ranks = 0;
  check_cmd
      ->add_option("--ranks,-n", check_ranks,
                   "rank count to check the decomposition for (default: the case's "
                   "decomposition.grid, else the ranks running the check)")
      ->check(CLI::PositiveNumber);

  int code = grainflow::kExitSuccess;
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version are "errors" with exit code 0; real misuse exits 2 on every rank.
    code = rank_of(MPI_COMM_WORLD) == 0 ? app.exit(e) : (e.get_exit_code() ? 1 : 0);
    if (code != 0) code = grainflow::kExitBadInput;
    MPI_Finalize();
    return code;
  }
  if (*run_cmd) {
    std::optional<std::filesystem::path> restart;
    if (!restart_path.empty()) restart = restart_path;
    // A signal from now on ends the run with a checkpoint; a second one ends it at once.
    grainflow::install_stop_handlers();
    code = guarded(MPI_COMM_WORLD, [&] {
      if (!max_wall_time.empty())
        grainflow::set_wall_time_limit(grainflow::parse_duration_s(max_wall_time));
    });
    if (code == grainflow::kExitSuccess)
      code = run(case_path, output_dir, restart, argv[0], MPI_COMM_WORLD);
  }
  if (*check_cmd) code = check(case_path, check_ranks, MPI_COMM_WORLD);
  MPI_Finalize();
  return code;
}
