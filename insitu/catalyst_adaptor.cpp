#include "insitu/catalyst_adaptor.hpp"

#include <algorithm>
#include <cstdlib>
#include <iomanip>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <vtkCPDataDescription.h>
#include <vtkCPInputDataDescription.h>
#include <vtkCPProcessor.h>
#include <vtkCPPythonPipeline.h>
#include <vtkDataObject.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkInformation.h>
#include <vtkLogger.h>
#include <vtkMPI.h>
#include <vtkNew.h>
#include <vtkPythonInterpreter.h>
#include <vtkSmartPointer.h>
#include <vtkStringArray.h>

#include "engine/communicator.hpp"
#include "engine/discharge.hpp"
#include "engine/errors.hpp"
#include "engine/output_file.hpp"
#include "insitu/catalyst_channels.hpp"
#include "insitu/movie.hpp"
#include "insitu/offscreen_display.hpp"
#include "insitu/script_errors.hpp"

#ifndef GRAINFLOW_RENDER_BACKEND
#define GRAINFLOW_RENDER_BACKEND "X"
#endif
#ifndef GRAINFLOW_PIPELINE_DIR
#define GRAINFLOW_PIPELINE_DIR "pipelines"
#endif

namespace grainflow::insitu {
namespace {

namespace fs = std::filesystem;

constexpr const char* kBuiltins[] = {"layers", "decomposition", "extracts"};
constexpr int kMovieFps = 10;

using comm::wall_time_s;

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char buffer[8];
      std::snprintf(buffer, sizeof buffer, "\\u%04x", c);
      out += buffer;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

fs::path builtin_pipeline_dir() {
  const char* dir = std::getenv("GRAINFLOW_PIPELINE_DIR");
  return dir != nullptr && dir[0] != '\0' ? fs::path(dir) : fs::path(GRAINFLOW_PIPELINE_DIR);
}

// Changes the working directory for as long as it lives: a user's script writes relative paths
// into the run's output directory, as vtkCPProcessor::CoProcess arranges for its pipelines.
class WorkingDirectory {
 public:
  explicit WorkingDirectory(const fs::path& dir) {
    std::error_code ec;
    previous_ = fs::current_path(ec);
    if (!ec) fs::current_path(dir, ec);
    if (ec) previous_.clear();
  }
  ~WorkingDirectory() {
    std::error_code ec;
    if (!previous_.empty()) fs::current_path(previous_, ec);
  }
  WorkingDirectory(const WorkingDirectory&) = delete;
  WorkingDirectory& operator=(const WorkingDirectory&) = delete;

 private:
  fs::path previous_;
};

// The first pipeline that failed in a round of calls on this rank (-1: none), and how.
struct CallFailure {
  int pipeline = -1;
  bool write = false;  ///< a failed write (exit 1), else the script's own error (exit 2)
  std::string error;
};

// Keeps the first failure of a round of calls: pipeline `i` reported `e`. A script's own error
// wins over a failed write of the same call, which may only follow from it.
void note_failure(CallFailure& first, std::size_t i, const ScriptCallErrors& e) {
  if (first.pipeline >= 0 || (e.script.empty() && e.write.empty())) return;
  first = {static_cast<int>(i), e.script.empty(), e.script.empty() ? e.write : e.script};
}

// The locals' mass below the discharge plane and their bounding box, into `load`.
void summarise_grains(const SimulationView& v, RankLoad& load) {
  const ParticleStore& p = v.particles;
  load.mass_below_kg = 0;
  for (int k = 0; k < 3; ++k) {
    load.grains_lo[k] = std::numeric_limits<double>::infinity();
    load.grains_hi[k] = -std::numeric_limits<double>::infinity();
  }
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    if (v.config.discharge && below_orifice_plane(p.x[i], v.config.discharge->plane_z_m))
      load.mass_below_kg += p.mass_kg(i);
    for (int k = 0; k < 3; ++k) {
      load.grains_lo[k] = std::min(load.grains_lo[k], p.x[i][k]);
      load.grains_hi[k] = std::max(load.grains_hi[k], p.x[i][k]);
    }
  }
}

// True when this step reached the next of `times` after the gate's opening. Times passed before
// the run started (a restart) or at its start (on_start's own call) are skipped.
bool reached_time_after_opening(const std::vector<double>& times, const SimulationView& v,
                                double start_time_s, std::size_t& next) {
  if (!v.gate_open_time_s) return false;
  bool due = false;
  while (next < times.size() && *v.gate_open_time_s + times[next] <= v.time_s + 1e-12) {
    due = due || *v.gate_open_time_s + times[next] > start_time_s + 1e-12;
    ++next;
  }
  return due;
}

}  // namespace

