#include "engine/contact_forces.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>

#include "engine/errors.hpp"
#include "engine/rolling_resistance.hpp"

namespace grainflow {

namespace {
// Wall contacts of one particle this step, for removing duplicates on shared edges.
struct WallTouch {
  std::uint32_t candidate;  // index into the particle's wall candidates
  std::uint32_t wall;
  WallPoint at;
  double distance2;  // m^2, centre to contact point
};
constexpr int kMaxWallTouches = 8;

// Where faces meet, one contact can be seen from several walls: the rim of an orifice or the
// outer corner of a box (edge and corner points of neighbouring faces), or an inner corner
// (a face and the edge of its neighbour). Nearest first, a contact on an edge or corner is a
// duplicate when its point lies on a wall already kept; faces' interior contacts always count.
int remove_duplicate_touches(std::array<WallTouch, kMaxWallTouches>& touches, int n,
                             const std::vector<PolygonWall>& walls, double radius) {
  // Insertion sort: n is at most a handful.
  const auto before = [](const WallTouch& a, const WallTouch& b) {
    return a.distance2 < b.distance2 || (a.distance2 == b.distance2 && a.wall < b.wall);
  };
  for (int s = 1; s < n; ++s)
    for (int u = s; u > 0 && before(touches[u], touches[u - 1]); --u)
      std::swap(touches[u], touches[u - 1]);
  const double tol = 1e-9 + 1e-6 * radius;
  int kept = 0;
  for (int s = 0; s < n; ++s) {
    bool duplicate = false;
    for (int u = 0; u < kept && !duplicate && !touches[s].at.on_face_interior; ++u)
      duplicate = walls[touches[u].wall].distance(touches[s].at.point) < tol;
    if (!duplicate) touches[kept++] = touches[s];
  }
  return kept;
}
// The walls particle i touches, nearest first, each contact once.
int collect_wall_touches(const ParticleStore& p, std::size_t i,
                         std::span<const WallCandidate> candidates,
                         const std::vector<PolygonWall>& walls, double t_s,
                         std::array<WallTouch, kMaxWallTouches>& touches) {
  int n = 0;
  const double r = p.radius[i];
  for (std::uint32_t c = 0; c < candidates.size(); ++c) {
    const std::uint32_t k = candidates[c].wall;
    // The plane is never farther than the polygon: most candidates are rejected here.
    if (!walls[k].present_at(t_s) || std::abs(walls[k].plane_distance(p.x[i])) >= r) continue;
    const WallPoint wp = walls[k].closest_point(p.x[i]);
    const double d2 = (p.x[i] - wp.point).squaredNorm();
    if (d2 >= r * r) continue;
    if (n == kMaxWallTouches)
      throw RunError("particle " + std::to_string(p.id[i]) + " touches more than " +
                     std::to_string(kMaxWallTouches) + " walls at once");
    touches[n++] = {c, k, wp, d2};
  }
  return remove_duplicate_touches(touches, n, walls, r);
}

}  // namespace

ContactForces::ContactForces(HertzMindlin particle_law, HertzMindlin wall_law, Vec3 gravity,
                             const std::vector<PolygonWall>& walls)
    : particle_law_(particle_law),
      wall_law_(wall_law),
      gravity_(gravity),
      walls_(walls),
      rolling_(particle_law.material().rolling != RollingModel::kNone) {
  if (wall_law.material().rolling != particle_law.material().rolling)
    throw std::logic_error("ContactForces: one rolling model for both pairs");
}

namespace {
void require_rolling_slots(const NeighborList& list) {
  if (list.history_width() != 2)
    throw std::logic_error("ContactForces: rolling resistance needs a list of history width 2");
}
}  // namespace

ContactCounts ContactForces::compute_local(ParticleStore& p, NeighborList& list, double t_s,
                                           double dt_s) const {
  add_gravity(p);
  ContactCounts counts;
  const std::span<NeighborPair> pairs = list.pairs(ListPart::kLocalOnly);
  if (rolling_) {
    require_rolling_slots(list);
    counts.particle_pairs = add_pair_forces<true>(p, list, pairs, dt_s);
    counts.wall = add_wall_forces<true>(p, list, t_s, dt_s);
  } else {
    counts.particle_pairs = add_pair_forces<false>(p, list, pairs, dt_s);
    counts.wall = add_wall_forces<false>(p, list, t_s, dt_s);
  }
  return counts;
}

std::int64_t ContactForces::add_remaining_pairs(ParticleStore& p, NeighborList& list,
                                                double dt_s) const {
  const std::span<NeighborPair> pairs = list.pairs(ListPart::kRest);
  return rolling_ ? add_pair_forces<true>(p, list, pairs, dt_s)
                  : add_pair_forces<false>(p, list, pairs, dt_s);
}

void ContactForces::add_gravity(ParticleStore& p) const {
  std::vector<Vec3>& force = p.force_sums();
  std::vector<Vec3>& torque = p.torque_sums();
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    force[i] = p.mass[i] * gravity_;
    torque[i].setZero();
    p.contacts[i] = 0;
  }
}

