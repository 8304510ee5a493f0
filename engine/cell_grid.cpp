#include "engine/cell_grid.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "engine/memory_usage.hpp"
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
  cell_start_.assign(cell_count() + 1, 0);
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
  // Each point's cell is needed twice here and nowhere after: a scratch, not held through the
  // list build's memory peak (4 B a point).
  std::vector<std::uint32_t> cell_of = faulted_in_vector<std::uint32_t>(n);
  resize_with_spare(sorted_, n, 0);
  // A counting sort over every cell: the grid covers the particles' bounding box (engine/
  // grid_region), so its cells are a few times the points, and one pass over them buys the
  // rows along x that the candidate loop reads as single runs.
  std::fill(cell_start_.begin(), cell_start_.end(), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const auto c = static_cast<std::uint32_t>(cell_index(x[i]));
    cell_of[i] = c;
    ++cell_start_[c];
  }
  for (std::size_t c = 1; c < cell_start_.size(); ++c) cell_start_[c] += cell_start_[c - 1];
  // cell_start_[c] is now the end of cell c; filled from the back, each end moves to its start
  // and each cell's points stay in increasing index order.
  for (std::size_t i = n; i-- > 0;)
    sorted_[--cell_start_[cell_of[i]]] = static_cast<std::uint32_t>(i);
}

}  // namespace grainflow
