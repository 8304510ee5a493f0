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
#ifdef GRAINFLOW_HAVE_INSITU
#include "insitu/catalyst_adaptor.hpp"
#endif

namespace {

using grainflow::rank_of;

// Runs `body` and maps its failure to the exit code every rank returns. A failure on one rank
// reaches the others through an all-reduce, so no rank waits forever; the lowest failing rank
// prints its message, so that an error every rank meets (a bad case file) is printed once.
template <class F>
int guarded(MPI_Comm comm, F&& body) {
  // Its own communicator, so that the reductions below can never pair with a collective that
  // another rank is still inside.
  MPI_Comm guard = MPI_COMM_NULL;
  MPI_Comm_dup(comm, &guard);
  int code = grainflow::kExitSuccess;
  std::string message;
  bool peer = false;  // failed only because another rank did, which reports why
  try {
    body();
  } catch (const grainflow::PeerFailure&) {
    code = grainflow::kExitRunFailure;
    peer = true;
  } catch (const grainflow::InputError& e) {
    message = std::string("grainflow: error: ") + e.what();
    code = grainflow::kExitBadInput;
  } catch (const std::exception& e) {
    message = std::string("grainflow: run failed: ") + e.what();
    code = grainflow::kExitRunFailure;
  }
  int size = 1;
  MPI_Comm_size(guard, &size);
  int worst = code;
  const int mine = code != grainflow::kExitSuccess && !peer ? rank_of(guard) : size;
  int first_failing = size;
  MPI_Allreduce(&code, &worst, 1, MPI_INT, MPI_MAX, guard);
  MPI_Allreduce(&mine, &first_failing, 1, MPI_INT, MPI_MIN, guard);
  if (first_failing == rank_of(guard)) std::cerr << message << std::endl;
  MPI_Comm_free(&guard);
  return worst;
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

int run(const std::string& case_path, const std::filesystem::path& output_dir,
        const std::optional<std::filesystem::path>& restart, MPI_Comm comm) {
  return guarded(comm, [&] {
    const grainflow::CaseConfig config = grainflow::read_case_file(case_path);
    // Rank 0 creates the directory; every rank learns whether it could, so all stop together.
    std::string failure;
    if (rank_of(comm) == 0) {
      std::error_code ec;
      std::filesystem::create_directories(output_dir, ec);
      if (ec) failure = ec.message();
    }
    int failed = failure.empty() ? 0 : 1;
    MPI_Bcast(&failed, 1, MPI_INT, 0, comm);
    if (failed)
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
    if (rank_of(comm) == 0) {
      grainflow::write_summary_json(summary, output_dir / "summary.json");
      std::cout << "done: " << summary.steps << " steps, " << summary.simulated_time_s
                << " s simulated in " << summary.wall_time_s << " s wall on " << summary.ranks
                << (summary.ranks == 1 ? " rank" : " ranks") << ", imbalance "
                << summary.imbalance_final << ", " << summary.rebalances << " rebalances, "
                << summary.particle_steps_per_second << " particle-steps/s, " << summary.list_builds
                << " neighbour-list builds" << std::endl;
      std::cout << std::setprecision(3) << "memory: " << summary.bytes_per_particle
                << " B per particle (peak RSS " << summary.peak_resident_bytes / 1e9 << " GB on "
                << summary.ranks << (summary.ranks == 1 ? " rank, " : " ranks, ")
                << summary.resident_before_particles_bytes / 1e9
                << " GB of it before the particles; engine arrays "
                << summary.engine_bytes / std::max<double>(1, summary.particles_final)
                << " B per particle)" << std::setprecision(6) << std::endl;
      if (summary.has_discharge)
        std::cout << "discharge: " << summary.discharged_mass_kg << " kg passed, steady rate "
                  << summary.discharge_rate_kg_per_s << " kg/s; Beverloo (C "
                  << grainflow::kBeverlooC << ", k " << grainflow::kBeverlooK << ", "
                  << (summary.circular_orifice ? "circular orifice, D0 = "
                                               : "square orifice of side s = ")
                  << summary.beverloo_orifice_diameter_m << " m"
                  << (summary.circular_orifice ? "" : ", W = (4/pi) C rho_b sqrt(g) (s - k d)^2.5")
                  << "): " << summary.beverloo_rate_kg_per_s << " kg/s" << std::endl;
      if (summary.has_filling)
        std::cout << "filling: settled at t = " << summary.settled_time_s << " s, "
                  << summary.filling_wall_time_s << " s wall"
                  << (summary.restarted_from.empty() ? "" : " (restarted: filled before)")
                  << "; discharge from t = " << summary.gate_open_time_s << " s, "
                  << summary.discharge_wall_time_s << " s wall" << std::endl;
    }
  });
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
                      "continue from this checkpoint (e.g. DIR/filled.h5 of an earlier run)");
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
    code = run(case_path, output_dir, restart, MPI_COMM_WORLD);
  }
  if (*check_cmd) code = check(case_path, check_ranks, MPI_COMM_WORLD);
  MPI_Finalize();
  return code;
}
