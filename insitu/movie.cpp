#include "insitu/movie.hpp"

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <map>
#include <optional>
#include <utility>

#include "insitu/program_path.hpp"

namespace grainflow::insitu {
namespace {

// PREFIX and NUMBER of PREFIX_NUMBER.png, if the name has that form.
std::optional<std::pair<std::string, long long>> split_frame_name(const std::filesystem::path& p) {
  if (p.extension() != ".png") return std::nullopt;
  const std::string stem = p.stem().string();
  const auto underscore = stem.rfind('_');
  if (underscore == std::string::npos || underscore == 0 || underscore + 1 == stem.size())
    return std::nullopt;
  const std::string digits = stem.substr(underscore + 1);
  if (!std::all_of(digits.begin(), digits.end(), [](unsigned char c) { return std::isdigit(c); }))
    return std::nullopt;
  return std::make_pair(stem.substr(0, underscore), std::stoll(digits));
}

}  // namespace

std::vector<std::string> assemble_movies(const std::filesystem::path& images_dir, int fps) {
  std::vector<std::string> lines;
  std::error_code ec;
  if (!std::filesystem::is_directory(images_dir, ec)) return lines;
  const std::optional<std::filesystem::path> ffmpeg = find_on_path("ffmpeg");
  if (!ffmpeg) {
    lines.push_back("no MP4 movies: ffmpeg is not on PATH (Debian: apt-get install ffmpeg)");
    return lines;
  }
  const std::filesystem::path log = images_dir / "ffmpeg.log";
  for (const auto& dir : std::filesystem::directory_iterator(images_dir, ec)) {
    if (!dir.is_directory()) continue;
    std::map<std::string, std::vector<std::pair<long long, std::filesystem::path>>> series;
    for (const auto& file : std::filesystem::directory_iterator(dir.path(), ec)) {
      if (const auto frame = split_frame_name(file.path()))
        series[frame->first].emplace_back(frame->second, file.path());
    }
    for (auto& [prefix, frames] : series) {
      if (frames.size() < 2) continue;
      std::sort(frames.begin(), frames.end());
      // ffmpeg wants consecutive numbers; the frames are named by step. Number them through
      // links in a scratch directory, removed afterwards.
      const std::filesystem::path scratch = dir.path() / (".frames_" + prefix);
      std::filesystem::remove_all(scratch, ec);
      std::filesystem::create_directories(scratch, ec);
      for (std::size_t k = 0; k < frames.size(); ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "%08zu.png", k);
        std::filesystem::create_symlink(std::filesystem::absolute(frames[k].second), scratch / name,
                                        ec);
      }
      const std::filesystem::path movie = dir.path() / (prefix + ".mp4");
      const int status = run_program(*ffmpeg,
                                     {"-nostdin", "-y", "-loglevel", "error", "-framerate",
                                      std::to_string(fps), "-i", (scratch / "%08d.png").string(),
                                      // H.264 in yuv420p wants even sides.
                                      "-vf", "scale=trunc(iw/2)*2:trunc(ih/2)*2", "-c:v", "libx264",
                                      "-pix_fmt", "yuv420p", "-crf", "23", movie.string()},
                                     log);
      std::filesystem::remove_all(scratch, ec);
      lines.push_back(status == 0
                          ? "movie " + movie.string() + " (" + std::to_string(frames.size()) +
                                " frames, " + std::to_string(fps) + " per second)"
                          : "ffmpeg failed to make " + movie.string() + " (exit " +
                                std::to_string(status) + "; see " + log.string() + ")");
    }
  }
  return lines;
}

}  // namespace grainflow::insitu
