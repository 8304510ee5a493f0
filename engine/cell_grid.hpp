#pragma once
// Uniform grid of cubic cells over a fixed box, rebuilt each step by counting sort.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "engine/vec3.hpp"

namespace grainflow {

/// Contact-grid cell for a largest radius: slightly more than the largest diameter, so that
/// rounding never makes a cell too small for a contact.
inline double contact_cell_size_m(double max_radius_m) {
  return 2.001 * max_radius_m;
}

/// The most cells a grid may have: cell indices are 32-bit and per-axis counts ints. The case
/// reader refuses a domain that would need more (domain.max).
inline constexpr double kMaxGridCells = 2147483647.0;

/// Cells at least `min_cell_size` wide (the largest diameter plus any Verlet skin), so that
/// every contact is between particles of the same or adjacent cells. Binning costs O(points),
/// not O(cells): a hopper's box has far more cells than particles.
class CellGrid {
 public:
  CellGrid(const Vec3& lo, const Vec3& hi, double min_cell_size_m);

  /// Sorts points [0, x.size()) into cells; points outside the box go to the nearest cell.
  void bin(std::span<const Vec3> x);

  /// Calls f(a, b) once for every pair of points in the same or adjacent cells.
  template <class F>
  void for_each_candidate_pair(F&& f) const;

  std::size_t cell_index(const Vec3& p) const;
  std::array<int, 3> cell_coords(const Vec3& p) const;
  std::size_t linear(int ix, int iy, int iz) const {
    return (static_cast<std::size_t>(iz) * dims_[1] + iy) * dims_[0] + ix;
  }
  std::size_t cell_count() const {
    return static_cast<std::size_t>(dims_[0]) * dims_[1] * dims_[2];
  }
  const std::array<int, 3>& dims() const { return dims_; }
  const Vec3& cell_size() const { return cell_size_; }
  const Vec3& origin() const { return lo_; }
  /// Points grouped by cell (cells in order of first appearance), as indices into the binned
  /// array (valid after bin()).
  std::span<const std::uint32_t> sorted() const { return sorted_; }
  std::span<const std::uint32_t> in_cell(std::size_t c) const {
    const std::uint32_t r = cell_run_[c];
    if (r == 0) return {};
    return {sorted_.data() + run_start_[r - 1], run_start_[r] - run_start_[r - 1]};
  }
  /// Cell of point i of the last bin().
  std::uint32_t cell_of(std::size_t i) const { return cell_of_[i]; }

 private:
  Vec3 lo_;
  Vec3 cell_size_;
  Vec3 inv_cell_size_;
  std::array<int, 3> dims_{};
  // One word per cell, the rest per point or per occupied cell: a hopper's box has several
  // times more cells than particles, so the per-cell array is most of the grid's memory.
  std::vector<std::uint32_t> cell_of_;    // per point
  std::vector<std::uint32_t> cell_run_;   // per cell: 1 + its index in occupied_, 0 if empty
  std::vector<std::uint32_t> occupied_;   // cells with points, in order of first appearance
  std::vector<std::uint32_t> run_start_;  // occupied_.size() + 1 offsets into sorted_
  std::vector<std::uint32_t> sorted_;
  std::vector<std::array<int, 3>> half_stencil_;  // 13 forward neighbour offsets
};

template <class F>
void CellGrid::for_each_candidate_pair(F&& f) const {
  // Cell by cell: a cell's coordinates and its neighbours' bounds are worked out once per cell,
  // not once per point, and the inner loops run over two short runs of sorted_.
  const std::size_t layer = static_cast<std::size_t>(dims_[0]) * dims_[1];
  for (std::size_t k = 0; k < occupied_.size(); ++k) {
    const std::uint32_t c = occupied_[k];
    const std::uint32_t* const first = sorted_.data() + run_start_[k];
    const std::uint32_t n_c = run_start_[k + 1] - run_start_[k];
    for (std::uint32_t s = 0; s < n_c; ++s)
      for (std::uint32_t t = s + 1; t < n_c; ++t) f(first[s], first[t]);
    const int iz = static_cast<int>(c / layer);
    const int rem = static_cast<int>(c - static_cast<std::size_t>(iz) * layer);
    const int iy = rem / dims_[0];
    const int ix = rem - iy * dims_[0];
    for (const auto& o : half_stencil_) {
      const int jx = ix + o[0], jy = iy + o[1], jz = iz + o[2];
      if (jx < 0 || jy < 0 || jz < 0 || jx >= dims_[0] || jy >= dims_[1] || jz >= dims_[2])
        continue;
      const std::uint32_t r = cell_run_[linear(jx, jy, jz)];
      if (r == 0) continue;
      const std::uint32_t* const other = sorted_.data() + run_start_[r - 1];
      const std::uint32_t n_d = run_start_[r] - run_start_[r - 1];
      for (std::uint32_t s = 0; s < n_c; ++s)
        for (std::uint32_t t = 0; t < n_d; ++t) f(first[s], other[t]);
    }
  }
}

}  // namespace grainflow
