#pragma once
// Structure-of-arrays store of the particles a rank holds: locals first, then ghosts.
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "engine/contact_history.hpp"
#include "engine/vec3.hpp"

namespace grainflow {

/// What defines a new particle; the store derives mass and moment of inertia from the radius
/// and the density.
struct ParticleSpec {
  std::uint64_t id = 0;
  double radius_m = 0;
  double density_kg_m3 = 0;
  Vec3 position = Vec3::Zero();
  Vec3 velocity = Vec3::Zero();
  Vec3 angular_velocity = Vec3::Zero();
  std::int32_t layer = 0;
};

/// Mass of a sphere of radius r_m, kg, given rho (4/3) pi (ParticleStore::mass_per_cubed_radius):
/// the same operations in the same order as the stored masses of checkpoint versions 1-3 had
/// (rho * 4 / 3 * pi * r * r * r), so that it is the same value to the bit.
inline double sphere_mass_kg(double mass_per_cubed_radius, double r_m) {
  return mass_per_cubed_radius * r_m * r_m * r_m;
}

/// Moment of inertia of a solid sphere of mass m_kg and radius r_m, kg m^2: 2/5 m r^2.
inline double sphere_inertia_kg_m2(double m_kg, double r_m) {
  return 0.4 * m_kg * r_m * r_m;
}

/// Per-particle arrays. Positions carry their time derivatives up to the 5th (Gear's
/// six-value form, unscaled); angular velocity carries its derivatives up to the 4th.
/// Indices [0, n_local) are owned, [n_local, size()) are ghosts copied from neighbours. Only
/// the arrays of the fields a ghost carries (kGhostBuild: id, radius, layer, x, v, w) have
/// ghost rows; the others (a, dw, Gear's derivatives, force, torque, contacts)
/// hold n_local.
class ParticleStore {
 public:
  std::vector<std::uint64_t> id;
  std::vector<double> radius;  ///< m
  std::vector<std::int32_t> layer;

  std::vector<Vec3> x;   ///< position, m
  std::vector<Vec3> v;   ///< velocity, m/s
  std::vector<Vec3> a;   ///< acceleration, m/s^2
  std::vector<Vec3> x3;  ///< 3rd..5th time derivatives of position (Gear only)
  std::vector<Vec3> x4;
  std::vector<Vec3> x5;

  std::vector<Vec3> w;   ///< angular velocity, rad/s
  std::vector<Vec3> dw;  ///< angular acceleration, rad/s^2
  std::vector<Vec3> w3;  ///< 2nd..4th time derivatives of angular velocity (Gear only)
  std::vector<Vec3> w4;
  std::vector<Vec3> w5;

  std::vector<Vec3> force;             ///< N, summed each step (Gear only; see force_sums)
  std::vector<Vec3> torque;            ///< N m (Gear only)
  std::vector<std::int32_t> contacts;  ///< particle-particle plus wall contacts this step

  ContactHistory history;  ///< tangential springs, held by the owning particle of each pair

  /// The spheres' density, kg/m^3: one for all of them (the case's particle material), so that
  /// mass and moment of inertia follow from the radius and take no bytes a particle. NaN until
  /// set by set_density_kg_m3 or the first add_local.
  double density_kg_m3() const { return density_kg_m3_; }
  /// Sets the density; throws std::logic_error if the store already has another.
  void set_density_kg_m3(double density_kg_m3);
  /// rho (4/3) pi, kg/m^3: a sphere's mass over its cubed radius.
  double mass_per_cubed_radius() const { return mass_per_cubed_radius_; }
  /// Mass of particle i, kg.
  double mass_kg(std::size_t i) const { return sphere_mass_kg(mass_per_cubed_radius_, radius[i]); }
  /// Moment of inertia of particle i, kg m^2: a solid sphere's 2/5 m r^2.
  double inertia_kg_m2(std::size_t i) const { return sphere_inertia_kg_m2(mass_kg(i), radius[i]); }

  std::size_t size() const { return id.size(); }
  std::size_t n_local() const { return n_local_; }
  std::size_t n_ghost() const { return size() - n_local_; }

  /// Reserves room for n particles (locals and ghosts), so that adding them one by one does not
  /// leave the arrays at up to twice the size they need.
  void reserve(std::size_t n);
  /// Appends an owned particle (only while there are no ghosts).
  void add_local(const ParticleSpec& spec);
  /// Drops all ghosts, keeping the locals.
  void clear_ghosts();
  /// Keeps the locals with keep[i] != 0, in their order, and drops the rest (no ghosts).
  void remove_locals(std::span<const std::uint8_t> keep);
  /// Appends n zeroed locals (only while there are no ghosts); returns the first new index.
  std::size_t append_locals(std::size_t n);
  /// Appends n zeroed ghosts after the locals and any ghosts; returns the first new index.
  std::size_t append_ghosts(std::size_t n);
  /// Reorders the locals so that new index k holds old index order[k] (order is a permutation).
  void permute_locals(std::span<const std::size_t> order);

  /// Total kinetic energy (translation + rotation) of the locals, J.
  double kinetic_energy_j() const;

  /// Whether the Gear-only arrays (x3..x5, w3..w5, force, torque) are stored; they are empty
  /// otherwise, which saves 192 bytes a particle under velocity Verlet. On by default.
  bool holds_gear_derivatives() const { return gear_; }

  /// Where a step's force and torque sums accumulate: force and torque under Gear, whose
  /// corrector needs them beside the predicted accelerations; a and dw under velocity Verlet,
  /// whose corrector turns them into accelerations in place (the predictor has used the old
  /// ones by then).
  std::vector<Vec3>& force_sums() { return gear_ ? force : a; }
  std::vector<Vec3>& torque_sums() { return gear_ ? torque : dw; }
  /// Force on local i from the last completed step, N (m a under velocity Verlet).
  Vec3 force_n(std::size_t i) const { return gear_ ? force[i] : mass_kg(i) * a[i]; }
  /// Torque on local i from the last completed step, N m (I dw under velocity Verlet).
  Vec3 torque_nm(std::size_t i) const { return gear_ ? torque[i] : inertia_kg_m2(i) * dw[i]; }
  void set_gear_derivatives(bool on);
  /// Whether the store holds the arrays of a field with these FieldUse bits
  /// (engine/particle_fields): the optional ones only while they are switched on.
  bool holds(unsigned field_use) const;

  /// Heap bytes held by the per-particle arrays and the contact history (capacity, not size).
  std::size_t memory_bytes() const;

 private:
  /// n_total rows in the arrays ghosts carry (kGhostBuild), n_local in the others.
  void resize(std::size_t n_local, std::size_t n_total);
  std::size_t n_local_ = 0;
  void set_optional(unsigned field_use, bool on);
  bool gear_ = true;
  std::size_t ghosts_at_last_clear_ = 0;  // for the room a re-sort leaves
  double density_kg_m3_ = std::numeric_limits<double>::quiet_NaN();
  double mass_per_cubed_radius_ = std::numeric_limits<double>::quiet_NaN();  // rho (4/3) pi
};

}  // namespace grainflow
