#include "insitu/script_errors.hpp"

#include <cstdlib>
#include <string>

#include <vtkPythonInterpreter.h>

namespace grainflow::insitu {

namespace fs = std::filesystem;

namespace {

// Neither vtkCPPythonPipeline::CreateAndInitializePipeline nor a pipeline's CoProcess reports a
// Python exception raised by the script (both return success; ParaView 5.11). Python prints
// every such exception through sys.excepthook, so a hook records the first one of each call into
// a script (the later ones follow from it: ParaView's own code calling a module that failed to
// load) in an environment variable that C++ reads back, with the script's deepest line in the
// traceback, and prints only that first traceback. Python runs with PYTHONINSPECT set, so that a
// script's sys.exit (SystemExit) reaches the hook too instead of ending the process.
//
// A file a script could not write is a failed write (exit 1), not a script error: ParaView's
// coprocessing module only prints "ERROR: Cannot make directory for FILE" and skips the
// output, and a script's own open() raises OSError. Both are recorded in a second variable,
// and so is the file ParaView is writing (SaveScreenshot, a writer proxy's UpdatePipeline),
// for VTK errors that do not name it ("Ran out of disk space; deleting file(s) already
// written").
constexpr const char* kErrorVariable = "GRAINFLOW_PIPELINE_ERROR";
constexpr const char* kWriteErrorVariable = "GRAINFLOW_WRITE_ERROR";
constexpr const char* kScriptVariable = "GRAINFLOW_PIPELINE_SCRIPT";
constexpr const char* kErrorHook = R"py(
import builtins as _grainflow_builtins, errno as _grainflow_errno
import os as _grainflow_os, sys as _grainflow_sys
def _grainflow_write_failed(text):
    _grainflow_os.environ.setdefault("GRAINFLOW_WRITE_ERROR", text)
def _grainflow_coprocessing_print(*args, **kwargs):
    text = " ".join(str(a) for a in args)
    if text.startswith("ERROR: "):
        _grainflow_write_failed(text[len("ERROR: "):])
    _grainflow_builtins.print(*args, **kwargs)
def _grainflow_writing(call, name_of):
    def wrapper(*args, **kwargs):
        env = _grainflow_os.environ
        try:
            env["GRAINFLOW_WRITING"] = str(name_of(*args, **kwargs) or "")
        except Exception:
            env.pop("GRAINFLOW_WRITING", None)
        try:
            return call(*args, **kwargs)
        finally:
            env.pop("GRAINFLOW_WRITING", None)
    wrapper._grainflow = True
    return wrapper
def _grainflow_writer_file(proxy, *args, **kwargs):
    return proxy.FileName if proxy.GetProperty("FileName") is not None else ""
def _grainflow_update_writer(update):
    # VTK's XML writers leave an empty file on a full disk and say nothing: rank 0 (which
    # writes a parallel writer's summary file and a serial writer's only one) looks.
    def wrapper(proxy, *args, **kwargs):
        result = update(proxy, *args, **kwargs)
        name = str(_grainflow_writer_file(proxy) or "")
        if name and _grainflow_is_root() and _grainflow_os.path.isfile(name) \
                and _grainflow_os.path.getsize(name) == 0:
            _grainflow_write_failed("cannot write %s: the writer left it empty (is the disk full?)"
                                    % name)
        return result
    return wrapper
def _grainflow_is_root():
    from vtkmodules.vtkParallelCore import vtkMultiProcessController
    controller = vtkMultiProcessController.GetGlobalController()
    return controller is None or controller.GetLocalProcessId() == 0
def _grainflow_watch_writes():
    # ParaView's modules as the script has imported them: done before every call, as cheaply.
    modules = _grainflow_sys.modules
    cp = modules.get("paraview.coprocessing")
    if cp is not None and getattr(cp, "print", None) is not _grainflow_coprocessing_print:
        cp.print = _grainflow_coprocessing_print
    simple = modules.get("paraview.simple")
    if simple is not None and not hasattr(simple.SaveScreenshot, "_grainflow"):
        simple.SaveScreenshot = _grainflow_writing(simple.SaveScreenshot,
                                                   lambda filename, *a, **k: filename)
    sm = modules.get("paraview.servermanager")
    if sm is not None and not hasattr(sm.SourceProxy.UpdatePipeline, "_grainflow"):
        sm.SourceProxy.UpdatePipeline = _grainflow_writing(
            _grainflow_update_writer(sm.SourceProxy.UpdatePipeline), _grainflow_writer_file)
def _grainflow_excepthook(kind, value, tb, _previous=_grainflow_sys.excepthook):
    env = _grainflow_os.environ
    if "GRAINFLOW_PIPELINE_ERROR" in env or "GRAINFLOW_WRITE_ERROR" in env:
        return
    path = env.get("GRAINFLOW_PIPELINE_SCRIPT", "")
    script = _grainflow_os.path.basename(path)
    line, walk = None, tb
    while walk is not None:
        # ParaView compiles the script's text, under its file name, after a newline: one line
        # more than in the file. A frame of the file itself (a later import) has its path.
        name = walk.tb_frame.f_code.co_filename
        if name == path:
            line = walk.tb_lineno
        elif name == script:
            line = walk.tb_lineno - 1
        walk = walk.tb_next
    if kind is SystemExit:
        text = "the script called sys.exit(%r)" % (value.code,)
    elif issubclass(kind, OSError) and value.errno in _GRAINFLOW_WRITE_ERRNOS:
        # A failed write() or close() names no file: then the script's line says where.
        text = "cannot write %s: %s" % (value.filename or "a file", value.strerror)
        if line is not None:
            text += " (%s, line %d)" % (script, line)
        _grainflow_write_failed(text)
        return
    else:
        text = "%s: %s" % (kind.__name__, value)
    if line is not None:
        text += " (%s, line %d)" % (script, line)
    env["GRAINFLOW_PIPELINE_ERROR"] = text
    if kind is not SystemExit:
        _previous(kind, value, tb)
_grainflow_sys.excepthook = _grainflow_excepthook
)py";
// Compiles the script before ParaView imports it: a syntax error is then reported with its own
// line (ParaView's import wrapper shifts it by one) and without the second traceback of the
// wrapper's next statement.
constexpr const char* kSyntaxCheck = R"py(
import os as _grainflow_os
try:
    _grainflow_path = _grainflow_os.environ["GRAINFLOW_PIPELINE_SCRIPT"]
    with open(_grainflow_path, "rb") as _grainflow_file:
        compile(_grainflow_file.read(), _grainflow_path, "exec")
except SyntaxError as _grainflow_error:
    _grainflow_os.environ["GRAINFLOW_PIPELINE_ERROR"] = "%s: %s (%s, line %s)" % (
        type(_grainflow_error).__name__, _grainflow_error.msg,
        _grainflow_os.path.basename(_grainflow_path), _grainflow_error.lineno)
except OSError as _grainflow_error:
    _grainflow_os.environ["GRAINFLOW_PIPELINE_ERROR"] = "cannot read it: %s" % _grainflow_error
)py";

}  // namespace

