#pragma once
// The deepest overlap between initial particles: a file of given positions may hold spheres
// that interpenetrate, which Hertz contacts turn into huge forces at the first step.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include "engine/particle_store.hpp"

namespace grainflow {

/// Two particles that overlap, and by how much.
struct Overlap {
  std::uint64_t id_a = 0;  ///< the smaller id
  std::uint64_t id_b = 0;
  double depth_m = 0;  ///< r_a + r_b - |x_a - x_b|
  double smaller_radius_m = 0;
  std::size_t index_a = 0;  ///< where id_a is in the particles searched (e.g. its line in a file)
  std::size_t index_b = 0;
  double fraction() const { return depth_m / smaller_radius_m; }  ///< of the smaller radius
};

/// The pair whose overlap is the largest fraction of its smaller radius, or nothing if no two
/// particles overlap. Candidates come from a grid of cells as wide as the largest diameter, so
/// the cost is O(N log N) for any spread of positions.
std::optional<Overlap> deepest_overlap(const std::vector<ParticleSpec>& particles);

}  // namespace grainflow
