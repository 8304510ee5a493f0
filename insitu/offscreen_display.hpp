#pragma once
// How in-situ images are rendered without a window, and the private X server that needs.
#include <array>
#include <filesystem>
#include <string>

#include <mpi.h>

namespace grainflow::insitu {

/// The off-screen rendering path of this ParaView build. "OSMesa" and "EGL" need nothing. "X"
/// uses $DISPLAY when it is set; otherwise the lowest rank of each node starts an Xvfb (found on
/// $PATH, a free display number chosen by Xvfb itself, -noreset) and every rank of the node sets
/// DISPLAY to it. The server stays up until the last rank of its node has exited (however it
/// ends), since ParaView holds its X connection until process exit; a small keeper process then
/// stops it.
class OffscreenDisplay {
 public:
  /// Collective over comm. `backend` is GRAINFLOW_RENDER_BACKEND ("X", "OSMesa" or "EGL"); the
  /// screen is at least `image_size` pixels; Xvfb's output goes to log_dir/xvfb.log. Throws
  /// InputError (prefixed with `context`) on every rank, with the first failing node's reason,
  /// when Xvfb is needed but missing or does not start on some node.
  OffscreenDisplay(const std::string& backend, std::array<int, 2> image_size,
                   const std::filesystem::path& log_dir, const std::string& context, MPI_Comm comm);

  /// One line for the log: the path taken on rank 0's node.
  const std::string& description() const { return description_; }

 private:
  std::string description_;
};

}  // namespace grainflow::insitu
