#pragma once
// The errors VTK reports while a Catalyst pipeline runs. VTK's writers (PNG, XML) report a file
// they cannot open or a disk that ran full only through vtkErrorMacro, and ParaView's Python
// (SaveScreenshot, a writer's UpdatePipeline) goes on as if it had written: this is the one
// place where such a failure can be seen.
#include <memory>
#include <string>

namespace grainflow::insitu {

/// While it lives, VTK's error messages are recorded here (and still shown as before). Not
/// thread-safe; one at a time.
class VtkErrorCapture {
 public:
  /// Installs a recording output window over the current one. `writing_variable`: an
  /// environment variable that names the file being written while one is (set by the caller's
  /// Python); an error that does not name that file gets "(writing FILE)" appended.
  explicit VtkErrorCapture(const char* writing_variable);
  ~VtkErrorCapture();  ///< puts the previous output window back
  VtkErrorCapture(const VtkErrorCapture&) = delete;
  VtkErrorCapture& operator=(const VtkErrorCapture&) = delete;

  /// The first error since construction, as one line ("vtkPNGWriter: Unable to open file F"),
  /// or empty.
  std::string first_error() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// How vtkErrorMacro's text begins (vtkOutputWindowDisplayErrorText).
inline constexpr const char* kVtkErrorPrefix = "ERROR: In ";
/// Whether `text`, handed to an output window as an error, is vtkErrorMacro's (ParaView hands
/// Python's stderr to the output window as errors too).
bool is_vtk_error(const std::string& text);

/// VTK's error text ("ERROR: In FILE.cxx, line N\nvtkClass (0x…): message\n\n") as one line,
/// "vtkClass: message", without the source location and object address.
std::string vtk_error_line(const std::string& text);

}  // namespace grainflow::insitu