/// One pipeline script and what it cost.
struct PipelineRun {
  std::string label;  ///< built-in name or the script's file name
  bool builtin = false;
  fs::path script;
  vtkSmartPointer<vtkCPPythonPipeline> pipeline;
  std::int64_t calls = 0;
  double first_s = 0;  ///< the first call (the pipeline is built then)
  double total_s = 0;  ///< all calls; slowest rank's time per call
  double max_s = 0;
};

struct CatalystAdaptor::Impl {
  Impl(const CaseConfig& c, MPI_Comm engine_comm, const fs::path& output_dir, std::ostream& l)
      : config(c), insitu(*c.insitu), out(fs::absolute(output_dir)), log(l) {
    created_s = wall_time_s();
    MPI_Comm_dup(engine_comm, &comm);
    MPI_Comm_rank(comm, &rank);
    MPI_Comm_size(comm, &ranks);
  }
  ~Impl() { finish(); }

  void start();
  /// The pipelines' scripts, each checked on every rank; InputError on all for a missing one.
  void resolve_pipelines();
  /// ParaView Catalyst and its Python, with the scripts' environment set.
  void start_catalyst();
  /// Each script checked for syntax and loaded; the first failure stops every rank.
  void load_pipelines();
  void output(const SimulationView& v, bool force);
  /// Collective: every rank's box and load since the last output (which starts a new window).
  std::vector<RankLoad> gather_loads(const SimulationView& v);
  /// The data description of the channels (particles, boxes, walls) for the pipelines.
  vtkSmartPointer<vtkCPDataDescription> describe(const SimulationView& v, bool force,
                                                 const ParticleTotals& totals,
                                                 const std::vector<RankLoad>& loads);
  /// Collective: runs each pipeline that asks for this step, one by one, stops every rank if
  /// one failed anywhere, and adds to each pipeline's timings.
  void run_pipelines(const SimulationView& v, vtkCPDataDescription* description, bool force);
  CallFailure finalize_catalyst();
  void finish();
  void report(double movies_s, const std::vector<std::string>& movie_lines);
  std::string cost_line(double wall_s, double insitu_s) const;
  std::string insitu_json(double movies_s, double wall_s, double insitu_s) const;
  std::string context() const { return config.source_path + ": [insitu]"; }
  void fail_together(int my_failed, const std::string& my_error, const std::string& when,
                     int exit_code = kExitBadInput);
  void fail_together(const CallFailure& mine, const std::string& at);

  const CaseConfig& config;
  InsituConfig insitu;
  fs::path out;
  std::ostream& log;
  MPI_Comm comm = MPI_COMM_NULL;  // a duplicate of the engine's: Catalyst's traffic stays apart
  int rank = 0;
  int ranks = 1;

  // Declared in the order they are set up; finish() tears them down in reverse.
  std::unique_ptr<OffscreenDisplay> display;
  std::unique_ptr<vtkMPICommunicatorOpaqueComm> opaque_comm;  // the processor keeps a pointer
  vtkSmartPointer<vtkCPProcessor> processor;
  std::vector<PipelineRun> pipelines;
  VertexCells cells;

