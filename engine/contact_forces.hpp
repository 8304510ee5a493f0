#pragma once
// Sums gravity, particle–particle and particle–wall contact forces and torques into the store.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "engine/contact_model.hpp"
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

/// Reads x, v, w, radius, mass, id of locals and ghosts; writes force, torque and contacts of
/// the locals and the springs in the neighbour list's slots. Each pair is evaluated in the
/// list's canonical orientation (the smaller global id as "i"), so both ranks that see a pair
/// across a boundary compute it, and advance their copies of its spring, identically. The
/// pairs are summed in list order: with a list in canonical order (reproducible mode) each
/// particle's forces are summed in its partners' canonical order (engine/canonical_order), so
/// trajectories do not depend on how particles are spread over ranks or ordered. With rolling
/// resistance (the laws' PairMaterial::rolling; the list's slots then hold a rolling spring
/// too) each contact adds the epsd2 rolling torque (engine/rolling_resistance).
class ContactForces {
 public:
  ContactForces(HertzMindlin particle_law, HertzMindlin wall_law, Vec3 gravity,
                const std::vector<PolygonWall>& walls);

  /// The locals' force and torque sums: gravity, the walls, then the list's pairs (those with a
  /// ghost read its updated x, v, w).
  ContactCounts compute(ParticleStore& p, NeighborList& list, double t_s, double dt_s) const;

 private:
  void add_gravity(ParticleStore& p) const;
  // kRolling: a compile-time choice, so that the loop without rolling resistance stays as it was.
  template <bool kRolling>
  std::int64_t add_pair_forces(ParticleStore& p, NeighborList& list, std::span<NeighborPair> pairs,
                               double dt_s) const;
  // The pairs of `pack` (kLanes of them, of which the first `used` count) through the law at once.
  template <bool kRolling>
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
};

}  // namespace grainflow
