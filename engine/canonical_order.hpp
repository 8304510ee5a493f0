#pragma once
// Reproducible mode's order of particles: by a locality key (the cell of one fixed grid over
// the whole domain), then by id. Every decomposition agrees on it, and in it a particle's
// neighbours are close, so that the pair loop that sums in this order reads memory in order.
#include <array>
#include <cstdint>
#include <vector>

#include "engine/particle_store.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// The cells of the locality key: one grid over the whole domain, numbered z, then y, then x
/// (as the contact grid), the same on every rank whatever its box.
class LocalityGrid {
 public:
  /// Cells of cell_m over [lo, hi]; refuses (std::length_error) more than 2^32 cells.
  LocalityGrid(const Vec3& lo, const Vec3& hi, double cell_m);
  /// The cell holding x (a point outside the domain: the nearest cell).
  std::uint32_t key(const Vec3& x) const;

 private:
  Vec3 lo_;
  double inverse_cell_m_;
  std::array<std::int64_t, 3> dims_;
};

/// Sets the locals' order keys from their positions. Called only at steps that every
/// decomposition shares (and that a restart does not repeat), with every rank's list rebuilt
/// there, so that a key is the same in every run and every ghost carries its owner's.
void assign_order_keys(ParticleStore& p, const LocalityGrid& grid);

/// Whether particle a precedes particle b in the canonical order: by order key, then by id.
inline bool canonically_before(const ParticleStore& p, std::size_t a, std::size_t b) {
  return p.order_key[a] < p.order_key[b] || (p.order_key[a] == p.order_key[b] && p.id[a] < p.id[b]);
}

/// place[k]: the position of particle k (local or ghost) in the canonical order of the store.
std::vector<std::uint32_t> canonical_places(const ParticleStore& p);

}  // namespace grainflow