  // Cadence.
  double next_s = 0;
  std::int64_t next_step = 0;
  std::int64_t last_step = -1;
  double start_time_s = 0;
  std::size_t next_opening_time = 0;  // into insitu.times_after_opening_s
  // This rank's time since the previous output, for the boxes' load.
  double window_compute_s = 0;
  double window_comm_s = 0;
  std::int64_t window_steps = 0;

  // Cost, wall seconds.
  double created_s = 0;
  double setup_s = 0;
  double handover_s = 0;
  double calls_s = 0;
  double finalize_s = 0;
  std::int64_t outputs = 0;
  std::int64_t skipped_empty = 0;
  bool catalyst_finalized = false;
  bool finished = false;
};

// Collective: when any rank's script failed (my_failed is its index, or -1), every rank stops
// with the first failing rank's message and exit code: bad input (exit 2) for a script's error,
// a run failure (exit 1) for output it could not write.
void CatalystAdaptor::Impl::fail_together(int my_failed, const std::string& my_error,
                                          const std::string& when, int exit_code) {
  comm::Failure mine;
  if (my_failed >= 0) {
    const PipelineRun& p = pipelines[static_cast<std::size_t>(my_failed)];
    mine = {exit_code, context() + " pipeline " + p.script.string() + " " + when + ": " + my_error};
  }
  comm::throw_together(mine, comm);
}

// Collective: as above, for the first pipeline that failed in a round of calls (`at` says when).
void CatalystAdaptor::Impl::fail_together(const CallFailure& mine, const std::string& at) {
  fail_together(mine.pipeline, mine.error,
                (mine.write ? "could not write its output" : "raised an error") + at,
                mine.write ? kExitRunFailure : kExitBadInput);
}

void CatalystAdaptor::Impl::start() {
  // Pipelines first: a missing script is reported before anything is started.
  resolve_pipelines();
  display = std::make_unique<OffscreenDisplay>(GRAINFLOW_RENDER_BACKEND, insitu.image_size, out,
                                               context(), comm);
  if (rank == 0) {
    log << "in-situ: ParaView Catalyst (legacy API), rendering via " << display->description()
        << "; output in " << (out / "images").string() << " and " << (out / "extracts").string()
        << std::endl;
  }
  start_catalyst();
  load_pipelines();
  setup_s = wall_time_s() - created_s;
}

void CatalystAdaptor::Impl::resolve_pipelines() {
  for (const std::string& name : insitu.pipelines) {
    PipelineRun p;
    const bool builtin =
        std::find(std::begin(kBuiltins), std::end(kBuiltins), name) != std::end(kBuiltins);
    p.script = builtin ? builtin_pipeline_dir() / (name + ".py") : fs::path(name);
    p.script = fs::absolute(p.script).lexically_normal();
    p.label = builtin ? name : p.script.filename().string();
    p.builtin = builtin;
    pipelines.push_back(std::move(p));
  }
  // Every rank looks (a file system need not be shared), and all stop together.
  int missing = static_cast<int>(pipelines.size());
  for (std::size_t i = 0; i < pipelines.size(); ++i) {
    std::error_code ec;
    if (!fs::is_regular_file(pipelines[i].script, ec)) {
      missing = static_cast<int>(i);
      break;
    }
  }
  MPI_Allreduce(MPI_IN_PLACE, &missing, 1, MPI_INT, MPI_MIN, comm);
  if (missing < static_cast<int>(pipelines.size())) {
    const PipelineRun& p = pipelines[static_cast<std::size_t>(missing)];
    throw InputError(context() + " pipelines: " + p.script.string() +
                     (p.builtin ? " (the built-in pipeline \"" + p.label +
                                      "\"; set GRAINFLOW_PIPELINE_DIR to the source "
                                      "tree's pipelines/ directory)"
                                : std::string()) +
                     ": no such file (on rank 0 or another rank)");
  }
}

