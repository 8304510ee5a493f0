#include "engine/contact_forces.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>

#include "engine/errors.hpp"
#include "engine/lanes.hpp"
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

ExactPairSums ExactPairSums::for_law(const PairMaterial& m, double max_radius_m) {
  // Hertz: F = 4/3 E* sqrt(R* d) d, here with R* = R/2 and d = R (Johnson, Contact Mechanics,
  // 1985, eq. 4.23).
  const double hertz_n = 4.0 / 3.0 * m.effective_youngs_pa *
                         std::sqrt(0.5 * max_radius_m * max_radius_m) * max_radius_m;
  const double force_n = 4 * hertz_n;
  return {ExactSumGrid(force_n), ExactSumGrid(force_n * max_radius_m)};
}

ContactForces::ContactForces(HertzMindlin particle_law, HertzMindlin wall_law, const Vec3& gravity,
                             const std::vector<PolygonWall>& walls,
                             std::optional<ExactPairSums> exact_sums)
    : particle_law_(particle_law),
      wall_law_(wall_law),
      gravity_(gravity),
      walls_(walls),
      rolling_(particle_law.material().rolling != RollingModel::kNone),
      exact_(exact_sums) {
  if (wall_law.material().rolling != particle_law.material().rolling)
    throw std::logic_error("ContactForces: one rolling model for both pairs");
}

namespace {
void require_rolling_slots(const NeighborList& list) {
  if (list.history_width() != 2)
    throw std::logic_error("ContactForces: rolling resistance needs a list of history width 2");
}
}  // namespace

ContactCounts ContactForces::compute(ParticleStore& p, NeighborList& list, double t_s,
                                     double dt_s) const {
  if (!rolling_) return compute_with<false>(p, list, t_s, dt_s);
  require_rolling_slots(list);
  return compute_with<true>(p, list, t_s, dt_s);
}

template <bool kRolling>
ContactCounts ContactForces::compute_with(ParticleStore& p, NeighborList& list, double t_s,
                                          double dt_s) const {
  // A particle's forces are summed in one order in every run of a mode.
  ContactCounts counts;
  if (!exact_) {
    start_sums(p, gravity_);
    counts.wall = add_wall_forces<kRolling>(p, list, t_s, dt_s);
    counts.particle_pairs = add_pair_forces<kRolling, false>(p, list, list.active_pairs(), dt_s);
  } else {
    // The exact pair sums start from zero; gravity and the walls are added to them after.
    start_sums(p, Vec3::Zero());
    counts.particle_pairs = add_pair_forces<kRolling, true>(p, list, list.active_pairs(), dt_s);
    add_gravity_to_exact_sums(p);
    counts.wall = add_wall_forces<kRolling>(p, list, t_s, dt_s);
  }
  return counts;
}

void ContactForces::start_sums(ParticleStore& p, const Vec3& g) const {
  // Raw pointers, held in registers: through the vectors, each store would make the compiler
  // load their data pointers again.
  Vec3 *const force = p.force_sums().data(), *const torque = p.torque_sums().data();
  std::int32_t* const contacts = p.contacts.data();
  const double* const radius = p.radius.data();
  const double mass_per_cubed_radius = p.mass_per_cubed_radius();
  const std::size_t n = p.n_local();
  for (std::size_t i = 0; i < n; ++i) {
    force[i] = sphere_mass_kg(mass_per_cubed_radius, radius[i]) * g;
    torque[i].setZero();
    contacts[i] = 0;
  }
}

void ContactForces::add_gravity_to_exact_sums(ParticleStore& p) const {
  Vec3* const force = p.force_sums().data();
  const std::int32_t* const contacts = p.contacts.data();
  const double* const radius = p.radius.data();
  const double mass_per_cubed_radius = p.mass_per_cubed_radius();
  const Vec3 g = gravity_;
  const std::size_t n = p.n_local();
  for (std::size_t i = 0; i < n; ++i) {
    if (contacts[i] > ExactSumGrid::kMaxTerms) [[unlikely]]
      throw RunError("particle " + std::to_string(p.id[i]) + " touches " +
                     std::to_string(contacts[i]) + " others at once; reproducible mode sums " +
                     std::to_string(ExactSumGrid::kMaxTerms) + " at most");
    force[i] += sphere_mass_kg(mass_per_cubed_radius, radius[i]) * g;
  }
}

