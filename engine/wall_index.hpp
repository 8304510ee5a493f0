#pragma once
// For each cell of the grid, the walls a particle centred in it could touch.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "engine/cell_grid.hpp"
#include "engine/walls.hpp"

namespace grainflow {

/// Built once (walls do not move): a wall is listed for a cell when it comes within
/// half the cell diagonal plus `reach_m` of the cell centre, so that every wall a point of the
/// cell is nearer than reach_m to is listed.
class WallIndex {
 public:
  WallIndex(const CellGrid& grid, const std::vector<PolygonWall>& walls, double reach_m);

  /// Every wall not listed for a point's cell is at least this far from the point, m.
  double reach_m() const { return reach_m_; }

  std::span<const std::uint32_t> near(std::size_t cell) const {
    return {walls_.data() + start_[cell], start_[cell + 1] - start_[cell]};
  }

 private:
  double reach_m_;
  std::vector<std::uint32_t> start_;
  std::vector<std::uint32_t> walls_;
};

}  // namespace grainflow
