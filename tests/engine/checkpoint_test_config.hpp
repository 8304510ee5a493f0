#pragma once
// The case the checkpoint tests write and check against: every parameter a checkpoint records
// away from its default, so that a parameter dropped on the way shows.
#include <cstdint>

#include "engine/case_config.hpp"
#include "support/test_case.hpp"

namespace grainflow::testing {

/// Gear5 for even seeds, velocity Verlet for odd ones.
inline CaseConfig checkpoint_test_config(std::uint64_t seed) {
  CaseConfig c = test_case(test_material(0.5, 0.4), 3.0e-5,
                           seed % 2 ? IntegratorKind::kVelocityVerlet : IntegratorKind::kGear5);
  c.wall_material = test_material(0.45, 0.35, 2.0e6);
  c.gravity = Vec3(0.125, -0.0625, -9.81);
  c.domain_min = Vec3(-0.05, -0.06, -0.0);
  c.domain_max = Vec3(0.05, 0.06, 0.41);
  return c;
}

}  // namespace grainflow::testing
