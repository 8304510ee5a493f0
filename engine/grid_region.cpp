#include "engine/grid_region.hpp"

namespace grainflow {

namespace {
double volume_m3(const Box& b) {
  return (b.hi - b.lo).cwiseMax(0.0).prod();
}

bool holds(const Box& outer, const Box& inner) {
  return (outer.lo.array() <= inner.lo.array()).all() &&
         (inner.hi.array() <= outer.hi.array()).all();
}
}  // namespace

std::optional<Box> grid_region(std::span<const Vec3> x, const std::optional<Box>& current,
                               const Box& my_box, const Box& domain, double cell_size_m) {
  Box bounds{my_box.lo.cwiseMax(domain.lo).cwiseMin(domain.hi), Vec3::Zero()};
  bounds.hi = bounds.lo;
  if (!x.empty()) bounds = {x[0], x[0]};
  for (const Vec3& p : x) {
    bounds.lo = bounds.lo.cwiseMin(p);
    bounds.hi = bounds.hi.cwiseMax(p);
  }
  const Vec3 margin = Vec3::Constant(kGridMarginCells * cell_size_m);
  const Box wanted{(bounds.lo - margin).cwiseMax(domain.lo),
                   (bounds.hi + margin).cwiseMin(domain.hi)};
  if (current && holds(*current, bounds) && volume_m3(*current) <= 2 * volume_m3(wanted))
    return std::nullopt;
  return wanted;
}

}  // namespace grainflow
