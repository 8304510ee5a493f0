#pragma once
// Uniform grid of cubic cells over a fixed box, filled at each list build by a counting sort.
#include <algorithm>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <stdexcept>
#include <vector>

#include "engine/reach_filter.hpp"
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
/// every contact is between particles of the same or adjacent cells. Binning and the candidate
/// loop cost O(points + cells): each rank's grid covers only its particles' bounding box
/// (engine/grid_region), where the cells are a few times the points.
class CellGrid {
 public:
  CellGrid(const Vec3& lo, const Vec3& hi, double min_cell_size_m);

  /// Sorts points [0, x.size()) into cells; points outside the box go to the nearest cell.
  void bin(std::span<const Vec3> x);

  /// Calls f(a, b) once for every pair of points in the same or adjacent cells.
  template <class F>
  void for_each_candidate_pair(F&& f) const;
  /// Calls f(a, b, d2) for the candidate pairs, in the same order, whose centres are closer than
  /// radius[a] + radius[b] + filter.extra_m(), d2 the squared distance of their centres, m^2
  /// (in double precision; x and radius are the binned points'). The filter, made for this
  /// grid's origin, rejects most candidates first in single precision; it holds the points of
  /// a few rows of cells at a time.
  template <class F>
  void for_each_pair_in_reach(std::span<const Vec3> x, std::span<const double> radius,
                              ReachFilter& filter, F&& f) const;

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
  /// Points grouped by cell, cells in order of their linear index (so that a row of cells
  /// along x is one contiguous run), as indices into the binned array (valid after bin()).
  std::span<const std::uint32_t> sorted() const { return sorted_; }
  std::span<const std::uint32_t> in_cell(std::size_t c) const {
    return {sorted_.data() + cell_start_[c], cell_start_[c + 1] - cell_start_[c]};
  }

 private:
  /// Rows of cells for_each_pair_in_reach copies into its filter at once.
  static constexpr int kRowsPerLoad = 8;
  /// The sorted positions a group of rows [y0, y0 + kRowsPerLoad) of layer iz and their
  /// candidates lie in: those rows and the next (own), and the rows y0 - 1 to y0 + kRowsPerLoad
  /// of layer iz + 1 (above; empty in the top layer).
  std::array<SortedRange, 2> rows_to_load(int y0, int iz) const {
    const int ny = dims_[1], nz = dims_[2];
    const auto rows = [&](int y_first, int y_last, int z) {  // rows [y_first, y_last] of z
      return SortedRange{cell_start_[linear(0, std::max(y_first, 0), z)],
                         cell_start_[linear(0, std::min(y_last, ny - 1) + 1, z)]};
    };
    return {rows(y0, y0 + kRowsPerLoad, iz),
            iz + 1 < nz ? rows(y0 - 1, y0 + kRowsPerLoad, iz + 1) : SortedRange{}};
  }
  /// A cell's points and the sorted runs its candidates lie in (for_each_candidate_pair).
  struct CandidateRows {
    std::uint32_t first, last;          // the cell's points
    std::uint32_t own_row_end;          // its row's run ends here (dx = 0, +1)
    std::array<SortedRange, 4> rows{};  // the four other rows' runs, non-empty ones first
    int count = 0;                      // how many of them
  };
  CandidateRows candidate_rows(int ix, int iy, int iz) const;
  template <class F>
  void for_each_pair_in_reach_in_row(int iy, int iz, std::span<const Vec3> x,
                                     std::span<const double> radius, const ReachFilter& filter,
                                     F& f) const;

  Vec3 lo_;
  Vec3 cell_size_;
  Vec3 inv_cell_size_;
  std::array<int, 3> dims_{};
  // One word per cell and one per point: a hopper's box has several times more cells than
  // particles, so the per-cell array is most of the grid's memory.
  std::vector<std::uint32_t> cell_start_;  // per cell and one more: cell c is [start c, start c+1)
  std::vector<std::uint32_t> sorted_;      // the points in cell order
};