void CatalystAdaptor::Impl::start_catalyst() {
  // The scripts learn where to write and how large through the environment, set before they
  // are imported.
  setenv("GRAINFLOW_OUTPUT_DIR", out.c_str(), 1);
  const std::string size =
      std::to_string(insitu.image_size[0]) + "x" + std::to_string(insitu.image_size[1]);
  setenv("GRAINFLOW_IMAGE_SIZE", size.c_str(), 1);
  setenv("GRAINFLOW_CASE_NAME", config.name.c_str(), 1);

  // VTK's informational messages (a filter saying what it did, on every call) would drown the
  // progress lines; warnings and errors still show.
  vtkLogger::SetStderrVerbosity(vtkLogger::VERBOSITY_WARNING);
  opaque_comm = std::make_unique<vtkMPICommunicatorOpaqueComm>(&comm);
  processor = vtkSmartPointer<vtkCPProcessor>::New();
  // Inspect mode makes a script's SystemExit an exception like any other (see script_errors.cpp).
  setenv("PYTHONINSPECT", "1", 1);
  int ok = processor->Initialize(*opaque_comm, out.c_str()) != 0 ? 1 : 0;
  if (ok) ok = vtkPythonInterpreter::Initialize() ? 1 : 0;
  unsetenv("PYTHONINSPECT");
  if (ok) ok = install_script_error_hook() ? 1 : 0;
  if (comm::any(!ok, comm))
    throw RunError("in-situ: ParaView Catalyst or its Python could not be initialised");
}

void CatalystAdaptor::Impl::load_pipelines() {
  WorkingDirectory in_output(out);
  const int none = static_cast<int>(pipelines.size());
  int mine = none;  // the first script that failed here
  std::string error;
  for (std::size_t i = 0; i < pipelines.size() && mine == none; ++i) {
    PipelineRun& p = pipelines[i];
    error = script_syntax_error(p.script);
    if (!error.empty()) {
      mine = static_cast<int>(i);
      break;
    }
    before_script_call(p.script);
    p.pipeline = vtkCPPythonPipeline::CreateAndInitializePipeline(p.script.c_str());
    error = last_script_error();
    if (!p.pipeline && error.empty()) error = "ParaView could not create a pipeline from it";
    if (!error.empty()) mine = static_cast<int>(i);
  }
  fail_together(mine < none ? mine : -1, error, "failed to load");
}

void CatalystAdaptor::Impl::output(const SimulationView& v, bool force) {
  const double t0 = wall_time_s();
  const std::vector<RankLoad> loads = gather_loads(v);
  const ParticleTotals totals = totals_of(loads);
  if (totals.particles == 0) {
    // Empty ranks are fine, but ParaView 5.11 aborts compositing a render with no point on
    // any rank (see DESIGN.md); every rank skips alike.
    if (rank == 0 && skipped_empty == 0)
      log << "in-situ: step " << v.step << ": no particles on any rank, Catalyst not called"
          << std::endl;
    ++skipped_empty;
    handover_s += wall_time_s() - t0;
    return;
  }
  const vtkSmartPointer<vtkCPDataDescription> description = describe(v, force, totals, loads);
  const double t1 = wall_time_s();
  handover_s += t1 - t0;
  run_pipelines(v, description, force);
  ++outputs;
  calls_s += wall_time_s() - t1;
}

std::vector<RankLoad> CatalystAdaptor::Impl::gather_loads(const SimulationView& v) {
  RankLoad mine{};
  const Box& box = v.decomposition.my_box();
  for (int k = 0; k < 3; ++k) {
    mine.lo[k] = box.lo[k];
    mine.hi[k] = box.hi[k];
  }
  mine.particles = static_cast<double>(v.particles.n_local());
  mine.contacts = static_cast<double>(v.contacts.particle_pairs + v.contacts.wall);
  summarise_grains(v, mine);
  const double steps = static_cast<double>(window_steps);
  mine.compute_time_s = window_steps > 0 ? window_compute_s / steps : v.compute_time_s;
  mine.comm_time_s = window_steps > 0 ? window_comm_s / steps : v.comm_time_s;
  window_compute_s = window_comm_s = 0;
  window_steps = 0;
  last_step = v.step;
  constexpr int kDoubles = sizeof(RankLoad) / sizeof(double);
  static_assert(sizeof(RankLoad) == kDoubles * sizeof(double));
  std::vector<RankLoad> loads(static_cast<std::size_t>(ranks));
  MPI_Allgather(&mine, kDoubles, MPI_DOUBLE, loads.data(), kDoubles, MPI_DOUBLE, comm);
  return loads;
}

