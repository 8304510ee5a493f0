// Migration and halo exchange under mpirun, against serial references: every rank generates the
// same particle set (same seed), so each can check what it holds against brute force over the
// whole set. Run on 1..5 ranks, with slabs and every other rank grid the count allows.
#include "engine/exchange.hpp"

#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iterator>
#include <random>
#include <span>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "engine/cell_grid.hpp"
#include "engine/contact_history.hpp"
#include "engine/decomposition.hpp"
#include "engine/particle_fields.hpp"
#include "engine/particle_store.hpp"
#include "support/mpi_checks.hpp"

namespace grainflow {
namespace {

// Radii about 1 mm; the cutoff is the contact grid's cell size (the largest diameter).
constexpr double kRadiusMin = 0.975e-3, kRadiusMax = 1.175e-3;
constexpr double kCutoff = 2.001 * kRadiusMax;
constexpr std::size_t kCount = 3000;
const Vec3 kLo(0.0, 0.0, 0.0);
const Vec3 kHi(0.05, 0.04, 0.12);

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int world_size() {
  int s = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &s);
  return s;
}

std::int64_t sum_all(std::int64_t v) {
  MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_INT64_T, MPI_SUM, MPI_COMM_WORLD);
  return v;
}
std::uint64_t sum_all(std::uint64_t v) {
  MPI_Allreduce(MPI_IN_PLACE, &v, 1, MPI_UINT64_T, MPI_SUM, MPI_COMM_WORLD);
  return v;
}
Vec3 sum_all(Vec3 v) {
  MPI_Allreduce(MPI_IN_PLACE, v.data(), 3, MPI_DOUBLE, MPI_SUM, MPI_COMM_WORLD);
  return v;
}

using testing::Checks;

std::string text(const std::array<int, 3>& g) {
  return std::to_string(g[0]) + "x" + std::to_string(g[1]) + "x" + std::to_string(g[2]);
}

/// Every px × py × pz grid with product `ranks` (slabs along each axis among them).
std::vector<std::array<int, 3>> grids(int ranks) {
  std::vector<std::array<int, 3>> out;
  for (int px = 1; px <= ranks; ++px)
    for (int py = 1; py <= ranks; ++py)
      if (ranks % (px * py) == 0) out.push_back({px, py, ranks / (px * py)});
  return out;
}

/// Planes crowded towards each axis' low end (widths grow), so boxes differ in size.
void make_uneven(Decomposition& d) {
  for (int a = 0; a < 3; ++a) {
    const int g = d.grid()[a];
    if (g == 1) continue;
    std::vector<double> p(static_cast<std::size_t>(g) + 1);
    for (int k = 0; k <= g; ++k) p[k] = kLo[a] + (kHi[a] - kLo[a]) * std::pow(double(k) / g, 1.4);
    p.front() = kLo[a];
    p.back() = kHi[a];
    d.set_planes(a, p);
  }
}

Decomposition make_decomposition(const std::array<int, 3>& grid, bool uneven) {
  Decomposition d(kLo, kHi, grid, kCutoff, world_rank());
  if (uneven) make_uneven(d);
  return d;
}

