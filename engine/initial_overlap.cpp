#include "engine/initial_overlap.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace grainflow {
namespace {

// Cells per axis at most 2^20, so a cell's three coordinates pack into one 64-bit key; a wider
// spread gets wider cells (more candidates, never a missed pair).
constexpr double kMaxCellsPerAxis = 1 << 20;

struct Cells {
  Vec3 lo;
  Vec3 size;

  std::array<std::int64_t, 3> coords(const Vec3& x) const {
    std::array<std::int64_t, 3> c{};
    for (int k = 0; k < 3; ++k)
      c[k] = static_cast<std::int64_t>(
          std::clamp(std::floor((x[k] - lo[k]) / size[k]), 0.0, kMaxCellsPerAxis - 1));
    return c;
  }
  static std::uint64_t key(const std::array<std::int64_t, 3>& c) {
    return (static_cast<std::uint64_t>(c[2]) << 40) | (static_cast<std::uint64_t>(c[1]) << 20) |
           static_cast<std::uint64_t>(c[0]);
  }
};

Cells cells_for(const std::vector<ParticleSpec>& particles) {
  Vec3 lo = particles.front().position, hi = lo;
  double r_max = 0;
  for (const ParticleSpec& p : particles) {
    lo = lo.cwiseMin(p.position);
    hi = hi.cwiseMax(p.position);
    r_max = std::max(r_max, p.radius_m);
  }
  Cells cells{lo, Vec3::Zero()};
  for (int k = 0; k < 3; ++k)
    cells.size[k] = std::max(
        {2 * r_max, (hi[k] - lo[k]) / kMaxCellsPerAxis, std::numeric_limits<double>::min()});
  return cells;
}

void consider(const std::vector<ParticleSpec>& particles, std::size_t i, std::size_t j,
              std::optional<Overlap>& deepest) {
  const ParticleSpec& a = particles[i];
  const ParticleSpec& b = particles[j];
  const double depth = a.radius_m + b.radius_m - (a.position - b.position).norm();
  if (!(depth > 0)) return;
  if (b.id < a.id) std::swap(i, j);
  Overlap o{
      std::min(a.id, b.id), std::max(a.id, b.id), depth, std::min(a.radius_m, b.radius_m), i, j};
  if (!deepest || o.fraction() > deepest->fraction()) deepest = o;
}

}  // namespace

std::optional<Overlap> deepest_overlap(const std::vector<ParticleSpec>& particles) {
  if (particles.size() < 2) return std::nullopt;
  const Cells cells = cells_for(particles);
  std::vector<std::pair<std::uint64_t, std::size_t>> sorted;  // (cell key, particle)
  sorted.reserve(particles.size());
  for (std::size_t i = 0; i < particles.size(); ++i)
    sorted.emplace_back(Cells::key(cells.coords(particles[i].position)), i);
  std::sort(sorted.begin(), sorted.end());
  std::optional<Overlap> deepest;
  for (std::size_t i = 0; i < particles.size(); ++i) {
    const std::array<std::int64_t, 3> c = cells.coords(particles[i].position);
    for (std::int64_t dz = -1; dz <= 1; ++dz)
      for (std::int64_t dy = -1; dy <= 1; ++dy)
        for (std::int64_t dx = -1; dx <= 1; ++dx) {
          const std::array<std::int64_t, 3> n = {c[0] + dx, c[1] + dy, c[2] + dz};
          if (std::any_of(n.begin(), n.end(),
                          [](std::int64_t v) { return v < 0 || v >= kMaxCellsPerAxis; }))
            continue;
          const std::uint64_t key = Cells::key(n);
          auto it = std::lower_bound(sorted.begin(), sorted.end(), std::make_pair(key, i + 1));
          // Each pair once: only partners of a higher index, found from the lower one.
          for (; it != sorted.end() && it->first == key; ++it)
            consider(particles, i, it->second, deepest);
        }
  }
  return deepest;
}

}  // namespace grainflow
