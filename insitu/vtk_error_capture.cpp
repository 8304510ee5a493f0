#include "insitu/vtk_error_capture.hpp"

#include <cstdlib>
#include <regex>

#include <vtkObjectFactory.h>
#include <vtkOutputWindow.h>
#include <vtkSmartPointer.h>

namespace grainflow::insitu {
namespace {

// Records the first error and passes every message on to the window it replaced, so that VTK's
// own text (and ParaView's formatting of it) still reaches the terminal.
class RecordingOutputWindow : public vtkOutputWindow {
 public:
  static RecordingOutputWindow* New();
  // vtkTypeMacro ends with its own ';', and clang-format would take the next line for its
  // continuation.
  // clang-format off
  vtkTypeMacro(RecordingOutputWindow, vtkOutputWindow)
  void DisplayText(const char* text) override { next_->DisplayText(text); }
  // clang-format on
  void DisplayErrorText(const char* text) override {
    // Only vtkErrorMacro's messages: ParaView sends Python's stderr here too (a warning, or the
    // "--- Logging error ---" of its own log handler), which is no failure.
    if (first_error_.empty() && text != nullptr && is_vtk_error(text)) {
      first_error_ = vtk_error_line(text);
      const char* file = std::getenv(writing_variable_);
      if (file != nullptr && file[0] != '\0' && first_error_.find(file) == std::string::npos)
        first_error_ += std::string(" (writing ") + file + ")";
    }
    next_->DisplayErrorText(text);
  }
  void DisplayWarningText(const char* text) override { next_->DisplayWarningText(text); }
  void DisplayGenericWarningText(const char* text) override {
    next_->DisplayGenericWarningText(text);
  }
  void DisplayDebugText(const char* text) override { next_->DisplayDebugText(text); }

  void set_next(vtkOutputWindow* next, const char* writing_variable) {
    next_ = next;
    writing_variable_ = writing_variable;
  }
  const std::string& first_error() const { return first_error_; }

 private:
  RecordingOutputWindow() = default;
  vtkSmartPointer<vtkOutputWindow> next_;
  const char* writing_variable_ = "";
  std::string first_error_;
};
vtkStandardNewMacro(RecordingOutputWindow);

}  // namespace

bool is_vtk_error(const std::string& text) {
  return text.starts_with(kVtkErrorPrefix);
}

std::string vtk_error_line(const std::string& text) {
  std::string line = text;
  // The first line is VTK's source location ("ERROR: In …, line N").
  if (is_vtk_error(line)) {
    const std::size_t end = line.find('\n');
    line = end == std::string::npos ? std::string() : line.substr(end + 1);
  }
  line = std::regex_replace(line, std::regex(R"( \(0x[0-9a-fA-F]+\))"), "");
  line = std::regex_replace(line, std::regex(R"(\s*\n\s*)"), " ");
  const std::size_t first = line.find_first_not_of(' ');
  const std::size_t last = line.find_last_not_of(' ');
  return first == std::string::npos ? std::string() : line.substr(first, last - first + 1);
}

struct VtkErrorCapture::Impl {
  vtkSmartPointer<vtkOutputWindow> previous;
  vtkSmartPointer<RecordingOutputWindow> window;
};

VtkErrorCapture::VtkErrorCapture(const char* writing_variable) : impl_(std::make_unique<Impl>()) {
  impl_->previous = vtkOutputWindow::GetInstance();
  impl_->window = vtkSmartPointer<RecordingOutputWindow>::New();
  impl_->window->set_next(impl_->previous, writing_variable);
  vtkOutputWindow::SetInstance(impl_->window);
}

VtkErrorCapture::~VtkErrorCapture() {
  vtkOutputWindow::SetInstance(impl_->previous);
}

std::string VtkErrorCapture::first_error() const {
  return impl_->window->first_error();
}

}  // namespace grainflow::insitu