bool install_script_error_hook() {
  // The errno set the hook tests, from the one C++ list.
  std::string errnos = "_GRAINFLOW_WRITE_ERRNOS = {";
  for (const int e : kWriteErrnos) errnos += std::to_string(e) + ", ";
  errnos += "}\n";
  return vtkPythonInterpreter::RunSimpleString((errnos + kErrorHook).c_str()) == 0;
}

// The error the hook recorded in the last call into a script, with where its traceback is.
std::string last_script_error() {
  const char* e = std::getenv(kErrorVariable);
  if (e == nullptr) return {};
  const std::string error = e;
  return error.starts_with("the script called sys.exit") ? error
                                                         : error + " (Python's traceback is above)";
}

// The output the last call into a script could not write, named (a write error the hook
// recorded, or the first error VTK reported during the call), or empty.
std::string last_write_error(const VtkErrorCapture& vtk) {
  if (const char* e = std::getenv(kWriteErrorVariable)) return e;
  return vtk.first_error();
}

// Before a call into `script`: no error yet, and the hook knows which file's lines to report.
// Set through Python's os.environ (Python reads the environment once, at start-up); the path
// goes in as hex, so that no character of it needs quoting.
void before_script_call(const fs::path& script) {
  std::string hex;
  for (const unsigned char c : script.string()) {
    constexpr char kDigits[] = "0123456789abcdef";
    hex += kDigits[c >> 4];
    hex += kDigits[c & 15];
  }
  const std::string code = std::string("import os as _grainflow_os\n") +
                           "_grainflow_os.environ.pop('" + kErrorVariable + "', None)\n" +
                           "_grainflow_os.environ.pop('" + kWriteErrorVariable + "', None)\n" +
                           "_grainflow_os.environ['" + kScriptVariable + "'] = bytes.fromhex('" +
                           hex + "').decode()\n" + "_grainflow_watch_writes()\n";
  vtkPythonInterpreter::RunSimpleString(code.c_str());
}

// A syntax error in `script`, or empty.
std::string script_syntax_error(const fs::path& script) {
  before_script_call(script);
  vtkPythonInterpreter::RunSimpleString(kSyntaxCheck);
  const char* e = std::getenv(kErrorVariable);
  return e != nullptr ? std::string(e) : std::string();
}

}  // namespace grainflow::insitu
