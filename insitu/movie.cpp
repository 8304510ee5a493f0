#include "insitu/movie.hpp"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <utility>

#include "engine/errors.hpp"
#include "insitu/program_path.hpp"
#include "insitu/script_errors.hpp"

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

// A movie that fails with a write error (kWriteErrnos) is a failed write; any other ffmpeg
// failure only costs the movie. The write error, as strerror's text, that `messages` (ffmpeg's,
// which spells errno values as strerror does) or `code` name, or empty.
std::string write_error(const std::string& messages, const std::error_code& code = {}) {
  for (const int e : kWriteErrnos) {
    if (code.value() == e || messages.find(std::strerror(e)) != std::string::npos)
      return std::strerror(e);
  }
  return {};
}

std::string first_line(const std::string& text) {
  return text.substr(0, text.find('\n'));
}

// A directory of links that number a series' frames consecutively (ffmpeg wants consecutive
// numbers; the frames are named by step), removed when it goes.
class FrameLinks {
 public:
  FrameLinks(const std::filesystem::path& dir,
             const std::vector<std::pair<long long, std::filesystem::path>>& frames)
      : dir_(dir) {
    std::filesystem::remove_all(dir_, error_);
    std::filesystem::create_directories(dir_, error_);
    for (std::size_t k = 0; k < frames.size() && !error_; ++k) {
      char name[32];
      std::snprintf(name, sizeof name, "%08zu.png", k);
      std::filesystem::create_symlink(std::filesystem::absolute(frames[k].second), dir_ / name,
                                      error_);
    }
  }
  ~FrameLinks() {
    std::error_code ignored;
    std::filesystem::remove_all(dir_, ignored);
  }
  FrameLinks(const FrameLinks&) = delete;
  FrameLinks& operator=(const FrameLinks&) = delete;

  std::filesystem::path pattern() const { return dir_ / "%08d.png"; }
  const std::error_code& error() const { return error_; }

 private:
  std::filesystem::path dir_;
  std::error_code error_;
};

using Frames = std::vector<std::pair<long long, std::filesystem::path>>;

// Assembles one series into `movie`, or several side by side (ffmpeg's hstack: the images must
// be of one height); returns the log line. Throws RunError naming the movie when it cannot be
// written.
std::string assemble_movie(const std::filesystem::path& ffmpeg, const std::filesystem::path& movie,
                           const std::vector<Frames>& inputs, int fps,
                           const std::filesystem::path& log) {
  std::vector<std::unique_ptr<FrameLinks>> links;
  // -xerror: on a full disk ffmpeg otherwise exits 0 after "Error writing trailer".
  std::vector<std::string> args = {"-nostdin", "-y", "-xerror", "-loglevel", "error"};
  for (std::size_t k = 0; k < inputs.size(); ++k) {
    links.push_back(std::make_unique<FrameLinks>(
        movie.parent_path() / (".frames_" + movie.stem().string() + "_" + std::to_string(k)),
        inputs[k]));
    if (const std::string e = write_error({}, links.back()->error()); !e.empty())
      throw RunError("cannot write " + movie.string() + ": " + e + " (making its frame links)");
    args.insert(args.end(),
                {"-framerate", std::to_string(fps), "-i", links.back()->pattern().string()});
  }
  // H.264 in yuv420p wants even sides.
  const std::string even = "scale=trunc(iw/2)*2:trunc(ih/2)*2";
  if (inputs.size() > 1)
    args.insert(args.end(),
                {"-filter_complex", "hstack=inputs=" + std::to_string(inputs.size()) + "," + even});
  else
    args.insert(args.end(), {"-vf", even});
  args.insert(args.end(), {"-c:v", "libx264", "-pix_fmt", "yuv420p", "-crf", "23", movie.string()});
  const ProgramRun run = run_program(ffmpeg, args);
  // Kept for whoever wants ffmpeg's own words; not checked, since the movie's failure (a full
  // disk would be the log's too) is reported by itself.
  if (!run.output.empty()) std::ofstream(log, std::ios::app) << run.output;
  if (run.status == 0)
    return "movie " + movie.string() + " (" + std::to_string(inputs.front().size()) + " frames, " +
           std::to_string(fps) + " per second)";
  if (const std::string e = write_error(run.output); !e.empty())
    throw RunError("cannot write " + movie.string() + ": " + e +
                   " (ffmpeg: " + first_line(run.output) + ")");
  return "ffmpeg failed to make " + movie.string() + " (exit " + std::to_string(run.status) +
         (run.output.empty() ? "" : ": " + first_line(run.output)) + "; see " + log.string() + ")";
}

// The frames of `a` and `b` at the steps both have, in step order.
std::pair<Frames, Frames> common_steps(const Frames& a, const Frames& b) {
  std::map<long long, std::filesystem::path> in_b(b.begin(), b.end());
  Frames left, right;
  for (const auto& [step, path] : a) {
    const auto found = in_b.find(step);
    if (found == in_b.end()) continue;
    left.emplace_back(step, path);
    right.emplace_back(step, found->second);
  }
  return {left, right};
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
  std::map<std::filesystem::path, Frames> all;  // by directory / prefix
  for (const auto& dir : std::filesystem::directory_iterator(images_dir, ec)) {
    if (!dir.is_directory()) continue;
    std::map<std::string, Frames> series;
    for (const auto& file : std::filesystem::directory_iterator(dir.path(), ec)) {
      if (const auto frame = split_frame_name(file.path()))
        series[frame->first].emplace_back(frame->second, file.path());
    }
    for (auto& [prefix, frames] : series) {
      if (frames.size() < 2) continue;
      std::sort(frames.begin(), frames.end());
      lines.push_back(assemble_movie(*ffmpeg, dir.path() / (prefix + ".mp4"), {frames}, fps, log));
      all[dir.path().filename() / prefix] = frames;
    }
  }
  // The built-ins' two views side by side, for showing the method in one movie.
  const auto layers = all.find(std::filesystem::path("layers") / "layers");
  const auto boxes = all.find(std::filesystem::path("decomposition") / "decomposition");
  if (layers != all.end() && boxes != all.end()) {
    auto [left, right] = common_steps(layers->second, boxes->second);
    if (left.size() >= 2)
      lines.push_back(assemble_movie(*ffmpeg, images_dir / "layers_decomposition.mp4",
                                     {left, right}, fps, log));
  }
  return lines;
}

}  // namespace grainflow::insitu
