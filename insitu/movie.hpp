#pragma once
// MP4 movies of the rendered image series, assembled with ffmpeg at the end of a run.
#include <filesystem>
#include <string>
#include <vector>

namespace grainflow::insitu {

/// For every subdirectory D of `images_dir`, assembles each series of PNGs named PREFIX_NUMBER.png
/// (frames in the order of NUMBER) into D/PREFIX.mp4 with ffmpeg (H.264, `fps` frames a second),
/// when ffmpeg is on PATH. A series needs at least 2 frames. Returns one line per movie (or why
/// there is none) for the log; ffmpeg's messages go to images_dir/ffmpeg.log. Throws RunError
/// naming the movie when it cannot be written (a full disk, a read-only directory); another
/// ffmpeg failure only gets its line. When the built-in "layers" and "decomposition" series
/// both exist, their frames at the steps both have also go side by side into
/// images_dir/layers_decomposition.mp4. Serial: call it on one rank.
std::vector<std::string> assemble_movies(const std::filesystem::path& images_dir, int fps);

}  // namespace grainflow::insitu
