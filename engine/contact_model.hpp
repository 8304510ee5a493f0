#pragma once
// Hertz–Mindlin spring–dashpot–slider law for one contact (particle–particle or particle–wall).
#include <algorithm>
#include <cmath>

#include "engine/material.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Geometry and kinematics of one contact as seen from particle i.
struct ContactKinematics {
  Vec3 normal;             ///< unit vector from the partner towards particle i
  double overlap_m;        ///< > 0
  Vec3 relative_velocity;  ///< of i's contact point relative to the partner's, m/s
  double effective_radius_m;
  double effective_mass_kg;
};

/// Force on particle i, split so that the caller can form torques from the tangential part.
struct ContactForce {
  double normal_n;  ///< along `normal`; may be negative (attractive) at the end of a contact
  Vec3 tangential;  ///< N, in the tangent plane
  double tangential_stiffness_n_m;  ///< k_t this step, which the rolling spring scales
  Vec3 total(const Vec3& normal) const { return normal_n * normal + tangential; }
};

/// The contact law with the pair's material constants folded in once.
///
/// Normal: F_n = k_n d - g_n v_n with k_n = 4/3 E* sqrt(R* d) (Hertz) and
/// g_n = -2 sqrt(5/6) beta sqrt(2 E* sqrt(R* d) m*) (LIGGGHTS gran_model_hertz), so that the
/// restitution coefficient equals the requested e for any impact speed.
/// Tangential: a spring k_t = 8 G* sqrt(R* d), a dashpot g_t (same form with S_t = 8 G* sqrt(R* d))
/// and a Coulomb slider: when the trial force exceeds mu max(F_n, 0) it is scaled back to that
/// and the spring set to carry it alone (after Luding 2008, Granular Matter 10; docs/theory.md
/// says where we differ). The spring is the pair's TangentialModel: the accumulated displacement
/// with F = -k_t xi (history), or the elastic force advanced by dF = -k_t v_t dt (mindlin_force,
/// Thornton et al. 2013, Powder Technol. 223 eq. 18); the rescale variants scale it by a/a_old
/// while the contact unloads, as LAMMPS' mindlin_rescale does.
/// The damped normal force is not clamped at zero: clamping would change e (design decision,
/// docs/theory.md).
class HertzMindlin {
 public:
  explicit HertzMindlin(const PairMaterial& m);

  /// Evaluates the contact and advances its tangential spring by one step dt: `spring` is a
  /// displacement (m) or, for the *Force models, the elastic tangential force (N); a new contact
  /// starts from zero.
  /// Always inlined: it runs once per contact per step, and a call would spill the pair loop's
  /// registers (measured: about a tenth of the loop's instructions).
  [[gnu::always_inline]] ContactForce evaluate(const ContactKinematics& c, Vec3& spring,
                                               double dt_s) const;

  const PairMaterial& material() const { return m_; }

 private:
  PairMaterial m_;
  double sqrt_two_e_ = 0;         // sqrt(2 E*)
  double sqrt_eight_g_ = 0;       // sqrt(8 G*)
  double damping_prefactor_ = 0;  // -2 sqrt(5/6) beta >= 0
  bool spring_is_force_ = false;  // the *Force models
  bool rescales_ = false;         // the *Rescale models
};

/// The factor a/a_old by which a rescale model shrinks the spring this step: the contact radius
/// a = sqrt(R* d) now over the one of the previous step, whose overlap was d + v_n dt (v_n > 0
/// separates). That is exact under velocity Verlet on a plane (positions advance with the very
/// half-step velocity the law sees) and first order in dt otherwise, and it needs no second
/// history value (docs/theory.md, "Tangential models"). 1 while the contact loads.
inline double unloading_radius_ratio(double overlap_m, double v_n_m_s, double dt_s) {
  if (!(v_n_m_s > 0)) return 1.0;
  return std::sqrt(overlap_m / (overlap_m + v_n_m_s * dt_s));
}

// Inline: it runs once per contact per step, inside the pair loop.
inline ContactForce HertzMindlin::evaluate(const ContactKinematics& c, Vec3& spring,
                                           double dt_s) const {
  const Vec3& n = c.normal;
  const double sqrt_rd = std::sqrt(c.effective_radius_m * c.overlap_m);
  const double k_n = 4.0 / 3.0 * m_.effective_youngs_pa * sqrt_rd;
  const double k_t = 8.0 * m_.effective_shear_pa * sqrt_rd;
  const double damping_root = damping_prefactor_ * std::sqrt(c.effective_mass_kg * sqrt_rd);
  const double g_n = damping_root * sqrt_two_e_;
  const double g_t = damping_root * sqrt_eight_g_;

  const double v_n = c.relative_velocity.dot(n);
  const Vec3 v_t = c.relative_velocity - v_n * n;
  ContactForce f;
  f.normal_n = k_n * c.overlap_m - g_n * v_n;
  f.tangential_stiffness_n_m = k_t;

  // Mindlin–Deresiewicz: a shrinking contact area carries proportionally less tangential load.
  if (rescales_) spring *= unloading_radius_ratio(c.overlap_m, v_n, dt_s);
  // Keep the spring in the current tangent plane at its old length (the contact frame rotates).
  const double old_length2 = spring.squaredNorm();
  spring -= spring.dot(n) * n;
  const double new_length2 = spring.squaredNorm();
  if (new_length2 > 0) spring *= std::sqrt(old_length2 / new_length2);
  if (spring_is_force_) {
    spring -= (k_t * dt_s) * v_t;
    f.tangential = spring - g_t * v_t;
  } else {
    spring += v_t * dt_s;
    f.tangential = -k_t * spring - g_t * v_t;
  }
  // No friction while the dashpot pulls the spheres together: there is no real contact force.
  const double limit = m_.friction * std::max(f.normal_n, 0.0);
  const double trial2 = f.tangential.squaredNorm();
  if (trial2 > limit * limit) {
    f.tangential *= limit / std::sqrt(trial2);
    // The spring alone carries the sliding force. Resetting it to -(F_t + g_t v_t)/k_t instead
    // (which makes the next trial force exactly Coulomb's) stores a spring against the slip when
    // the dashpot dominates early in an impact; k_t grows faster than g_t with the overlap, and
    // friction then pushes along the slip (seen in tests/engine/wall_contact_test).
    if (spring_is_force_)
      spring = f.tangential;
    else
      spring = -f.tangential / k_t;
  }
  return f;
}

}  // namespace grainflow
