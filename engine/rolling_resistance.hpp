#pragma once
// Elastic–plastic spring rolling resistance of one contact (LIGGGHTS rolling_friction epsd2).
#include <algorithm>
#include <cmath>

#include "engine/contact_model.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Advances a contact's rolling spring by one step and returns the torque on particle i (the
/// partner receives its negative). The spring is the elastic rolling torque M_r (N m), raised by
/// k_r w_t dt with k_r = k_t R*^2 and w_t the tangential part of w_i - w_partner, and capped at
/// mu_r R* max(F_n, 0), where it turns plastic (LIGGGHTS-PUBLIC 3.8 src/rolling_model_epsd2.h and
/// doc/gran_rolling_friction_epsd2: Ai et al. 2011, Powder Technol. 206, EPSD with Iwashita and
/// Oda's k_r and no dashpot).
/// Unlike LIGGGHTS, the stored torque is first turned into the current tangent plane at its old
/// length (as the tangential spring is), so that a rotating contact frame does not leave it a
/// twisting part; on a plane the two are the same. No rolling friction while the dashpot pulls
/// the spheres together, as for sliding friction (LIGGGHTS: mu_r |F_n|).
[[gnu::always_inline]] inline Vec3 epsd2_rolling_torque(const Vec3& normal, const Vec3& relative_w,
                                                        double tangential_stiffness_n_m,
                                                        double normal_force_n,
                                                        double effective_radius_m,
                                                        double rolling_friction, Vec3& spring_nm,
                                                        double dt_s) {
  keep_in_tangent_plane(spring_nm, normal);
  const Vec3 w_t = relative_w - relative_w.dot(normal) * normal;
  const double k_r = tangential_stiffness_n_m * effective_radius_m * effective_radius_m;
  spring_nm += (k_r * dt_s) * w_t;
  const double limit = rolling_friction * effective_radius_m * std::max(normal_force_n, 0.0);
  const double trial2 = spring_nm.squaredNorm();
  if (trial2 > limit * limit) spring_nm *= limit / std::sqrt(trial2);
  return -spring_nm;
}

}  // namespace grainflow
