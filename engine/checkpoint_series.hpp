#pragma once
// The checkpoint files of a run's output directory: their names, the newest K kept, leftovers
// of a run killed while writing removed, and which one a restart from the directory takes.
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace grainflow {

/// Where the checkpoint of `step` goes in `dir`: DIR/checkpoint.h5, or numbered by step,
/// DIR/checkpoint-000000001234.h5, when several are kept.
std::filesystem::path checkpoint_file(const std::filesystem::path& dir, std::int64_t step,
                                      bool numbered);

/// The step in a numbered checkpoint's name, if `file` is one.
std::optional<std::int64_t> checkpoint_step(const std::filesystem::path& file);

/// Removes the temporary files (*.h5.tmp) that a run killed while writing a checkpoint left in
/// `dir`; returns those removed. Call on one rank.
std::vector<std::filesystem::path> remove_stale_temporaries(const std::filesystem::path& dir);

/// Removes the numbered checkpoints in `dir` beyond the newest `keep`. Call on one rank.
/// Throws RunError naming a file it cannot remove.
void prune_checkpoints(const std::filesystem::path& dir, int keep);

/// The checkpoints in `dir` a restart from it may continue, newest first: every
/// checkpoint*.h5 and filled.h5, by modification time, numbered ones of equal time by step.
std::vector<std::filesystem::path> restart_candidates(const std::filesystem::path& dir);

}  // namespace grainflow