/// The full particle set, ids 1..n in order, every field set to distinct values. Positions are
/// uniform below z_max, except that one particle in eight sits on an interior plane, on a
/// halo band's edge, or within 1e-12 m (or one ulp) of one.
ParticleStore make_set(const Decomposition& d, std::uint64_t seed, double z_max = kHi[2],
                       std::size_t n = kCount) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0), sym(-1.0, 1.0);
  auto random_vec = [&](double scale) {
    return Vec3(scale * sym(rng), scale * sym(rng), scale * sym(rng));
  };
  const Vec3 hi(kHi[0], kHi[1], z_max);
  ParticleStore s;
  for (std::size_t k = 0; k < n; ++k) {
    ParticleSpec spec;
    spec.id = k + 1;
    spec.radius_m = kRadiusMin + (kRadiusMax - kRadiusMin) * unit(rng);
    spec.density_kg_m3 = 2500.0;  // one a store: mass and inertia follow from the radius
    for (int a = 0; a < 3; ++a) spec.position[a] = kLo[a] + (hi[a] - kLo[a]) * unit(rng);
    if (k % 8 == 0) {
      const int a = static_cast<int>(rng() % 3);
      const auto planes = d.planes(a);
      const double q = planes[rng() % planes.size()];
      const double offsets[] = {0.0,
                                kCutoff,
                                -kCutoff,
                                kCutoff + 1e-12,
                                kCutoff - 1e-12,
                                -kCutoff + 1e-12,
                                -kCutoff - 1e-12,
                                1e-12,
                                -1e-12};
      const double o = offsets[rng() % std::size(offsets)];
      double c = q + o;
      if (rng() % 4 == 0) c = std::nextafter(c, rng() % 2 ? 1.0 : -1.0);
      if (c >= kLo[a] && c < hi[a]) spec.position[a] = c;
    }
    spec.velocity = random_vec(1.0);
    spec.angular_velocity = random_vec(50.0);
    spec.layer = static_cast<std::int32_t>(k % 7);
    s.add_local(spec);
    const std::size_t i = s.size() - 1;
    for (auto* f : {&s.a, &s.x3, &s.x4, &s.x5, &s.dw, &s.w3, &s.w4, &s.w5})
      (*f)[i] = random_vec(9.0);
    s.contacts[i] = static_cast<std::int32_t>(k % 5);
    // 0..16 entries, walls among them, so full histories and wall filtering are exercised.
    const std::size_t entries = (k * 7) % 17;
    std::vector<PartnerKey> partners;
    std::vector<Vec3> springs;
    for (std::size_t e = 0; e < entries; ++e) {
      partners.push_back(e % 3 == 1 ? wall_key(e + k % 4) : particle_key((k + 1 + e * 37) % n + 1));
      springs.push_back(random_vec(1e-4));
    }
    s.history.set(i, partners, springs);
  }
  return s;
}

/// Appends particle j of `from` to `to` as a local, copying every field.
void copy_local(const ParticleStore& from, std::size_t j, ParticleStore& to) {
  const std::size_t i = to.append_locals(1);
  to.id[i] = from.id[j];
  to.radius[i] = from.radius[j];
  to.layer[i] = from.layer[j];
  to.contacts[i] = from.contacts[j];
  for (auto f : {&ParticleStore::x, &ParticleStore::v, &ParticleStore::a, &ParticleStore::x3,
                 &ParticleStore::x4, &ParticleStore::x5, &ParticleStore::w, &ParticleStore::dw,
                 &ParticleStore::w3, &ParticleStore::w4, &ParticleStore::w5, &ParticleStore::force,
                 &ParticleStore::torque})
    (to.*f)[i] = (from.*f)[j];
  to.history.copy_particle(i, from.history, j);
}

/// The particles of `all` whose index passes `select`, as this rank's starting locals.
template <class Select>
ParticleStore subset(const ParticleStore& all, Select select) {
  ParticleStore s;
  s.set_density_kg_m3(all.density_kg_m3());  // as the engine's, also where none start
  for (std::size_t j = 0; j < all.size(); ++j)
    if (select(j)) copy_local(all, j, s);
  return s;
}

/// Empty when local i of s carries exactly what particle j of ref does (force and torque
/// excepted: they are recomputed each step); otherwise the first difference.
std::string local_mismatch(const ParticleStore& s, std::size_t i, const ParticleStore& ref,
                           std::size_t j) {
  const std::string who = "particle " + std::to_string(ref.id[j]) + ": ";
  if (s.radius[i] != ref.radius[j]) return who + "radius";
  if (s.layer[i] != ref.layer[j] || s.contacts[i] != ref.contacts[j])
    return who + "layer or contacts";
  const std::array<std::pair<const char*, std::vector<Vec3> ParticleStore::*>, 11> fields = {
      {{"x", &ParticleStore::x},
       {"v", &ParticleStore::v},
       {"a", &ParticleStore::a},
       {"x3", &ParticleStore::x3},
       {"x4", &ParticleStore::x4},
       {"x5", &ParticleStore::x5},
       {"w", &ParticleStore::w},
       {"dw", &ParticleStore::dw},
       {"w3", &ParticleStore::w3},
       {"w4", &ParticleStore::w4},
       {"w5", &ParticleStore::w5}}};
  for (const auto& [name, f] : fields)
    if ((s.*f)[i] != (ref.*f)[j]) return who + name;
  const auto p = s.history.partners(i), q = ref.history.partners(j);
  const auto sp = s.history.springs(i), sq = ref.history.springs(j);
  if (!std::equal(p.begin(), p.end(), q.begin(), q.end()) ||
      !std::equal(sp.begin(), sp.end(), sq.begin(), sq.end()))
    return who + "contact history";
  return {};
}

