#pragma once
// Sums gravity, particle–particle and particle–wall contact forces and torques into the store.
#include <cstdint>
#include <utility>
#include <vector>

#include "engine/cell_grid.hpp"
#include "engine/contact_model.hpp"
#include "engine/particle_store.hpp"
#include "engine/wall_index.hpp"
#include "engine/walls.hpp"

namespace grainflow {

/// Contacts found in one force evaluation (each pair counted once).
struct ContactCounts {
  std::int64_t particle_pairs = 0;
  std::int64_t wall = 0;
};

/// Reads x, v, w, radius, mass, id of locals and ghosts; writes force, torque, contacts and the
/// history of locals. Each pair is evaluated with the smaller global id as "i", so both ranks
/// that see a pair across a boundary compute it identically. In reproducible mode each
/// particle's pair forces are also summed in the order of its partners' ids, so the sums (and
/// hence trajectories) do not depend on how particles are spread over ranks or ordered.
class ContactForces {
 public:
  ContactForces(HertzMindlin particle_law, HertzMindlin wall_law, Vec3 gravity,
                const std::vector<PolygonWall>& walls, const WallIndex& wall_index,
                bool reproducible = false);

  ContactCounts compute(ParticleStore& p, const CellGrid& grid, double t_s, double dt_s);

 private:
  void add_gravity(ParticleStore& p) const;
  std::int64_t add_pair_forces(ParticleStore& p, const CellGrid& grid, double dt_s);
  void sort_touching_by_ids(const ParticleStore& p);
  std::int64_t add_wall_forces(ParticleStore& p, const CellGrid& grid, double t_s,
                               double dt_s) const;

  HertzMindlin particle_law_;
  HertzMindlin wall_law_;
  Vec3 gravity_;
  const std::vector<PolygonWall>& walls_;
  const WallIndex& wall_index_;
  bool reproducible_;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> touching_;  // this step's touching pairs
};

}  // namespace grainflow