vtkSmartPointer<vtkCPDataDescription> CatalystAdaptor::Impl::describe(
    const SimulationView& v, bool force, const ParticleTotals& totals,
    const std::vector<RankLoad>& loads) {
  auto description = vtkSmartPointer<vtkCPDataDescription>::New();
  description->SetTimeData(v.time_s, static_cast<vtkIdType>(v.step));
  if (force) description->ForceOutputOn();
  const std::pair<const char*, vtkSmartPointer<vtkPolyData>> channels[] = {
      {kParticlesChannel, particles_dataset(v, rank, totals, cells)},
      {kBoxesChannel, boxes_dataset(v, rank, loads)},
      {kWallsChannel, walls_dataset(v, rank)}};
  for (const auto& [name, data] : channels) {
    description->AddInput(name);
    description->GetInputDescriptionByName(name)->SetGrid(data);
    // What vtkCPProcessor::CoProcess adds, for scripts and writers that look for it.
    vtkNew<vtkStringArray> channel;
    channel->SetName(vtkCPProcessor::GetInputArrayName());
    channel->InsertNextValue(name);
    data->GetFieldData()->AddArray(channel);
    vtkNew<vtkDoubleArray> time;
    time->SetName("TimeValue");
    time->InsertNextValue(v.time_s);
    data->GetFieldData()->AddArray(time);
    data->GetInformation()->Set(vtkDataObject::DATA_TIME_STEP(), v.time_s);
  }
  return description;
}

// One by one: vtkCPProcessor::CoProcess would run them all and could not say which script
// failed.
void CatalystAdaptor::Impl::run_pipelines(const SimulationView& v,
                                          vtkCPDataDescription* description, bool force) {
  const std::size_t n = pipelines.size();
  std::vector<double> status(3 * n, 0.0);  // per pipeline: ran, failed, seconds
  CallFailure failed;                      // the first pipeline that failed here
  {
    WorkingDirectory in_output(out);
    for (std::size_t i = 0; i < n; ++i) {
      PipelineRun& p = pipelines[i];
      for (unsigned k = 0; k < description->GetNumberOfInputDescriptions(); ++k)
        description->GetInputDescription(k)->Reset();
      if (!force && !p.pipeline->RequestDataDescription(description)) continue;
      const double start = wall_time_s();
      int done = 0;
      ScriptCallErrors e =
          call_script(p.script, [&] { done = p.pipeline->CoProcess(description); });
      status[i] = 1;
      status[2 * n + i] = wall_time_s() - start;
      if (e.script.empty() && !done) e.script = "its CoProcess reported a failure";
      if (!e.script.empty() || !e.write.empty()) status[n + i] = 1;
      note_failure(failed, i, e);
    }
  }
  MPI_Allreduce(MPI_IN_PLACE, status.data(), static_cast<int>(status.size()), MPI_DOUBLE, MPI_MAX,
                comm);
  if (std::any_of(status.begin() + n, status.begin() + 2 * n, [](double f) { return f > 0; })) {
    std::ostringstream at;
    at << " at step " << v.step << " (t = " << v.time_s << " s)";
    fail_together(failed, at.str());
  }
  for (std::size_t i = 0; i < n; ++i) {
    if (status[i] == 0) continue;
    PipelineRun& p = pipelines[i];
    const double seconds = status[2 * n + i];
    if (p.calls == 0) p.first_s = seconds;
    ++p.calls;
    p.total_s += seconds;
    p.max_s = std::max(p.max_s, seconds);
  }
}