/// Same for ghost i of s: the ghost fields arrive, the history without walls, nothing else.
std::string ghost_mismatch(const ParticleStore& s, std::size_t i, const ParticleStore& ref,
                           std::size_t j) {
  const std::string who = "ghost " + std::to_string(ref.id[j]) + ": ";
  if (s.radius[i] != ref.radius[j] || s.layer[i] != ref.layer[j]) return who + "radius or layer";
  if (s.x[i] != ref.x[j] || s.v[i] != ref.v[j] || s.w[i] != ref.w[j]) return who + "x, v or w";
  // The fields a ghost does not carry have no ghost rows at all.
  std::string local_only_with_ghost_rows;
  for_each_stored(s, kAllFields, [&](const auto& field, const auto& array) {
    if (!field.carried_by(kGhostBuild) && array.size() != s.n_local())
      local_only_with_ghost_rows += std::string(" ") + field.name;
  });
  if (!local_only_with_ghost_rows.empty())
    return who + "ghost rows in" + local_only_with_ghost_rows;
  std::vector<PartnerKey> partners;
  std::vector<Vec3> springs;
  for (int k = 0; k < ref.history.count(j); ++k) {
    if (ref.history.partners(j)[k] & kWallKeyBit) continue;
    partners.push_back(ref.history.partners(j)[k]);
    springs.push_back(ref.history.springs(j)[k]);
  }
  const auto p = s.history.partners(i);
  const auto sp = s.history.springs(i);
  if (!std::equal(p.begin(), p.end(), partners.begin(), partners.end()) ||
      !std::equal(sp.begin(), sp.end(), springs.begin(), springs.end()))
    return who + "contact history (particle partners only)";
  return {};
}

/// Totals over the locals of all ranks: count, id sum, mass, momentum.
struct Totals {
  std::int64_t count = 0;
  std::uint64_t id_sum = 0;
  double mass = 0;
  Vec3 momentum = Vec3::Zero();
};
Totals local_totals(const ParticleStore& s, std::size_t begin, std::size_t end) {
  Totals t;
  for (std::size_t i = begin; i < end; ++i) {
    ++t.count;
    t.id_sum += s.id[i];
    t.mass += s.mass_kg(i);
    t.momentum += s.mass_kg(i) * s.v[i];
  }
  return t;
}
Totals global_totals(const ParticleStore& s) {
  Totals t = local_totals(s, 0, s.n_local());
  t.count = sum_all(t.count);
  t.id_sum = sum_all(t.id_sum);
  Vec3 mm(t.mass, 0, 0);
  mm = sum_all(mm);
  t.mass = mm[0];
  t.momentum = sum_all(t.momentum);
  return t;
}
void expect_same_totals(Checks& checks, const Totals& got, const Totals& want) {
  // Sums in a different order round differently: relative 1e-12.
  const bool ok = got.count == want.count && got.id_sum == want.id_sum &&
                  std::abs(got.mass - want.mass) <= 1e-12 * want.mass &&
                  (got.momentum - want.momentum).norm() <= 1e-12 * want.mass * 2.0;
  checks.expect(ok, [&] {
    return "totals: count " + std::to_string(got.count) + " vs " + std::to_string(want.count) +
           ", id sum " + std::to_string(got.id_sum) + " vs " + std::to_string(want.id_sum) +
           ", mass diff " + std::to_string(got.mass - want.mass) + ", momentum diff " +
           std::to_string((got.momentum - want.momentum).norm());
  });
}

/// Rank 0 checks that the locals of all ranks hold each id 1..n exactly once. Collective.
void expect_ids_partition(Checks& checks, const ParticleStore& s, std::size_t n) {
  const int ranks = world_size();
  int mine = static_cast<int>(s.n_local());
  std::vector<int> counts(static_cast<std::size_t>(ranks)), displs(counts.size());
  MPI_Gather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, 0, MPI_COMM_WORLD);
  int total = 0;
  for (int r = 0; r < ranks; ++r) {
    displs[r] = total;
    total += counts[r];
  }
  std::vector<std::uint64_t> ids(static_cast<std::size_t>(world_rank() == 0 ? total : 0));
  MPI_Gatherv(s.id.data(), mine, MPI_UINT64_T, ids.data(), counts.data(), displs.data(),
              MPI_UINT64_T, 0, MPI_COMM_WORLD);
  if (world_rank() != 0) return;
  std::sort(ids.begin(), ids.end());
  std::vector<std::uint64_t> want(n);
  for (std::size_t k = 0; k < n; ++k) want[k] = k + 1;
  checks.expect(ids == want, [&] {
    return "the ranks' ids are not 1.." + std::to_string(n) + " once each (" +
           std::to_string(ids.size()) + " ids)";
  });
}

