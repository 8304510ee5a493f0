#pragma once
// How far the locals have moved since the neighbour list's build, in the terms its validity
// test needs (engine/neighbor_list): measured every step, merged over ranks.
#include <array>
#include <limits>
#include <span>

#include "engine/vec3.hpp"

namespace grainflow {

/// A rank's locals' displacements since the list's build; the ranks' are merged by an
/// elementwise maximum of as_doubles().
struct Displacements {
  static constexpr double kNone = -std::numeric_limits<double>::infinity();
  /// The largest |d_i - shift|^2 over the locals, m^2: d_i a local's displacement since the
  /// build, shift the list's common one (NeighborList::follow).
  double spread2_m2 = 0;
  /// The largest |d_i|^2 - m_i^2, m^2, m_i the local's wall margin: positive when some local
  /// may have reached a wall it has no candidate for.
  double wall_excess_m2 = kNone;
  /// The largest component of the d_i along each axis, and the smallest one negated, m.
  Vec3 max_m = Vec3::Constant(kNone), neg_min_m = Vec3::Constant(kNone);

  static constexpr int kDoubles = 8;
  std::array<double, kDoubles> as_doubles() const;
  static Displacements from_doubles(const std::array<double, kDoubles>& d);
};

/// The displacements of points x from their build positions x_at_build (as many), measured
/// from `shift_m`, against the points' wall margins. Every point gets the same arithmetic
/// wherever it is in the arrays.
Displacements measure_displacements(std::span<const Vec3> x,
                                    std::span<const Eigen::Vector3f> x_at_build,
                                    std::span<const float> wall_margin_m, const Vec3& shift_m);
/// measure_displacements one point at a time, the same but for the squares' rounding: the
/// version without AVX-512, and the reference the packed one is tested against.
Displacements measure_displacements_one_by_one(std::span<const Vec3> x,
                                               std::span<const Eigen::Vector3f> x_at_build,
                                               std::span<const float> wall_margin_m,
                                               const Vec3& shift_m);

}  // namespace grainflow
