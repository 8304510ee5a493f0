#include "engine/wall_index.hpp"

#include <algorithm>
#include <utility>

namespace grainflow {

WallIndex::WallIndex(const CellGrid& grid, const std::vector<PolygonWall>& walls, double reach_m)
    : reach_m_(reach_m) {
  const Vec3& h = grid.cell_size();
  const double reach = 0.5 * h.norm() + reach_m;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> cell_wall;  // (cell, wall)
  for (std::uint32_t k = 0; k < walls.size(); ++k) {
    const auto lo = grid.cell_coords(walls[k].bounding_min() - Vec3::Constant(reach));
    const auto hi = grid.cell_coords(walls[k].bounding_max() + Vec3::Constant(reach));
    for (int iz = lo[2]; iz <= hi[2]; ++iz)
      for (int iy = lo[1]; iy <= hi[1]; ++iy)
        for (int ix = lo[0]; ix <= hi[0]; ++ix) {
          const Vec3 centre = grid.origin() + Vec3(ix + 0.5, iy + 0.5, iz + 0.5).cwiseProduct(h);
          if (walls[k].distance(centre) <= reach)
            cell_wall.emplace_back(static_cast<std::uint32_t>(grid.linear(ix, iy, iz)), k);
        }
  }
  std::sort(cell_wall.begin(), cell_wall.end());
  start_.assign(grid.cell_count() + 1, 0);
  for (const auto& [cell, wall] : cell_wall) ++start_[cell + 1];
  for (std::size_t c = 0; c < grid.cell_count(); ++c) start_[c + 1] += start_[c];
  walls_.reserve(cell_wall.size());
  for (const auto& cw : cell_wall) walls_.push_back(cw.second);
}

}  // namespace grainflow