template <bool kRolling>
std::int64_t ContactForces::add_pair_forces(ParticleStore& p, NeighborList& list,
                                            std::span<NeighborPair> pairs, double dt_s) const {
  const std::size_t n_local = p.n_local();
  // Raw pointers: the compiler then keeps them in registers across the force updates.
  const Vec3* const x = p.x.data();
  const Vec3* const v = p.v.data();
  const Vec3* const w = p.w.data();
  const double* const radius = p.radius.data();
  const double* const mass = p.mass.data();
  Vec3* const force = p.force_sums().data();
  Vec3* const torque = p.torque_sums().data();
  std::int32_t* const contacts = p.contacts.data();
  std::int64_t owned_pairs = 0;
  for (NeighborPair& pair : pairs) {
    const std::size_t i = pair.i, j = pair.j;
    const Vec3 d = x[i] - x[j];
    const double r_i = radius[i], r_j = radius[j];
    const double r_sum = r_i + r_j;
    const double dist2 = d.squaredNorm();
    // Most pairs of the list do not touch; a contact that ended forgets its spring. The
    // second test: d^2 < r_sum^2 can still round to dist >= r_sum (no overlap, no contact).
    const double dist = dist2 < r_sum * r_sum ? std::sqrt(dist2) : r_sum;
    if (dist >= r_sum) {
      pair.slot = kNoSpring;
      continue;
    }
    if (dist == 0)
      throw RunError("particles " + std::to_string(p.id[i]) + " and " + std::to_string(p.id[j]) +
                     " have coincident centres");
    ContactKinematics c;
    c.normal = d * (1.0 / dist);
    c.overlap_m = r_sum - dist;
    const double arm_i = r_i - 0.5 * c.overlap_m;
    const double arm_j = r_j - 0.5 * c.overlap_m;
    c.relative_velocity = v[i] - v[j] + c.normal.cross(arm_i * w[i] + arm_j * w[j]);
    c.effective_radius_m = r_i * r_j / r_sum;
    c.effective_mass_kg = mass[i] * mass[j] / (mass[i] + mass[j]);

    // Every rank that sees the pair keeps its own copy of the spring, advanced identically.
    if (pair.slot == kNoSpring) pair.slot = list.new_spring();
    const ContactForce f = particle_law_.evaluate(c, list.spring(pair.slot), dt_s);
    const Vec3 f_ij = f.total(c.normal);
    const Vec3 n_x_ft = c.normal.cross(f.tangential);
    [[maybe_unused]] Vec3 rolling_i;  // the rolling torque on i; j receives its negative
    if constexpr (kRolling)
      rolling_i = epsd2_rolling_torque(
          c.normal, w[i] - w[j], f.tangential_stiffness_n_m, f.normal_n, c.effective_radius_m,
          particle_law_.material().rolling_friction, list.rolling_spring(pair.slot), dt_s);
    // A pair across a subdomain boundary is counted where its owner (the smaller id) is local.
    if (i < n_local) {
      force[i] += f_ij;
      torque[i] -= arm_i * n_x_ft;
      if constexpr (kRolling) torque[i] += rolling_i;
      ++contacts[i];
      ++owned_pairs;
    }
    if (j < n_local) {
      force[j] -= f_ij;
      torque[j] -= arm_j * n_x_ft;
      if constexpr (kRolling) torque[j] -= rolling_i;
      ++contacts[j];
    }
  }
  return owned_pairs;
}

template <bool kRolling>
std::int64_t ContactForces::add_wall_forces(ParticleStore& p, NeighborList& list, double t_s,
                                            double dt_s) const {
  std::int64_t touches_total = 0;
  std::array<WallTouch, kMaxWallTouches> touches;
  std::vector<Vec3>& force = p.force_sums();
  std::vector<Vec3>& torque = p.torque_sums();
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    const std::span<WallCandidate> candidates = list.walls_of(i);
    if (candidates.empty()) continue;
    const int n_touch = collect_wall_touches(p, i, candidates, walls_, t_s, touches);
    for (int s = 0; s < n_touch; ++s) {
      const WallTouch& t = touches[s];
      const double r = p.radius[i];
      const double dist = std::sqrt(t.distance2);
      if (dist == 0)
        throw RunError("particle " + std::to_string(p.id[i]) + " has its centre on wall " +
                       walls_[t.wall].name());
      ContactKinematics c;
      c.normal = (p.x[i] - t.at.point) / dist;
      c.overlap_m = r - dist;
      c.relative_velocity = p.v[i] + c.normal.cross(dist * p.w[i]);
      c.effective_radius_m = r;
      c.effective_mass_kg = p.mass[i];
      std::int32_t& slot = candidates[t.candidate].slot;
      if (slot == kNoSpring) slot = list.new_spring();
      const ContactForce f = wall_law_.evaluate(c, list.spring(slot), dt_s);
      force[i] += f.total(c.normal);
      torque[i] -= dist * c.normal.cross(f.tangential);
      // Walls do not turn: the relative rotation is the particle's; R* is its radius.
      if constexpr (kRolling)
        torque[i] += epsd2_rolling_torque(c.normal, p.w[i], f.tangential_stiffness_n_m, f.normal_n,
                                          r, wall_law_.material().rolling_friction,
                                          list.rolling_spring(slot), dt_s);
      ++p.contacts[i];
      ++touches_total;
    }
    // Walls not touched (or touched at a point another wall already holds) forget their spring.
    for (std::uint32_t c = 0; c < candidates.size(); ++c) {
      bool touched = false;
      for (int s = 0; s < n_touch && !touched; ++s) touched = touches[s].candidate == c;
      if (!touched) candidates[c].slot = kNoSpring;
    }
  }
  return touches_total;
}

}  // namespace grainflow
