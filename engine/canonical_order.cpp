#include "engine/canonical_order.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

namespace grainflow {

LocalityGrid::LocalityGrid(const Vec3& lo, const Vec3& hi, double cell_m)
    : lo_(lo), inverse_cell_m_(1.0 / cell_m) {
  double cells = 1;
  for (int a = 0; a < 3; ++a) {
    dims_[a] = std::max<std::int64_t>(
        1, static_cast<std::int64_t>(std::ceil((hi[a] - lo[a]) * inverse_cell_m_)));
    cells *= static_cast<double>(dims_[a]);
  }
  if (cells > 4294967295.0) throw std::length_error("LocalityGrid: more than 2^32 cells");
}

std::uint32_t LocalityGrid::key(const Vec3& x) const {
  std::array<std::int64_t, 3> c{};
  for (int a = 0; a < 3; ++a) {
    // Clamped as a double: a far-away or non-finite point must not overflow the cast.
    double u = std::floor((x[a] - lo_[a]) * inverse_cell_m_);
    if (!(u > 0)) u = 0;  // NaN too
    c[a] = static_cast<std::int64_t>(std::min(u, static_cast<double>(dims_[a] - 1)));
  }
  return static_cast<std::uint32_t>((c[2] * dims_[1] + c[1]) * dims_[0] + c[0]);
}

void assign_order_keys(ParticleStore& p, const LocalityGrid& grid) {
  for (std::size_t i = 0; i < p.n_local(); ++i) p.order_key[i] = grid.key(p.x[i]);
}

std::vector<std::uint32_t> canonical_places(const ParticleStore& p) {
  const std::size_t n = p.size();
  std::vector<std::uint32_t> order(n), place(n);
  std::iota(order.begin(), order.end(), std::uint32_t{0});
  std::sort(order.begin(), order.end(),
            [&](std::uint32_t a, std::uint32_t b) { return canonically_before(p, a, b); });
  for (std::uint32_t k = 0; k < n; ++k) place[order[k]] = k;
  return place;
}

}  // namespace grainflow
