#include "engine/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/vector_growth.hpp"

namespace grainflow {

CellGrid::CellGrid(const Vec3& lo, const Vec3& hi, double min_cell_size_m) : lo_(lo) {
  const Vec3 extent = hi - lo;
  for (int k = 0; k < 3; ++k) {
    dims_[k] = std::max(1, static_cast<int>(std::floor(extent[k] / min_cell_size_m)));
    cell_size_[k] = extent[k] / dims_[k];
    inv_cell_size_[k] = 1.0 / cell_size_[k];
  }
  if (static_cast<double>(dims_[0]) * dims_[1] * dims_[2] > kMaxGridCells)
    throw std::length_error("cell grid too large for 32-bit cell indices");
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx)
        if (dz > 0 || (dz == 0 && (dy > 0 || (dy == 0 && dx > 0))))
          half_stencil_.push_back({dx, dy, dz});
  cell_run_.assign(cell_count(), 0);
}

std::array<int, 3> CellGrid::cell_coords(const Vec3& p) const {
  std::array<int, 3> c{};
  for (int k = 0; k < 3; ++k)
    c[k] = std::clamp(static_cast<int>(std::floor((p[k] - lo_[k]) * inv_cell_size_[k])), 0,
                      dims_[k] - 1);
  return c;
}

std::size_t CellGrid::cell_index(const Vec3& p) const {
  const auto c = cell_coords(p);
  return linear(c[0], c[1], c[2]);
}

void CellGrid::bin(std::span<const Vec3> x) {
  const std::size_t n = x.size();
  for (const std::uint32_t c : occupied_) cell_run_[c] = 0;
  occupied_.clear();
  run_start_.assign(1, 0);
  resize_with_spare(cell_of_, n, 0);
  resize_with_spare(sorted_, n, 0);
  // Counts first (run_start_[r] counts run r - 1 until the prefix sum below).
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<std::uint32_t>(cell_index(x[i]));
    cell_of_[i] = c;
    if (cell_run_[c] == 0) {
      occupied_.push_back(c);
      cell_run_[c] = static_cast<std::uint32_t>(occupied_.size());
      run_start_.push_back(0);
    }
    ++run_start_[cell_run_[c]];
  }
  for (std::size_t r = 1; r < run_start_.size(); ++r) run_start_[r] += run_start_[r - 1];
  // Scatter with a cursor per run (the run's start, advanced), then move the cursors back.
  for (std::size_t i = 0; i < n; ++i)
    sorted_[run_start_[cell_run_[cell_of_[i]] - 1]++] = static_cast<std::uint32_t>(i);
  for (std::size_t r = run_start_.size() - 1; r > 0; --r) run_start_[r] = run_start_[r - 1];
  run_start_[0] = 0;
}

}  // namespace grainflow