/// The rank whose box holds x, by testing every box (independent of owner_of); -1 if none.
int box_owner(const Decomposition& d, const Vec3& x) {
  for (int r = 0; r < d.rank_count(); ++r)
    if (d.box(r).contains(x)) return r;
  return -1;
}

/// Migrates `start` (this rank's locals, whose fields are those of `all` but for rank and order)
/// and checks the result against `all`: ownership, exact fields, order, counts and totals.
/// Returns the store. Collective.
ParticleStore migrate_and_check(Exchange& ex, const Decomposition& d, const ParticleStore& all,
                                ParticleStore start, Checks& checks) {
  const int me = world_rank(), ranks = world_size();
  const Box& box = d.my_box();
  // Every rank's locals in their order, to predict where each one lands.
  int mine = static_cast<int>(start.n_local());
  std::vector<int> counts(static_cast<std::size_t>(ranks)), displs(counts.size());
  MPI_Allgather(&mine, 1, MPI_INT, counts.data(), 1, MPI_INT, MPI_COMM_WORLD);
  int total = 0;
  for (int r = 0; r < ranks; ++r) {
    displs[r] = total;
    total += counts[r];
  }
  std::vector<std::uint64_t> held(static_cast<std::size_t>(total));
  MPI_Allgatherv(start.id.data(), mine, MPI_UINT64_T, held.data(), counts.data(), displs.data(),
                 MPI_UINT64_T, MPI_COMM_WORLD);
  // Expected order: my locals that stay, in their order, then the arrivals by source rank,
  // each in its sender's order.
  std::vector<std::uint64_t> want_order;
  std::int64_t want_sent = 0;
  auto lands_here = [&](std::uint64_t id) { return box.contains(all.x[id - 1]); };
  for (int k = 0; k < counts[me]; ++k)
    if (lands_here(held[displs[me] + k])) want_order.push_back(held[displs[me] + k]);
  for (int src = 0; src < ranks; ++src) {
    for (int k = 0; k < counts[src]; ++k) {
      const std::uint64_t id = held[displs[src] + k];
      if (src != me && lands_here(id)) want_order.push_back(id);
      want_sent += box_owner(d, all.x[id - 1]) != src;
    }
  }

  const std::int64_t sent = ex.migrate(start, d);
  const ParticleStore& s = start;

  checks.expect(s.n_ghost() == 0, [] { return std::string("migration left ghosts"); });
  checks.expect(std::equal(s.id.begin(), s.id.begin() + static_cast<std::ptrdiff_t>(s.n_local()),
                           want_order.begin(), want_order.end()),
                [&] {
                  return "locals are not the particles of my box in the expected order (" +
                         std::to_string(s.n_local()) + " held, " +
                         std::to_string(want_order.size()) + " expected)";
                });
  for (std::size_t i = 0; i < s.n_local(); ++i) {
    checks.expect(box.contains(s.x[i]),
                  [&] { return "particle " + std::to_string(s.id[i]) + " is outside my box"; });
    const std::uint64_t id = s.id[i];
    if (id < 1 || id > all.size()) {
      checks.expect(false, [&] { return "unknown id " + std::to_string(id); });
      continue;
    }
    const std::string m = local_mismatch(s, i, all, id - 1);
    checks.expect(m.empty(), [&] { return m + " did not arrive intact"; });
  }
  const std::int64_t total_sent = sum_all(sent);
  checks.expect(total_sent == want_sent, [&] {
    return "sent " + std::to_string(total_sent) + ", expected " + std::to_string(want_sent);
  });
  expect_same_totals(checks, global_totals(s), local_totals(all, 0, all.size()));
  expect_ids_partition(checks, s, all.size());
  return start;
}

