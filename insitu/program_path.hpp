#pragma once
// Finding the helper programs the in-situ layer runs (Xvfb, ffmpeg) and running them.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace grainflow::insitu {

/// The first executable called `name` in the directories of $PATH, if any.
std::optional<std::filesystem::path> find_on_path(const std::string& name);

/// What run_program saw: the exit status (-1 if the program could not start or was killed by a
/// signal) and everything the program wrote to stdout and stderr.
struct ProgramRun {
  int status = -1;
  std::string output;
};

/// Runs `program` with `args` (argv[1...]) to completion, stdin from /dev/null, and collects its
/// stdout and stderr through a pipe (a log file could sit on the very disk that ran full).
ProgramRun run_program(const std::filesystem::path& program, const std::vector<std::string>& args);

}  // namespace grainflow::insitu
