#pragma once
// What a call into a Catalyst pipeline script reported. Catalyst itself reports neither a
// script's Python errors nor the files ParaView failed to write: a hook in Catalyst's Python
// records both, in environment variables that these functions read back.
#include <cerrno>
#include <filesystem>
#include <string>

#include "insitu/vtk_error_capture.hpp"

namespace grainflow::insitu {

/// The errno values only a write meets (a missing or a denied file may be a read): a script's
/// OSError or an ffmpeg message with one of them is a failed write (exit 1).
inline constexpr int kWriteErrnos[] = {ENOSPC, EROFS, EDQUOT, EFBIG, EIO};

/// The environment variable that names the file ParaView is writing while it writes one (for
/// VtkErrorCapture).
inline constexpr const char* kWritingFileVariable = "GRAINFLOW_WRITING";

/// Installs the hook in Catalyst's Python, once, after vtkPythonInterpreter::Initialize (with
/// PYTHONINSPECT set, so that a script's sys.exit reaches it); false if Python refused it.
bool install_script_error_hook();

/// Before each call into `script`: forgets the previous call's errors, tells the hook which
/// file's lines to report, and watches the ParaView modules the script has imported for writes.
void before_script_call(const std::filesystem::path& script);

/// A syntax error in `script` ("SyntaxError: … (name.py, line N)"), or empty. Compiles it
/// before ParaView imports it.
std::string script_syntax_error(const std::filesystem::path& script);

/// The script error of the last call (an exception, sys.exit) with the script's line, or empty.
/// Exit code 2 (bad input).
std::string last_script_error();

/// The output the last call could not write, named (recorded by the hook, or the first error
/// VTK reported during the call, in `vtk`), or empty. Exit code 1 (a failed write).
std::string last_write_error(const VtkErrorCapture& vtk);

/// What one call into a script reported: the script's own error (exit 2) and the output it could
/// not write (exit 1), each empty if none.
struct ScriptCallErrors {
  std::string script;
  std::string write;
};

/// Runs `call`, a call into `script` (a pipeline's CoProcess or Finalize: any of them may write
/// files), with the hook told and VTK's errors captured, and returns what it reported.
template <class F>
ScriptCallErrors call_script(const std::filesystem::path& script, F&& call) {
  before_script_call(script);
  const VtkErrorCapture vtk(kWritingFileVariable);
  call();
  return {last_script_error(), last_write_error(vtk)};
}

}  // namespace grainflow::insitu