/// Checks the ghosts of s (after a halo) against brute force over `all`: exactly the particles
/// outside my box within the cutoff of it on every axis, each once, carrying the right fields.
void check_ghosts(const Decomposition& d, const ParticleStore& all, const ParticleStore& s,
                  Checks& checks) {
  const Box& box = d.my_box();
  const std::size_t n_local = s.n_local();
  // Within the cutoff: [lo - c, hi + c) on every axis, the edges computed from the shared
  // planes as the exchange computes them.
  std::vector<std::uint64_t> want;
  for (std::size_t j = 0; j < all.size(); ++j) {
    const Vec3& x = all.x[j];
    if (box.contains(x)) continue;
    bool near = true;
    for (int a = 0; a < 3; ++a)
      near = near && x[a] >= box.lo[a] - kCutoff && x[a] < box.hi[a] + kCutoff;
    if (near) want.push_back(all.id[j]);
  }
  std::vector<std::uint64_t> got(s.id.begin() + static_cast<std::ptrdiff_t>(n_local), s.id.end());
  std::sort(got.begin(), got.end());
  checks.expect(got == want, [&] {
    std::vector<std::uint64_t> missing, extra;
    std::set_difference(want.begin(), want.end(), got.begin(), got.end(),
                        std::back_inserter(missing));
    std::set_difference(got.begin(), got.end(), want.begin(), want.end(),
                        std::back_inserter(extra));
    return std::to_string(got.size()) + " ghosts, " + std::to_string(want.size()) + " expected; " +
           std::to_string(missing.size()) + " missing (first " +
           (missing.empty() ? "-" : std::to_string(missing[0])) + "), " +
           std::to_string(extra.size()) + " extra or duplicated (first " +
           (extra.empty() ? "-" : std::to_string(extra[0])) + ")";
  });
  for (std::size_t i = n_local; i < s.size(); ++i) {
    const std::uint64_t id = s.id[i];
    if (id < 1 || id > all.size()) {
      checks.expect(false, [&] { return "unknown ghost id " + std::to_string(id); });
      continue;
    }
    const std::string m = ghost_mismatch(s, i, all, id - 1);
    checks.expect(m.empty(), [&] { return m; });
  }
}

/// Runs the halo on migrated locals (its buffers in `idle` if they fit) and checks the ghosts
/// and the contact candidates against brute force over `all`. Collective.
void halo_and_check(Exchange& ex, const Decomposition& d, const ParticleStore& all,
                    ParticleStore& s, Checks& checks, std::span<std::byte> idle = {}) {
  const Box& box = d.my_box();
  const std::size_t n_local = s.n_local();
  const std::vector<std::uint64_t> local_ids(s.id.begin(), s.id.begin() + n_local);
  ex.build_ghosts(s, d, kCutoff, idle);
  checks.expect(
      s.n_local() == n_local && std::equal(local_ids.begin(), local_ids.end(), s.id.begin()),
      [] { return std::string("the halo changed the locals"); });
  check_ghosts(d, all, s, checks);
  // Contact candidates: pairs closer than the cutoff (which exceeds any r_i + r_j) with at least
  // one local, from a grid over locals + ghosts, against the serial grid over everything.
  auto key = [](std::uint64_t p, std::uint64_t q) {
    return p < q ? std::pair(p, q) : std::pair(q, p);
  };
  const double c2 = kCutoff * kCutoff;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> serial, rank_pairs;
  CellGrid whole(kLo, kHi, kCutoff);
  whole.bin(all.x);
  whole.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    if ((all.x[a] - all.x[b]).squaredNorm() >= c2) return;
    if (box.contains(all.x[a]) || box.contains(all.x[b]))
      serial.push_back(key(all.id[a], all.id[b]));
  });
  CellGrid mine(box.lo - Vec3::Constant(kCutoff), box.hi + Vec3::Constant(kCutoff), kCutoff);
  mine.bin(s.x);
  mine.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    if ((s.x[a] - s.x[b]).squaredNorm() >= c2) return;
    if (a < n_local || b < n_local) rank_pairs.push_back(key(s.id[a], s.id[b]));
  });
  std::sort(serial.begin(), serial.end());
  std::sort(rank_pairs.begin(), rank_pairs.end());
  checks.expect(rank_pairs == serial, [&] {
    return std::to_string(rank_pairs.size()) + " pairs within the cutoff involving a local, " +
           std::to_string(serial.size()) + " in the serial list";
  });
  checks.expect(!serial.empty() || n_local == 0,
                [] { return std::string("no pairs at all: the test would prove nothing"); });
}

std::string context(const char* what, const std::array<int, 3>& grid, bool uneven) {
  return std::string(what) + ", grid " + text(grid) + (uneven ? ", uneven planes" : "") +
         ", ranks " + std::to_string(world_size());
}

