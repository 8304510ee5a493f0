#pragma once
// The in-situ layer's observer: hands the simulation to ParaView Catalyst (legacy API of
// ParaView 5.11) at the case's [insitu] cadence. No VTK or ParaView type appears here.
#include <filesystem>
#include <memory>
#include <ostream>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/observer.hpp"

namespace grainflow::insitu {

/// Runs the case's Catalyst pipelines (built-ins from pipelines/ or the user's scripts, legacy
/// or version 2) on the channels "particles", "boxes" and "walls" at on_start, every
/// insitu.interval (or interval_steps) after it, at insitu.times_after_opening, and at on_finish.
/// Images go to OUTPUT/images/<pipeline>/, extracts to OUTPUT/extracts/; the scripts learn both
/// through the environment (GRAINFLOW_OUTPUT_DIR, GRAINFLOW_IMAGE_SIZE). At on_finish it finalises
/// Catalyst, assembles MP4s with ffmpeg when it can, logs the in-situ share of the wall time and
/// writes OUTPUT/insitu.json. Every rank must construct and call it (it is collective over comm).
class CatalystAdaptor : public Observer {
 public:
  /// Sets up off-screen rendering (starting Xvfb where needed), Catalyst with a duplicate of
  /// `comm`, and the pipelines; rank 0 logs the rendering path. Throws InputError on every rank,
  /// naming the script, when a pipeline is missing or fails to load. Requires config.insitu.
  CatalystAdaptor(const CaseConfig& config, MPI_Comm comm, const std::filesystem::path& output_dir,
                  std::ostream& log);
  /// Finalises Catalyst (if on_finish did not); must run before MPI_Finalize. (An Xvfb started
  /// here outlives it: it stops when the node's last rank has exited.)
  ~CatalystAdaptor() override;
  CatalystAdaptor(const CatalystAdaptor&) = delete;
  CatalystAdaptor& operator=(const CatalystAdaptor&) = delete;

  // Each throws on every rank together: InputError naming the script when a pipeline raised an
  // error, RunError naming the file when an image or extract could not be written (on_finish
  // also: one written as Catalyst finalises a pipeline, a movie, insitu.json).
  void on_start(const SimulationView& v) override;
  void on_step(const SimulationView& v) override;
  void on_finish(const SimulationView& v) override;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace grainflow::insitu