inline CellGrid::CandidateRows CellGrid::candidate_rows(int ix, int iy, int iz) const {
  // The 13 forward neighbours of a cell lie in 5 rows along x, and a row's cells are one run of
  // sorted_: the same cell's later points and the next cell's (dy = dz = 0), then the rows
  // dy = +1 (dz = 0) and dy = -1, 0, +1 (dz = +1), each over dx = -1..+1.
  const int nx = dims_[0], ny = dims_[1], nz = dims_[2];
  const std::uint32_t* const start = cell_start_.data();
  const std::size_t cell = linear(ix, iy, iz);
  const int x0 = ix > 0 ? ix - 1 : 0, x1 = ix + 1 < nx ? ix + 1 : ix;
  CandidateRows c{start[cell], start[cell + 1], start[linear(x1, iy, iz) + 1]};
  if (c.first == c.last) return c;
  const auto add_row = [&](int jy, int jz) {
    if (jy < 0 || jy >= ny || jz >= nz) return;
    const SortedRange run{start[linear(x0, jy, jz)], start[linear(x1, jy, jz) + 1]};
    if (run.size() > 0) c.rows[static_cast<std::size_t>(c.count++)] = run;
  };
  add_row(iy + 1, iz);
  add_row(iy - 1, iz + 1);
  add_row(iy, iz + 1);
  add_row(iy + 1, iz + 1);
  return c;
}

template <class F>
void CellGrid::for_each_candidate_pair(F&& f) const {
  // Five long loops a point (candidate_rows) instead of fourteen short ones, whose exits cost
  // more than their candidate tests.
  const int nx = dims_[0], ny = dims_[1], nz = dims_[2];
  const std::uint32_t* const point = sorted_.data();
  for (int iz = 0; iz < nz; ++iz)
    for (int iy = 0; iy < ny; ++iy)
      for (int ix = 0; ix < nx; ++ix) {
        const CandidateRows c = candidate_rows(ix, iy, iz);
        for (std::uint32_t s = c.first; s < c.last; ++s) {
          const std::uint32_t a = point[s];
          for (std::uint32_t t = s + 1; t < c.own_row_end; ++t) f(a, point[t]);
          for (int r = 0; r < c.count; ++r)
            for (std::uint32_t t = c.rows[r].first; t < c.rows[r].last; ++t) f(a, point[t]);
        }
      }
}

template <class F>
void CellGrid::for_each_pair_in_reach(std::span<const Vec3> x, std::span<const double> radius,
                                      ReachFilter& filter, F&& f) const {
  // The candidate loop, kRowsPerLoad rows of cells (along y) at a time: the points of those
  // rows, of the row after them and of the rows above (z + 1) are copied into the filter, a
  // small part of the points at once.
  if (filter.origin() != lo_) throw std::logic_error("ReachFilter: made for another grid");
  const int ny = dims_[1], nz = dims_[2];
  std::uint32_t most = 0;
  for (int iz = 0; iz < nz; ++iz)
    for (int y0 = 0; y0 < ny; y0 += kRowsPerLoad) {
      const auto [own, above] = rows_to_load(y0, iz);
      most = std::max(most, own.size() + above.size());
    }
  filter.reserve(most);
  for (int iz = 0; iz < nz; ++iz)
    for (int y0 = 0; y0 < ny; y0 += kRowsPerLoad) {
      const auto [own, above] = rows_to_load(y0, iz);
      filter.load(x, radius, sorted_.data(), own, above);
      for (int iy = y0; iy < std::min(y0 + kRowsPerLoad, ny); ++iy)
        for_each_pair_in_reach_in_row(iy, iz, x, radius, filter, f);
    }
}

template <class F>
void CellGrid::for_each_pair_in_reach_in_row(int iy, int iz, std::span<const Vec3> x,
                                             std::span<const double> radius,
                                             const ReachFilter& filter, F& f) const {
  const std::uint32_t* const point = sorted_.data();
  const double extra_m = filter.extra_m();
  for (int ix = 0; ix < dims_[0]; ++ix) {
    const CandidateRows c = candidate_rows(ix, iy, iz);
    for (std::uint32_t s = c.first; s < c.last; ++s) {
      const std::uint32_t a = point[s];
      const auto in_reach = [&](std::uint32_t t) {
        const std::uint32_t b = point[t];
        const double reach = radius[a] + radius[b] + extra_m;
        const double d2 = (x[a] - x[b]).squaredNorm();
        if (d2 < reach * reach) f(a, b, d2);
      };
      filter.for_each_candidate(s, s + 1, c.own_row_end, in_reach);
      for (int r = 0; r < c.count; ++r)
        filter.for_each_candidate(s, c.rows[r].first, c.rows[r].last, in_reach);
    }
  }
}

}  // namespace grainflow