TEST(Exchange, MigrationDeliversEveryParticleIntactToItsOwner) {
  const int me = world_rank(), ranks = world_size();
  for (const auto& grid : grids(ranks)) {
    for (const bool uneven : {false, true}) {
      const Decomposition d = make_decomposition(grid, uneven);
      const ParticleStore all = make_set(d, 11);
      // Start on ranks chosen regardless of position: particles travel any distance.
      ParticleStore start =
          subset(all, [&](std::size_t j) { return static_cast<int>(all.id[j] % ranks) == me; });
      Exchange ex(MPI_COMM_WORLD);
      Checks checks;
      migrate_and_check(ex, d, all, std::move(start), checks);
      checks.finish(context("migration", grid, uneven));
    }
  }
}

/// Moves particles [0, n) of s along their velocities, up to 0.3 of an even box width per axis
/// per call, reflected at the domain's walls. Deterministic, so that each rank's locals and its
/// serial copy of the whole set move identically.
void drift(ParticleStore& s, std::size_t n, const std::array<int, 3>& grid) {
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      const double step = 0.3 * (kHi[a] - kLo[a]) / grid[a];
      double c = s.x[i][a] + s.v[i][a] * step;
      if (c < kLo[a]) {
        c = 2 * kLo[a] - c;
        s.v[i][a] = -s.v[i][a];
      } else if (c >= kHi[a]) {
        c = std::min(2 * kHi[a] - c, std::nextafter(kHi[a], kLo[a]));
        s.v[i][a] = -s.v[i][a];
      }
      s.x[i][a] = c;
    }
  }
}

TEST(Exchange, RepeatedMigrationsThroughPlanesConserveParticles) {
  const int me = world_rank(), ranks = world_size();
  for (const auto& grid : grids(ranks)) {
    Decomposition d = make_decomposition(grid, false);
    ParticleStore all = make_set(d, 23);  // the serial copy, moved alongside
    ParticleStore s =
        subset(all, [&](std::size_t j) { return static_cast<int>(all.id[j] % ranks) == me; });
    Exchange ex(MPI_COMM_WORLD);
    Checks checks;
    std::mt19937_64 plane_rng(5);  // same on every rank: the planes are shared
    for (int round = 0; round < 20; ++round) {
      drift(s, s.n_local(), grid);
      drift(all, all.size(), grid);
      // Every fifth round the planes move too (as rebalancing does), by up to 0.3 widths.
      if (round % 5 == 4) {
        std::uniform_real_distribution<double> shift(-0.3, 0.3);
        for (int a = 0; a < 3; ++a) {
          if (grid[a] == 1) continue;
          std::vector<double> p(d.planes(a).begin(), d.planes(a).end());
          for (int k = 1; k < grid[a]; ++k)
            p[k] = kLo[a] + (kHi[a] - kLo[a]) * (k + shift(plane_rng)) / grid[a];
          d.set_planes(a, p);
        }
      }
      // A step's traffic: migrate, then ghosts, which are dropped before the next step.
      s = migrate_and_check(ex, d, all, std::move(s), checks);
      // The build's buffers: its own block, or in storage lent too small, or large enough.
      std::vector<std::byte> lent(round % 3 == 0   ? 0
                                  : round % 3 == 1 ? 64
                                                   : 1 << 20,
                                  std::byte{0xab});
      halo_and_check(ex, d, all, s, checks, lent);
      s.clear_ghosts();
      checks.finish(context("drift", grid, false) + ", round " + std::to_string(round));
    }
  }
}

TEST(Exchange, HaloHoldsExactlyTheParticlesNearMyBox) {
  const int me = world_rank(), ranks = world_size();
  for (const auto& grid : grids(ranks)) {
    for (const bool uneven : {false, true}) {
      const Decomposition d = make_decomposition(grid, uneven);
      const ParticleStore all = make_set(d, 37);
      ParticleStore start =
          subset(all, [&](std::size_t j) { return static_cast<int>(all.id[j] % ranks) == me; });
      Exchange ex(MPI_COMM_WORLD);
      Checks checks;
      ParticleStore s = migrate_and_check(ex, d, all, std::move(start), checks);
      halo_and_check(ex, d, all, s, checks);
      // Neither exchange accepts ghosts (throws before any message, on every rank alike).
      if (s.n_ghost() != 0) {
        int threw = 0;
        try {
          ex.build_ghosts(s, d, kCutoff);
        } catch (const std::logic_error&) {
          ++threw;
        }
        try {
          ex.migrate(s, d);
        } catch (const std::logic_error&) {
          ++threw;
        }
        checks.expect(threw == 2, [] { return std::string("exchange with ghosts did not throw"); });
      }
      // Again with the buffers reused: the same ghosts in the same order.
      const std::vector<std::uint64_t> first(s.id.begin(), s.id.end());
      s.clear_ghosts();
      ex.build_ghosts(s, d, kCutoff);
      checks.expect(s.id == first, [] { return std::string("a second halo differs"); });
      check_ghosts(d, all, s, checks);
      s.clear_ghosts();
      checks.finish(context("halo", grid, uneven));
    }
  }
}