// Finalises the pipelines, then Catalyst, once; returns the first pipeline whose Finalize failed
// on this rank. A script's Finalize (a version-2 script's catalyst_finalize and summary table)
// may still write files, and so may a pipeline's writers as it is destroyed: both are calls into
// the script like CoProcess, watched alike.
CallFailure CatalystAdaptor::Impl::finalize_catalyst() {
  CallFailure first;
  if (catalyst_finalized) return first;
  catalyst_finalized = true;
  const double t0 = wall_time_s();
  {
    WorkingDirectory in_output(out);
    for (std::size_t i = 0; i < pipelines.size(); ++i) {
      PipelineRun& p = pipelines[i];
      if (!p.pipeline) continue;
      note_failure(first, i, call_script(p.script, [&] {
                     p.pipeline->Finalize();
                     p.pipeline = nullptr;
                   }));
    }
  }
  if (processor) {
    processor->Finalize();
    processor = nullptr;
  }
  finalize_s += wall_time_s() - t0;
  return first;
}

// Tears down what start() set up, once. After on_finish only the communicator is left; from the
// destructor, when a failure is already stopping every rank, Catalyst's own failures go unsaid.
void CatalystAdaptor::Impl::finish() {
  if (finished) return;
  finished = true;
  finalize_catalyst();
  opaque_comm.reset();
  int mpi_finalized = 0;
  MPI_Finalized(&mpi_finalized);
  if (comm != MPI_COMM_NULL && !mpi_finalized) MPI_Comm_free(&comm);
  comm = MPI_COMM_NULL;
}

// Collective: rank 0 logs what the in-situ work cost and writes OUTPUT/insitu.json; every rank
// stops together when it cannot.
void CatalystAdaptor::Impl::report(double movies_s, const std::vector<std::string>& movie_lines) {
  const double wall_s = wall_time_s() - created_s - movies_s;
  const double insitu_s = setup_s + handover_s + calls_s + finalize_s;
  if (rank == 0) {
    log << cost_line(wall_s, insitu_s) << std::endl;
    for (const std::string& m : movie_lines) log << "in-situ: " << m << std::endl;
  }
  OutputFile json(out / "insitu.json");
  json.open(comm);
  json.write(insitu_json(movies_s, wall_s, insitu_s));
  json.check(comm);
}

std::string CatalystAdaptor::Impl::cost_line(double wall_s, double insitu_s) const {
  const double percent = wall_s > 0 ? 100.0 * insitu_s / wall_s : 0.0;
  std::ostringstream line;
  line << std::setprecision(3) << "in-situ: " << outputs << " Catalyst calls, " << insitu_s
       << " s = " << percent << " % of the " << wall_s << " s wall time since it started (set-up "
       << setup_s << " s, data hand-over " << handover_s << " s, pipelines " << calls_s
       << " s, finalise " << finalize_s << " s)";
  for (const PipelineRun& p : pipelines) {
    line << "; " << p.label << " ";
    if (p.calls == 0) {
      line << "never ran";
      continue;
    }
    line << p.total_s / static_cast<double>(p.calls) << " s a call";
    if (p.calls > 1)
      line << " (first " << p.first_s << " s, then "
           << (p.total_s - p.first_s) / static_cast<double>(p.calls - 1) << " s)";
  }
  return line.str();
}