// What the pair kernel reads and writes, as raw pointers: the compiler then keeps them in
// registers across the force updates.
struct PairArrays {
  explicit PairArrays(ParticleStore& p)
      : x(p.x.data()),
        v(p.v.data()),
        w(p.w.data()),
        radius(p.radius.data()),
        mass_per_cubed_radius(p.mass_per_cubed_radius()),
        id(p.id.data()),
        force(p.force_sums().data()),
        torque(p.torque_sums().data()),
        contacts(p.contacts.data()),
        n_local(p.n_local()) {}
  const Vec3* x;
  const Vec3* v;
  const Vec3* w;
  const double* radius;
  double mass_per_cubed_radius;
  const std::uint64_t* id;
  Vec3* force;
  Vec3* torque;
  std::int32_t* contacts;
  std::size_t n_local;
  double mass_kg(std::size_t i) const { return sphere_mass_kg(mass_per_cubed_radius, radius[i]); }
};

namespace {
// The list is filtered a chunk at a time, so that the touching pairs' data is still in cache
// when the law reads it.
constexpr std::size_t kChunkPairs = 512;
static_assert(kChunkPairs <= 1 << 16, "touching positions are 16-bit");

// The pairs of one chunk that touch, and the slots of the contacts that ended there.
struct ChunkContacts {
  std::array<std::uint16_t, kChunkPairs> touching;  // positions in the chunk, in list order
  std::array<std::int32_t, kChunkPairs> ended;
  std::size_t n_touching = 0, n_ended = 0;
};

// Finds the pairs whose spheres overlap; the others forget their spring, and a spring so
// forgotten (a contact that ended) is noted for the list to reuse. Whether a pair touches is
// branch-free: about a third of the list touches, in no pattern a branch predictor could learn.
// That a contact ends is a branch: it happens once in a contact's life, so it is almost never
// taken, and costs less than a store and an add on every pair; its spring is forgotten there
// too, not by a store on every pair.
void find_touching(const Vec3* x, const double* radius, std::span<NeighborPair> pairs,
                   ChunkContacts& out) {
  std::size_t n = 0, n_ended = 0;
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    NeighborPair& pair = pairs[k];
    const double r_sum = radius[pair.i] + radius[pair.j];
    const bool touches = (x[pair.i] - x[pair.j]).squaredNorm() < r_sum * r_sum;
    out.touching[n] = static_cast<std::uint16_t>(k);
    n += touches ? 1 : 0;
    if (!touches & (pair.slot != kNoSpring)) [[unlikely]] {
      out.ended[n_ended++] = pair.slot;
      pair.slot = kNoSpring;
    }
  }
  out.n_touching = n;
  out.n_ended = n_ended;
}
}  // namespace

template <bool kRolling, bool kExact>
std::int64_t ContactForces::add_pair_forces(ParticleStore& p, NeighborList& list,
                                            std::span<NeighborPair> pairs, double dt_s) const {
  const PairArrays a(p);
  ChunkContacts contacts;
  const auto& touching = contacts.touching;
  std::int64_t owned_pairs = 0;
  for (std::size_t begin = 0; begin < pairs.size(); begin += kChunkPairs) {
    const std::span<NeighborPair> chunk =
        pairs.subspan(begin, std::min(kChunkPairs, pairs.size() - begin));
    find_touching(a.x, a.radius, chunk, contacts);
    for (std::size_t e = 0; e < contacts.n_ended; ++e) list.release_spring(contacts.ended[e]);
    const std::size_t n = contacts.n_touching;
    for (std::size_t t = 0; t < n; t += kLanes) {
      // A last, partial pack repeats its first pair in the lanes left over; they are not kept.
      const int used = static_cast<int>(std::min<std::size_t>(kLanes, n - t));
      std::array<NeighborPair*, kLanes> pack;
      for (int l = 0; l < kLanes; ++l) pack[l] = &chunk[touching[t + (l < used ? l : 0)]];
      owned_pairs += add_pack_forces<kRolling, kExact>(a, list, pack, used, dt_s);
    }
  }
  return owned_pairs;
}