// Between builds the owners move their particles a little; the update must bring every ghost
// the owner's new x, v, w (edge and corner ghosts forwarded through earlier axes included) and
// leave everything else of it as built; also when done in two halves with work on the locals
// between them (the overlap of the time step), on grids of one, two and three axes.
TEST(Exchange, GhostUpdateRefreshesEverySlotFromItsOwner) {
  const int me = world_rank(), ranks = world_size();
  for (const auto& grid : grids(ranks))
    for (const bool in_halves : {false, true}) {
      const Decomposition d = make_decomposition(grid, true);
      ParticleStore all = make_set(d, 53);
      ParticleStore start =
          subset(all, [&](std::size_t j) { return static_cast<int>(all.id[j] % ranks) == me; });
      Exchange ex(MPI_COMM_WORLD);
      Checks checks;
      ParticleStore s = migrate_and_check(ex, d, all, std::move(start), checks);
      ex.build_ghosts(s, d, kCutoff);
      const std::vector<std::uint64_t> ids(s.id.begin(), s.id.end());
      // The same deterministic move on every rank, applied to the reference and to my locals.
      const auto moved = [](std::uint64_t id, const Vec3& v) -> Vec3 {
        const double t = static_cast<double>(id);
        return Vec3(v.x() + 1e-5 * std::sin(t), v.y() + 1e-5 * std::cos(t), v.z() + 0.5e-5);
      };
      for (std::size_t j = 0; j < all.size(); ++j) {
        all.x[j] = moved(all.id[j], all.x[j]);
        all.v[j] = 2.0 * all.v[j];
        all.w[j] = -all.w[j];
      }
      for (std::size_t i = 0; i < s.n_local(); ++i) {
        s.x[i] = moved(s.id[i], s.x[i]);
        s.v[i] = 2.0 * s.v[i];
        s.w[i] = -s.w[i];
      }
      if (in_halves) {
        ex.start_ghost_update(s);
        for (std::size_t i = 0; i < s.n_local(); ++i) s.force_sums()[i] = s.x[i];  // work meanwhile
        ex.finish_ghost_update(s);
      } else {
        ex.update_ghosts(s);
      }
      checks.expect(std::equal(ids.begin(), ids.end(), s.id.begin(), s.id.end()), [] {
        return std::string("the update changed which particles the slots hold");
      });
      for (std::size_t i = s.n_local(); i < s.size(); ++i) {
        const std::size_t j = s.id[i] - 1;
        const bool same = s.x[i] == all.x[j] && s.v[i] == all.v[j] && s.w[i] == all.w[j] &&
                          s.radius[i] == all.radius[j];
        checks.expect(same, [&] { return "ghost " + std::to_string(s.id[i]) + " not refreshed"; });
      }
      checks.expect(s.n_ghost() > 0 || ranks == 1,
                    [] { return std::string("no ghosts: the test would prove nothing"); });
      checks.finish(context(in_halves ? "ghost update in halves" : "ghost update", grid, true));
    }
}

TEST(Exchange, HaloRefusesBoxesNarrowerThanTheCutoff) {
  // Every rank sees the same planes, so all throw alike and none waits for a message.
  const int ranks = world_size();
  const Decomposition d = make_decomposition({1, 1, ranks}, false);
  ParticleStore s;
  Exchange ex(MPI_COMM_WORLD);
  const double box_height = (kHi[2] - kLo[2]) / ranks;
  if (ranks > 1) {
    EXPECT_THROW(ex.build_ghosts(s, d, 1.01 * box_height), std::logic_error);
  }
  EXPECT_NO_THROW(ex.build_ghosts(s, d, box_height));
  EXPECT_EQ(s.n_ghost(), 0u);
}

