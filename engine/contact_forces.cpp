#include "engine/contact_forces.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <utility>

#include "engine/errors.hpp"

namespace grainflow {

namespace {
// Wall contacts of one particle this step, for removing duplicates on shared edges.
struct WallTouch {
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
int collect_wall_touches(const ParticleStore& p, std::size_t i, const CellGrid& grid,
                         const WallIndex& index, const std::vector<PolygonWall>& walls, double t_s,
                         std::array<WallTouch, kMaxWallTouches>& touches) {
  int n = 0;
  const double r = p.radius[i];
  for (const std::uint32_t k : index.near(grid.cell_of(i))) {
    if (!walls[k].present_at(t_s)) continue;
    const WallPoint wp = walls[k].closest_point(p.x[i]);
    const double d2 = (p.x[i] - wp.point).squaredNorm();
    if (d2 >= r * r) continue;
    if (n == kMaxWallTouches)
      throw RunError("particle " + std::to_string(p.id[i]) + " touches more than " +
                     std::to_string(kMaxWallTouches) + " walls at once");
    touches[n++] = {k, wp, d2};
  }
  return remove_duplicate_touches(touches, n, walls, r);
}

}  // namespace

ContactForces::ContactForces(HertzMindlin particle_law, HertzMindlin wall_law, Vec3 gravity,
                             const std::vector<PolygonWall>& walls, const WallIndex& wall_index,
                             bool reproducible)
    : particle_law_(particle_law),
      wall_law_(wall_law),
      gravity_(gravity),
      walls_(walls),
      wall_index_(wall_index),
      reproducible_(reproducible) {}

ContactCounts ContactForces::compute(ParticleStore& p, const CellGrid& grid, double t_s,
                                     double dt_s) {
  add_gravity(p);
  ContactCounts counts;
  counts.particle_pairs = add_pair_forces(p, grid, dt_s);
  counts.wall = add_wall_forces(p, grid, t_s, dt_s);
  return counts;
}

void ContactForces::add_gravity(ParticleStore& p) const {
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    p.force[i] = p.mass[i] * gravity_;
    p.torque[i].setZero();
    p.contacts[i] = 0;
  }
}

std::int64_t ContactForces::add_pair_forces(ParticleStore& p, const CellGrid& grid, double dt_s) {
  const std::size_t n_local = p.n_local();
  // Phase 1, a tight loop: most candidates do not touch.
  touching_.clear();
  grid.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    const double r_sum = p.radius[a] + p.radius[b];
    if ((p.x[a] - p.x[b]).squaredNorm() < r_sum * r_sum && (a < n_local || b < n_local))
      touching_.push_back({a, b});
  });
  if (reproducible_) sort_touching_by_ids(p);
  // Phase 2: the contact law on touching pairs. A pair across a subdomain boundary is counted
  // where its owner (the smaller id) is local.
  std::int64_t owned_pairs = 0;
  for (const auto& [a, b] : touching_) {
    // Canonical orientation: i has the smaller global id.
    const std::size_t i = p.id[a] < p.id[b] ? a : b;
    const std::size_t j = i == a ? b : a;
    const Vec3 d = p.x[i] - p.x[j];
    const double r_sum = p.radius[i] + p.radius[j];
    const double dist = d.norm();
    // d^2 < r_sum^2 can still round to dist >= r_sum: no overlap, no contact.
    if (dist >= r_sum) continue;
    if (dist == 0)
      throw RunError("particles " + std::to_string(p.id[i]) + " and " + std::to_string(p.id[j]) +
                     " have coincident centres");
    ContactKinematics c;
    c.normal = d / dist;
    c.overlap_m = r_sum - dist;
    const double arm_i = p.radius[i] - 0.5 * c.overlap_m;
    const double arm_j = p.radius[j] - 0.5 * c.overlap_m;
    c.relative_velocity = p.v[i] - p.v[j] + c.normal.cross(arm_i * p.w[i] + arm_j * p.w[j]);
    c.effective_radius_m = p.radius[i] * p.radius[j] / r_sum;
    c.effective_mass_kg = p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j]);

    const bool i_local = i < n_local;
    // The owner (smaller id) keeps the spring; a ghost owner's spring is read, not written.
    Vec3 ghost_spring;
    Vec3& spring = i_local ? p.history.spring(i, p.id[j], p.id[i])
                           : (ghost_spring = p.history.find(i, p.id[j]));
    const ContactForce f = particle_law_.evaluate(c, spring, dt_s);
    const Vec3 force = f.total(c.normal);
    const Vec3 n_x_ft = c.normal.cross(f.tangential);
    if (i_local) {
      p.force[i] += force;
      p.torque[i] -= arm_i * n_x_ft;
      ++p.contacts[i];
      ++owned_pairs;
    }
    if (j < n_local) {
      p.force[j] -= force;
      p.torque[j] -= arm_j * n_x_ft;
      ++p.contacts[j];
    }
  }
  return owned_pairs;
}

void ContactForces::sort_touching_by_ids(const ParticleStore& p) {
  // Pairs in lexicographic order of (smaller id, larger id): then every particle meets its
  // partners in increasing id order, its partners below it first, then those above.
  const auto key = [&](const std::pair<std::uint32_t, std::uint32_t>& pair) {
    const std::uint64_t u = p.id[pair.first], w = p.id[pair.second];
    return std::pair{std::min(u, w), std::max(u, w)};
  };
  std::sort(touching_.begin(), touching_.end(),
            [&](const auto& l, const auto& r) { return key(l) < key(r); });
}

std::int64_t ContactForces::add_wall_forces(ParticleStore& p, const CellGrid& grid, double t_s,
                                            double dt_s) const {
  std::int64_t touches_total = 0;
  std::array<WallTouch, kMaxWallTouches> touches;
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    const int n_touch = collect_wall_touches(p, i, grid, wall_index_, walls_, t_s, touches);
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
      Vec3& spring = p.history.spring(i, wall_key(t.wall), p.id[i]);
      const ContactForce f = wall_law_.evaluate(c, spring, dt_s);
      p.force[i] += f.total(c.normal);
      p.torque[i] -= dist * c.normal.cross(f.tangential);
      ++p.contacts[i];
      ++touches_total;
    }
  }
  return touches_total;
}

}  // namespace grainflow
