#pragma once
// Finding the helper programs the in-situ layer runs (Xvfb, ffmpeg) and running them.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace grainflow::insitu {

/// The first executable called `name` in the directories of $PATH, if any.
std::optional<std::filesystem::path> find_on_path(const std::string& name);

/// Runs `program` with `args` (argv[1...]) to completion, its stdout and stderr appended to
/// `log_file` and stdin from /dev/null. Returns its exit status, or -1 if it could not start or
/// was killed by a signal.
int run_program(const std::filesystem::path& program, const std::vector<std::string>& args,
                const std::filesystem::path& log_file);

}  // namespace grainflow::insitu
