#pragma once
// Sums gravity, particle–particle and particle–wall contact forces and torques into the store.
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "engine/contact_model.hpp"
#include "engine/exact_sum.hpp"
#include "engine/lanes.hpp"
#include "engine/neighbor_list.hpp"
#include "engine/particle_store.hpp"
#include "engine/wall_index.hpp"
#include "engine/walls.hpp"

namespace grainflow {

/// What the pair kernel reads and writes (engine/contact_forces.cpp).
struct PairArrays;

/// Contacts found in one force evaluation (each pair counted once).
struct ContactCounts {
  std::int64_t particle_pairs = 0;
  std::int64_t wall = 0;
};

/// Reproducible mode's grids for the pair terms (engine/exact_sum). Forces: up to four times
/// the Hertz force at an overlap of one radius between two of the largest spheres, which no
/// stable run comes near; torques: that times the largest radius (a lever arm is at most a
/// radius, and the rolling torque at most mu_r R* F_n).
struct ExactPairSums {
  ExactSumGrid force;
  ExactSumGrid torque;
  static ExactPairSums for_law(const PairMaterial& m, double max_radius_m);
};

/// Reads x, v, w, radius, mass, id of locals and ghosts; writes force, torque and contacts of
/// the locals and the springs in the neighbour list's slots. Each pair is evaluated in the
/// list's canonical orientation (the smaller global id as "i"), so both ranks that see a pair
/// across a boundary compute it, and advance their copies of its spring, identically. By
/// default the pairs are summed in list order. With exact sums (reproducible mode) each pair's
/// terms are rounded to a grid on which a particle's sum of them is exact, so that it does
/// not depend on the order the pairs come in, nor on which are evaluated: trajectories then do
/// not depend on how particles are spread over ranks, ordered or listed. With rolling
/// resistance (the laws' PairMaterial::rolling; the list's slots then hold a rolling spring
/// too) each contact adds the epsd2 rolling torque (engine/rolling_resistance).
class ContactForces {
 public:
  ContactForces(HertzMindlin particle_law, HertzMindlin wall_law, const Vec3& gravity,
                const std::vector<PolygonWall>& walls,
                std::optional<ExactPairSums> exact_sums = std::nullopt);
  // It refers to the walls its owner keeps: a copy would outlive them unnoticed.
  ContactForces(const ContactForces&) = delete;
  ContactForces& operator=(const ContactForces&) = delete;

  /// The locals' force and torque sums: gravity, the walls, then the list's pairs (those with a
  /// ghost read its updated x, v, w); with exact sums the pairs first, then gravity and walls.
  ContactCounts compute(ParticleStore& p, NeighborList& list, double t_s, double dt_s) const;

 private:
  template <bool kRolling>
  ContactCounts compute_with(ParticleStore& p, NeighborList& list, double t_s, double dt_s) const;
  // Sets the locals' force to m g, their torque and contact count to zero.
  void start_sums(ParticleStore& p, const Vec3& g) const;
  // Adds m g to exact pair sums, refusing a particle with more pair terms than they may hold.
  void add_gravity_to_exact_sums(ParticleStore& p) const;
  // kRolling, kExact: compile-time choices, so that the default loop stays as it was.
  template <bool kRolling, bool kExact>
  std::int64_t add_pair_forces(ParticleStore& p, NeighborList& list, std::span<NeighborPair> pairs,
                               double dt_s) const;
  // The pairs of `pack` (kLanes of them, of which the first `used` count) through the law at once.
  template <bool kRolling, bool kExact>
  std::int64_t add_pack_forces(const PairArrays& a, NeighborList& list,
                               const std::array<NeighborPair*, kLanes>& pack, int used,
                               double dt_s) const;
  template <bool kRolling>
  std::int64_t add_wall_forces(ParticleStore& p, NeighborList& list, double t_s, double dt_s) const;

  HertzMindlin particle_law_;
  HertzMindlin wall_law_;
  Vec3 gravity_;
  const std::vector<PolygonWall>& walls_;
  bool rolling_;
  std::optional<ExactPairSums> exact_;
};

}  // namespace grainflow