TEST(Exchange, RanksWithoutParticlesTakePart) {
  const int me = world_rank(), ranks = world_size();
  for (const auto& grid : grids(ranks)) {
    const Decomposition d = make_decomposition(grid, false);
    // Everything in the lower 40 % of the domain, all of it starting on rank 0.
    const ParticleStore all = make_set(d, 41, 0.4 * kHi[2], 1200);
    ParticleStore start = subset(all, [&](std::size_t) { return me == 0; });
    Exchange ex(MPI_COMM_WORLD);
    Checks checks;
    ParticleStore s = migrate_and_check(ex, d, all, std::move(start), checks);
    if (grid[2] >= 3 && d.coords(me)[2] == grid[2] - 1)
      checks.expect(s.n_local() == 0, [] { return std::string("top slab holds particles"); });
    halo_and_check(ex, d, all, s, checks);
    checks.finish(context("empty ranks", grid, false));
  }
}

// The store's growth and removal that the exchange relies on, on each rank alone: removal keeps
// order and histories, and particles appended into reused storage start empty.
TEST(ParticleStore, RemovalKeepsOrderAndReusedSlotsStartEmpty) {
  ParticleStore s;
  const Vec3 spring(1e-5, 2e-5, 3e-5);
  for (std::uint64_t id = 1; id <= 10; ++id) {
    ParticleSpec spec;
    spec.id = id;
    spec.radius_m = 1e-3;
    spec.density_kg_m3 = 2500;
    spec.position = Vec3(0.001 * id, 0, 0);
    s.add_local(spec);
    const std::vector<PartnerKey> partners(id % 4 + 1, particle_key(100 + id));
    const std::vector<Vec3> springs(partners.size(), spring * double(id));
    s.history.set(s.size() - 1, partners, springs);
  }
  const std::size_t g = s.append_ghosts(4);
  EXPECT_EQ(g, 10u);
  for (std::size_t i = g; i < s.size(); ++i) {
    s.id[i] = 50 + i;
    const std::vector<PartnerKey> partner = {7};
    const std::vector<Vec3> ghost_spring = {spring};
    s.history.set(i, partner, ghost_spring);
  }
  EXPECT_THROW(s.append_locals(1), std::logic_error);
  EXPECT_THROW(s.remove_locals(std::vector<std::uint8_t>(10, 1)), std::logic_error);
  s.clear_ghosts();
  // Storage the ghosts held is reused: nothing of theirs may show.
  ParticleSpec extra;
  extra.id = 11;
  extra.density_kg_m3 = 2500;
  s.add_local(extra);
  EXPECT_EQ(s.history.count(10), 0);
  const std::vector<std::uint8_t> keep = {0, 1, 1, 0, 0, 1, 1, 1, 0, 1, 1};
  s.remove_locals(keep);
  const std::vector<std::uint64_t> kept = {2, 3, 6, 7, 8, 10, 11};
  ASSERT_EQ(s.n_local(), kept.size());
  EXPECT_EQ(s.size(), kept.size());
  for (std::size_t i = 0; i < kept.size(); ++i) {
    const std::uint64_t id = kept[i];
    EXPECT_EQ(s.id[i], id);
    if (id > 10) continue;
    EXPECT_EQ(s.x[i], Vec3(0.001 * id, 0, 0));
    ASSERT_EQ(s.history.count(i), static_cast<int>(id % 4 + 1)) << id;
    EXPECT_EQ(s.history.partners(i)[0], 100 + id);
    EXPECT_EQ(s.history.springs(i)[0], spring * double(id));
  }
  const std::size_t first = s.append_locals(3);
  EXPECT_EQ(first, kept.size());
  EXPECT_EQ(s.n_local(), kept.size() + 3);
  for (std::size_t i = first; i < s.size(); ++i) {
    EXPECT_EQ(s.id[i], 0u);
    EXPECT_EQ(s.x[i], Vec3::Zero());
    EXPECT_EQ(s.history.count(i), 0);
  }
  s.remove_locals(std::vector<std::uint8_t>(s.n_local(), 0));
  EXPECT_EQ(s.size(), 0u);
  EXPECT_EQ(s.append_ghosts(2), 0u);
  EXPECT_EQ(s.n_local(), 0u);
  EXPECT_EQ(s.history.count(1), 0);
}

}  // namespace
}  // namespace grainflow