namespace {
// A pack's inputs, gathered lane by lane.
struct PackInput {
  Lanes3 d, v_i, v_j, w_i, w_j;  // d = x_i - x_j
  Lanes r_i, r_j, m_i, m_j;
  Lanes3 spring;  // zero for a contact that begins now
};

// The pack whose lane l is value(l), made in registers: lanes stored one by one and read back
// as a pack would stall the read until the stores retire (no store forwarding).
template <class F, std::size_t... L>
Lanes lanes_of(F&& value, std::index_sequence<L...>) {
  return Lanes{value(L)...};
}
template <class F>
Lanes lanes_of(F&& value) {
  return lanes_of(value, std::make_index_sequence<kLanes>{});
}
// The same for a 3-vector: lane l is vector(l).
template <class F>
Lanes3 lanes3_of(F&& vector) {
  return {lanes_of([&](std::size_t l) { return vector(l).x(); }),
          lanes_of([&](std::size_t l) { return vector(l).y(); }),
          lanes_of([&](std::size_t l) { return vector(l).z(); })};
}

PackInput gather(const PairArrays& a, NeighborList& list,
                 const std::array<NeighborPair*, kLanes>& pack) {
  std::array<std::size_t, kLanes> i, j;
  std::array<const Vec3*, kLanes> spring;
  static const Vec3 zero = Vec3::Zero();
  for (std::size_t l = 0; l < i.size(); ++l) {
    i[l] = pack[l]->i, j[l] = pack[l]->j;
    const std::int32_t slot = pack[l]->slot;
    spring[l] = slot == kNoSpring ? &zero : &list.spring(slot);
  }
  PackInput in;
  in.d = lanes3_of([&](std::size_t l) { return a.x[i[l]] - a.x[j[l]]; });
  in.v_i = lanes3_of([&](std::size_t l) -> const Vec3& { return a.v[i[l]]; });
  in.v_j = lanes3_of([&](std::size_t l) -> const Vec3& { return a.v[j[l]]; });
  in.w_i = lanes3_of([&](std::size_t l) -> const Vec3& { return a.w[i[l]]; });
  in.w_j = lanes3_of([&](std::size_t l) -> const Vec3& { return a.w[j[l]]; });
  in.r_i = lanes_of([&](std::size_t l) { return a.radius[i[l]]; });
  in.r_j = lanes_of([&](std::size_t l) { return a.radius[j[l]]; });
  // As sphere_mass_kg, lane by lane: the same products in the same order.
  in.m_i = a.mass_per_cubed_radius * in.r_i * in.r_i * in.r_i;
  in.m_j = a.mass_per_cubed_radius * in.r_j * in.r_j * in.r_j;
  in.spring = lanes3_of([&](std::size_t l) -> const Vec3& { return *spring[l]; });
  return in;
}
}  // namespace

namespace {
// A pair whose force or torque (`unit`: N or N m) is too large for the exact sums: the run has
// gone unstable.
[[noreturn]] void throw_beyond_grid(const ExactSumGrid& grid, const char* unit, const PairArrays& a,
                                    std::size_t i, std::size_t j) {
  std::ostringstream msg;
  msg << "particles " << a.id[i] << " and " << a.id[j] << ": a force or torque of the pair "
      << "reached reproducible mode's exact-sum limit of " << grid.limit() << " " << unit
      << ": the run has gone unstable";
  throw RunError(msg.str());
}
// One torque term of pair (i, j) on the grid, refused beyond its limit.
Vec3 on_grid(const ExactSumGrid& grid, const Vec3& t, const PairArrays& a, std::size_t i,
             std::size_t j) {
  if (grid.beyond(t)) throw_beyond_grid(grid, "N m", a, i, j);
  return grid.round(t);
}
// A pack's terms for exact sums: the force on i and the torque terms on i and j, on their
// grids (the torques only with `round_torques`: with rolling resistance they are rounded once
// the rolling torque is in), and the lanes whose terms reach the grids' limits. Inlined, as the
// law is: called, it and add_exact_terms took a tenth of a reproducible window.
struct ExactPackTerms {
  Lanes3 force, torque_i, torque_j;
  LaneMask force_beyond, torque_beyond;
};
[[gnu::always_inline]] inline ExactPackTerms exact_pack_terms(const ExactPairSums& grids,
                                                              const Lanes3& f_ij,
                                                              const Lanes3& n_x_ft, Lanes arm_i,
                                                              Lanes arm_j, bool round_torques) {
  ExactPackTerms t;
  t.torque_i = -(arm_i * n_x_ft);
  t.torque_j = -(arm_j * n_x_ft);
  t.force_beyond = grids.force.beyond(f_ij);
  t.torque_beyond = grids.torque.beyond(t.torque_i) | grids.torque.beyond(t.torque_j);
  t.force = grids.force.round(f_ij);
  if (round_torques) {
    t.torque_i = grids.torque.round(t.torque_i);
    t.torque_j = grids.torque.round(t.torque_j);
  }
  return t;
}
// Adds pair (i, j)'s terms, already on their grids, to the sums of whichever of i and j are
// local, as the default loop does.
[[gnu::always_inline]] inline void add_exact_terms(const PairArrays& a, std::size_t i,
                                                   std::size_t j, const Vec3& force_term,
                                                   const Vec3& torque_i, const Vec3& torque_j,
                                                   std::int64_t& owned_pairs) {
  if (i < a.n_local) {
    a.force[i] += force_term;
    a.torque[i] += torque_i;
    ++a.contacts[i];
    ++owned_pairs;
  }
  if (j < a.n_local) {
    a.force[j] -= force_term;
    a.torque[j] += torque_j;
    ++a.contacts[j];
  }
}
}  // namespace

