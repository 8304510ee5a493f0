#pragma once
// Where a rank's contact grid lies: over its particles, not over its whole box.
#include <optional>
#include <span>

#include "engine/decomposition.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Cells of margin around the particles' bounding box: at the peers' speeds (about 1 m/s) a
/// sphere crosses four cells in some twenty list builds, so the grid is rarely made anew.
inline constexpr double kGridMarginCells = 4;

/// The region a rank's contact grid should cover now, or nullopt to keep `current`: the
/// bounding box of the points x (locals and ghosts) grown by kGridMarginCells cells, within the
/// domain. A hopper's box is mostly empty, and the grid's per-cell arrays (its own and the wall
/// index's) cost bytes per cell, not per particle. `current` is kept while it holds every point
/// and is at most twice the volume the points need. With no points, a region at my_box.lo.
std::optional<Box> grid_region(std::span<const Vec3> x, const std::optional<Box>& current,
                               const Box& my_box, const Box& domain, double cell_size_m);

}  // namespace grainflow
