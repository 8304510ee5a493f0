#pragma once
// Hertz–Mindlin spring–dashpot–slider law for one contact (particle–particle or particle–wall),
// or for kLanes contacts at once (engine/lanes).
#include <cmath>

#include "engine/lanes.hpp"
#include "engine/material.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// Geometry and kinematics of a contact as seen from particle i: Real is double and V Vec3 for
/// one contact, or Lanes and Lanes3 for a pack of them.
template <class Real, class V>
struct KinematicsOf {
  V normal;             ///< unit vector from the partner towards particle i
  Real overlap_m;       ///< > 0
  V relative_velocity;  ///< of i's contact point relative to the partner's, m/s
  Real effective_radius_m;
  Real effective_mass_kg;
};
using ContactKinematics = KinematicsOf<double, Vec3>;

/// Force on particle i, split so that the caller can form torques from the tangential part.
template <class Real, class V>
struct ForceOf {
  Real normal_n;  ///< along `normal`; may be negative (attractive) at the end of a contact
  V tangential;   ///< N, in the tangent plane
  Real tangential_stiffness_n_m;  ///< k_t this step, which the rolling spring scales
  V total(const V& normal) const { return normal_n * normal + tangential; }
};
using ContactForce = ForceOf<double, Vec3>;

/// Turns a contact's stored spring (a tangential displacement or force, or a rolling torque)
/// into the current tangent plane at its old length: the contact frame rotates with the
/// spheres. For one contact (Vec3) or a pack (Lanes3).
template <class V>
inline void keep_in_tangent_plane(V& spring, const V& normal) {
  using Real = decltype(spring.squaredNorm());  // double or Lanes
  const Real old_length2 = spring.squaredNorm();
  spring -= spring.dot(normal) * normal;
  const Real new_length2 = spring.squaredNorm();
  spring *= where(new_length2 > Real{}, root(old_length2 / new_length2), Real{} + 1.0);
}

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

  /// Evaluates the contact (or a pack of kLanes contacts, lane by lane) and advances its
  /// tangential spring by one step dt: `spring` is a displacement (m) or, for the *Force models,
  /// the elastic tangential force (N); a new contact starts from zero.
  /// Always inlined: it runs once per contact per step, and a call would spill the pair loop's
  /// registers (measured: about a tenth of the loop's instructions).
  template <class Real, class V>
  [[gnu::always_inline]] ForceOf<Real, V> evaluate(const KinematicsOf<Real, V>& c, V& spring,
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
template <class Real>
inline Real unloading_radius_ratio(Real overlap_m, Real v_n_m_s, double dt_s) {
  return where(v_n_m_s > Real{}, root(overlap_m / (overlap_m + v_n_m_s * dt_s)), Real{} + 1.0);
}

// Inline: it runs once per contact per step, inside the pair loop. Branch-free but for the
// material's own choices, so that each lane of a pack computes exactly what one contact would.
template <class Real, class V>
inline ForceOf<Real, V> HertzMindlin::evaluate(const KinematicsOf<Real, V>& c, V& spring,
                                               double dt_s) const {
  const Real one = Real{} + 1.0;
  const V& n = c.normal;
  const Real sqrt_rd = root(c.effective_radius_m * c.overlap_m);
  const Real k_n = 4.0 / 3.0 * m_.effective_youngs_pa * sqrt_rd;
  const Real k_t = 8.0 * m_.effective_shear_pa * sqrt_rd;
  const Real damping_root = damping_prefactor_ * root(c.effective_mass_kg * sqrt_rd);
  const Real g_n = damping_root * sqrt_two_e_;
  const Real g_t = damping_root * sqrt_eight_g_;

  const Real v_n = c.relative_velocity.dot(n);
  const V v_t = c.relative_velocity - v_n * n;
  ForceOf<Real, V> f;
  f.normal_n = k_n * c.overlap_m - g_n * v_n;
  f.tangential_stiffness_n_m = k_t;

  // Mindlin–Deresiewicz: a shrinking contact area carries proportionally less tangential load.
  if (rescales_) spring *= unloading_radius_ratio(c.overlap_m, v_n, dt_s);
  keep_in_tangent_plane(spring, n);
  if (spring_is_force_) {
    spring -= (k_t * dt_s) * v_t;
    f.tangential = spring - g_t * v_t;
  } else {
    spring += dt_s * v_t;
    f.tangential = -k_t * spring - g_t * v_t;
  }
  // No friction while the dashpot pulls the spheres together: there is no real contact force.
  const Real limit = m_.friction * positive_part(f.normal_n);
  const Real trial2 = f.tangential.squaredNorm();
  const auto slides = trial2 > limit * limit;
  f.tangential *= where(slides, limit / root(trial2), one);
  // The spring alone carries the sliding force. Resetting it to -(F_t + g_t v_t)/k_t instead
  // (which makes the next trial force exactly Coulomb's) stores a spring against the slip when
  // the dashpot dominates early in an impact; k_t grows faster than g_t with the overlap, and
  // friction then pushes along the slip (seen in tests/engine/wall_contact_test).
  spring = where(slides, spring_is_force_ ? V(f.tangential) : V(-f.tangential / k_t), spring);
  return f;
}

}  // namespace grainflow