template <bool kRolling, bool kExact>
std::int64_t ContactForces::add_pack_forces(const PairArrays& a, NeighborList& list,
                                            const std::array<NeighborPair*, kLanes>& pack, int used,
                                            double dt_s) const {
  PackInput in = gather(a, list, pack);
  const Lanes r_sum = in.r_i + in.r_j;
  const Lanes dist = root(in.d.squaredNorm());
  KinematicsOf<Lanes, Lanes3> c;
  c.normal = in.d * (1.0 / dist);
  c.overlap_m = r_sum - dist;
  const Lanes arm_i = in.r_i - 0.5 * c.overlap_m;
  const Lanes arm_j = in.r_j - 0.5 * c.overlap_m;
  c.relative_velocity = in.v_i - in.v_j + c.normal.cross(arm_i * in.w_i + arm_j * in.w_j);
  c.effective_radius_m = in.r_i * in.r_j / r_sum;
  c.effective_mass_kg = in.m_i * in.m_j / (in.m_i + in.m_j);
  const ForceOf<Lanes, Lanes3> f = particle_law_.evaluate(c, in.spring, dt_s);
  const Lanes3 f_ij = f.total(c.normal);
  const Lanes3 n_x_ft = c.normal.cross(f.tangential);
  // d^2 < r_sum^2 (find_touching) can still round to dist >= r_sum: no overlap, no contact.
  // Decided only now, so that nothing waits for the square root before the law.
  const LaneMask touches = dist < r_sum;
  [[maybe_unused]] ExactPackTerms exact;
  if constexpr (kExact) exact = exact_pack_terms(*exact_, f_ij, n_x_ft, arm_i, arm_j, !kRolling);

  std::int64_t owned_pairs = 0;
  for (int l = 0; l < used; ++l) {
    NeighborPair& pair = *pack[l];
    if (!touches[l]) {
      if (pair.slot != kNoSpring) list.release_spring(pair.slot);
      pair.slot = kNoSpring;
      continue;
    }
    const std::size_t i = pair.i, j = pair.j;
    if (dist[l] == 0)
      throw RunError("particles " + std::to_string(a.id[i]) + " and " + std::to_string(a.id[j]) +
                     " have coincident centres");
    if constexpr (kExact) {
      if (exact.force_beyond[l]) [[unlikely]]
        throw_beyond_grid(exact_->force, "N", a, i, j);
      if (exact.torque_beyond[l]) [[unlikely]]
        throw_beyond_grid(exact_->torque, "N m", a, i, j);
    }
    // Every rank that sees the pair keeps its own copy of the spring, advanced identically.
    if (pair.slot == kNoSpring) pair.slot = list.new_spring();
    list.spring(pair.slot) = in.spring.lane(l);
    [[maybe_unused]] Vec3 rolling_i;  // the rolling torque on i; j receives its negative
    if constexpr (kRolling)
      rolling_i = epsd2_rolling_torque(
          c.normal.lane(l), a.w[i] - a.w[j], f.tangential_stiffness_n_m[l], f.normal_n[l],
          c.effective_radius_m[l], particle_law_.material().rolling_friction,
          list.rolling_spring(pair.slot), dt_s);
    if constexpr (kExact) {
      Vec3 t_i = exact.torque_i.lane(l), t_j = exact.torque_j.lane(l);
      if constexpr (kRolling) {
        t_i = on_grid(exact_->torque, t_i + rolling_i, a, i, j);
        t_j = on_grid(exact_->torque, t_j - rolling_i, a, i, j);
      }
      add_exact_terms(a, i, j, exact.force.lane(l), t_i, t_j, owned_pairs);
      continue;
    }
    const Vec3 f_l = f_ij.lane(l), t_l = n_x_ft.lane(l);
    // A pair across a subdomain boundary is counted where its owner (the smaller id) is local.
    if (i < a.n_local) {
      a.force[i] += f_l;
      a.torque[i] -= arm_i[l] * t_l;
      if constexpr (kRolling) a.torque[i] += rolling_i;
      ++a.contacts[i];
      ++owned_pairs;
    }
    if (j < a.n_local) {
      a.force[j] -= f_l;
      a.torque[j] -= arm_j[l] * t_l;
      if constexpr (kRolling) a.torque[j] -= rolling_i;
      ++a.contacts[j];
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
  for (const std::uint32_t i : list.near_walls()) {
    const std::span<WallCandidate> candidates = list.walls_of(i);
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
      c.effective_mass_kg = p.mass_kg(i);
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
      if (touched || candidates[c].slot == kNoSpring) continue;
      list.release_spring(candidates[c].slot);
      candidates[c].slot = kNoSpring;
    }
  }
  return touches_total;
}

}  // namespace grainflow
