#include "engine/checkpoint_series.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <system_error>
#include <tuple>

#include "engine/errors.hpp"

namespace grainflow {

namespace fs = std::filesystem;

namespace {
constexpr std::string_view kPrefix = "checkpoint-";
constexpr std::string_view kSuffix = ".h5";

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> files;
  std::error_code ec;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec))
    if (it->is_regular_file(ec)) files.push_back(it->path());
  return files;
}
}  // namespace

fs::path checkpoint_file(const fs::path& dir, std::int64_t step, bool numbered) {
  if (!numbered) return dir / "checkpoint.h5";
  char name[48];
  std::snprintf(name, sizeof name, "checkpoint-%012lld.h5", static_cast<long long>(step));
  return dir / name;
}

std::optional<std::int64_t> checkpoint_step(const fs::path& file) {
  const std::string name = file.filename().string();
  if (name.size() <= kPrefix.size() + kSuffix.size() || !name.starts_with(kPrefix) ||
      !name.ends_with(kSuffix))
    return std::nullopt;
  const char* first = name.data() + kPrefix.size();
  const char* last = name.data() + name.size() - kSuffix.size();
  std::int64_t step = 0;
  const auto [end, ec] = std::from_chars(first, last, step);
  if (ec != std::errc() || end != last || step < 0) return std::nullopt;
  return step;
}

std::vector<fs::path> remove_stale_temporaries(const fs::path& dir) {
  std::vector<fs::path> removed;
  for (const fs::path& f : files_in(dir)) {
    const std::string name = f.filename().string();
    if (!name.ends_with(".h5.tmp")) continue;
    std::error_code ec;
    if (fs::remove(f, ec)) removed.push_back(f);
  }
  return removed;
}

void prune_checkpoints(const fs::path& dir, int keep) {
  std::vector<std::pair<std::int64_t, fs::path>> numbered;
  for (const fs::path& f : files_in(dir))
    if (const auto step = checkpoint_step(f)) numbered.emplace_back(*step, f);
  if (numbered.size() <= static_cast<std::size_t>(std::max(keep, 0))) return;
  std::sort(numbered.begin(), numbered.end(),
            [](const auto& a, const auto& b) { return a.first > b.first; });
  for (std::size_t i = static_cast<std::size_t>(keep); i < numbered.size(); ++i) {
    std::error_code ec;
    fs::remove(numbered[i].second, ec);
    if (ec)
      throw RunError("cannot remove the old checkpoint " + numbered[i].second.string() +
                     " (output.checkpoint_keep): " + ec.message());
  }
}

std::vector<fs::path> restart_candidates(const fs::path& dir) {
  using Key = std::tuple<fs::file_time_type, std::int64_t, fs::path>;
  std::vector<Key> found;
  for (const fs::path& f : files_in(dir)) {
    const std::string name = f.filename().string();
    const auto step = checkpoint_step(f);
    if (!step && name != "checkpoint.h5" && name != "filled.h5") continue;
    std::error_code ec;
    const fs::file_time_type time = fs::last_write_time(f, ec);
    if (!ec) found.emplace_back(time, step.value_or(-1), f);
  }
  std::sort(found.begin(), found.end(), [](const Key& a, const Key& b) { return a > b; });
  std::vector<fs::path> out;
  for (const Key& k : found) out.push_back(std::get<2>(k));
  return out;
}

}  // namespace grainflow