std::string CatalystAdaptor::Impl::insitu_json(double movies_s, double wall_s,
                                               double insitu_s) const {
  std::ostringstream json;
  json << std::setprecision(6) << "{\n"
       << "  \"backend\": " << json_string(GRAINFLOW_RENDER_BACKEND) << ",\n"
       << "  \"rendering\": " << json_string(display ? display->description() : "") << ",\n"
       << "  \"ranks\": " << ranks << ",\n"
       << "  \"image_size\": [" << insitu.image_size[0] << ", " << insitu.image_size[1] << "],\n"
       << "  \"calls\": " << outputs << ",\n"
       << "  \"skipped_empty\": " << skipped_empty << ",\n"
       << "  \"setup_s\": " << setup_s << ",\n"
       << "  \"handover_s\": " << handover_s << ",\n"
       << "  \"pipelines_s\": " << calls_s << ",\n"
       << "  \"finalize_s\": " << finalize_s << ",\n"
       << "  \"insitu_s\": " << insitu_s << ",\n"
       << "  \"wall_s\": " << wall_s << ",\n"
       << "  \"insitu_fraction\": " << (wall_s > 0 ? insitu_s / wall_s : 0.0) << ",\n"
       << "  \"movies_s\": " << movies_s << ",\n"
       << "  \"pipelines\": [";
  for (std::size_t i = 0; i < pipelines.size(); ++i) {
    const PipelineRun& p = pipelines[i];
    const double after_first =
        p.calls > 1 ? (p.total_s - p.first_s) / static_cast<double>(p.calls - 1) : p.first_s;
    json << (i ? "," : "") << "\n    {\"name\": " << json_string(p.label)
         << ", \"script\": " << json_string(p.script.string()) << ", \"calls\": " << p.calls
         << ", \"first_s\": " << p.first_s << ", \"mean_after_first_s\": " << after_first
         << ", \"max_s\": " << p.max_s << "}";
  }
  json << "\n  ]\n}\n";
  return json.str();
}

CatalystAdaptor::CatalystAdaptor(const CaseConfig& config, MPI_Comm comm,
                                 const std::filesystem::path& output_dir, std::ostream& log) {
  if (!config.insitu) throw std::logic_error("CatalystAdaptor needs a case with [insitu]");
  impl_ = std::make_unique<Impl>(config, comm, output_dir, log);
  impl_->start();  // on a throw, ~Impl tears down what was set up
}

CatalystAdaptor::~CatalystAdaptor() = default;

void CatalystAdaptor::on_start(const SimulationView& v) {
  Impl& m = *impl_;
  if (m.insitu.interval_s) m.next_s = v.time_s + *m.insitu.interval_s;
  if (m.insitu.interval_steps) m.next_step = v.step + *m.insitu.interval_steps;
  m.start_time_s = v.time_s;
  m.output(v, false);
}

void CatalystAdaptor::on_step(const SimulationView& v) {
  Impl& m = *impl_;
  m.window_compute_s += v.compute_time_s;
  m.window_comm_s += v.comm_time_s;
  ++m.window_steps;
  bool due = false;
  if (m.insitu.interval_s) {
    // As diagnostics.csv: a sample whenever the time reaches the next multiple of the interval.
    due = v.time_s + 1e-12 >= m.next_s;
    while (m.next_s <= v.time_s + 1e-12) m.next_s += *m.insitu.interval_s;
  } else {
    due = v.step >= m.next_step;
    while (m.next_step <= v.step) m.next_step += *m.insitu.interval_steps;
  }
  if (reached_time_after_opening(m.insitu.times_after_opening_s, v, m.start_time_s,
                                 m.next_opening_time))
    due = true;
  if (due) m.output(v, false);
}

void CatalystAdaptor::on_finish(const SimulationView& v) {
  Impl& m = *impl_;
  if (v.step != m.last_step) m.output(v, true);
  m.fail_together(m.finalize_catalyst(), " when Catalyst finalised it");
  // Rank 0 holds the images (IceT composites them there) and runs ffmpeg; every rank learns
  // whether the movies could be written.
  double movies_s = 0;
  std::vector<std::string> movie_lines;
  comm::collectively(m.comm, [&] {
    if (m.rank != 0) return;
    const double t0 = wall_time_s();
    movie_lines = assemble_movies(m.out / "images", kMovieFps);
    movies_s = wall_time_s() - t0;
  });
  m.report(movies_s, movie_lines);
  m.finish();
}

}  // namespace grainflow::insitu
