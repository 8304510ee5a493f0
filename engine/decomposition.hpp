#pragma once
// Domain decomposition by moving planes: a px × py × pz rectilinear grid of boxes, one per rank.
#include <array>
#include <span>
#include <vector>

#include <mpi.h>

#include "engine/case_config.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Axis-aligned box [lo, hi) of space owned by one rank.
struct Box {
  Vec3 lo = Vec3::Zero();
  Vec3 hi = Vec3::Zero();
  bool contains(const Vec3& x) const {
    return (x.array() >= lo.array()).all() && (x.array() < hi.array()).all();
  }
};

/// Ranks per axis for `ranks` ranks: the case's decomposition.grid, or slabs along its axis.
/// Throws InputError naming the case file and key when the grid's product is not `ranks`, or
/// when the boxes along an axis cannot all be at least `min_width_m` wide.
std::array<int, 3> rank_grid(const CaseConfig& config, int ranks, double min_width_m);

/// The planes along each axis (shared by all ranks: a rectilinear grid) and each rank's box.
/// Rank r sits at grid coordinates (ix, iy, iz) with r = ix + px (iy + py iz).
class Decomposition {
 public:
  /// Planes evenly spaced in space between the domain bounds; `rank` is the calling rank.
  Decomposition(const Vec3& domain_lo, const Vec3& domain_hi, std::array<int, 3> grid,
                double min_width_m, int rank);

  const std::array<int, 3>& grid() const { return grid_; }
  int rank_count() const { return grid_[0] * grid_[1] * grid_[2]; }
  int rank() const { return rank_; }
  std::array<int, 3> coords(int rank) const;
  int rank_at(const std::array<int, 3>& c) const;

  /// The rank whose box holds x; a point outside the domain goes to the nearest box.
  int owner_of(const Vec3& x) const;
  Box box(int rank) const;
  const Box& my_box() const { return my_box_; }
  /// The rank across my face on `axis` (side 0 low, 1 high), or -1 at the domain's edge.
  int neighbour(int axis, int side) const;

  /// grid[axis] + 1 positions along `axis`, ascending; the first and last are the domain bounds.
  std::span<const double> planes(int axis) const { return planes_[axis]; }
  /// Moves the planes along `axis`. Throws std::invalid_argument unless there are grid[axis]+1
  /// of them, the ends are the domain bounds and neighbours are at least min_width_m apart.
  void set_planes(int axis, std::vector<double> planes);
  /// True when every box is at least width_m wide along every axis split into several boxes
  /// (up to the rounding set_planes allows).
  bool boxes_at_least(double width_m) const;
  /// No two planes along an axis come closer (one contact-grid cell: closer planes lose ghosts).
  double min_width_m() const { return min_width_m_; }

 private:
  void update_my_box();

  std::array<int, 3> grid_;
  double min_width_m_;
  int rank_;
  std::array<std::vector<double>, 3> planes_;
  Box my_box_;
};

/// The planes along one axis that split points of the given weights into `parts` shares of
/// equal weight, as nearly as the points allow, keeping planes at least min_width_m apart and
/// from lo and hi. Returns parts + 1 positions (lo first, hi last), identical on every rank.
/// Collective over comm: each rank passes its own points (coordinate along the axis, weight).
std::vector<double> balanced_planes(std::span<const double> coord, std::span<const double> weight,
                                    double lo, double hi, int parts, double min_width_m,
                                    MPI_Comm comm);

}  // namespace grainflow
