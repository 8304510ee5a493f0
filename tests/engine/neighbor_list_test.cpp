// The Verlet list against brute force: every pair within r_i + r_j + skin with at least one
// local is listed once, in canonical orientation; while the list is not outdated (moves of less
// than half the skin from a common shift, and within each particle's wall margin) every
// touching pair and wall is still listed, and each pair evaluated (its gap tier active);
// springs survive a build and a store_history unchanged; wall candidates are the walls within
// r + skin/2.
#include "engine/neighbor_list.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <random>
#include <set>
#include <utility>
#include <vector>

#include "engine/contact_history.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

constexpr double kSkin = 0.5e-3;
const Vec3 kLo = Vec3::Constant(0.0), kHi = Vec3::Constant(0.03);

// A random packing (overlaps allowed) with shuffled ids; the last `ghosts` are ghosts.
ParticleStore random_store(std::size_t n, std::size_t ghosts, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<std::uint64_t> ids(n);
  for (std::size_t k = 0; k < n; ++k) ids[k] = 1 + 3 * k;
  std::shuffle(ids.begin(), ids.end(), rng);
  ParticleStore s;
  for (std::size_t k = 0; k < n - ghosts; ++k) {
    ParticleSpec spec;
    spec.id = ids[k];
    spec.radius_m = 0.975e-3 + 0.2e-3 * u(rng);
    spec.density_kg_m3 = 2500;
    spec.position = Vec3(u(rng), u(rng), u(rng)) * 0.03;
    s.add_local(spec);
  }
  const std::size_t g = s.append_ghosts(ghosts);
  for (std::size_t k = 0; k < ghosts; ++k) {
    s.id[g + k] = ids[n - ghosts + k];
    s.radius[g + k] = 1.0e-3;
    s.x[g + k] = Vec3(u(rng), u(rng), u(rng)) * 0.03;
  }
  return s;
}

std::set<std::pair<std::uint64_t, std::uint64_t>> brute_force(const ParticleStore& s,
                                                              double skin_m) {
  std::set<std::pair<std::uint64_t, std::uint64_t>> pairs;
  for (std::size_t a = 0; a < s.size(); ++a)
    for (std::size_t b = a + 1; b < s.size(); ++b) {
      if (a >= s.n_local() && b >= s.n_local()) continue;
      const double reach = s.radius[a] + s.radius[b] + skin_m;
      if ((s.x[a] - s.x[b]).squaredNorm() < reach * reach)
        pairs.insert({std::min(s.id[a], s.id[b]), std::max(s.id[a], s.id[b])});
    }
  return pairs;
}

struct Fixture {
  ParticleStore s = random_store(1500, 300, 7);
  std::vector<PolygonWall> walls;
  CellGrid grid{kLo, kHi, 2.001 * 1.175e-3 + kSkin};
  WallIndex index{grid, walls, 1.175e-3 + 0.5 * kSkin};
  NeighborList list{kSkin};
};

TEST(NeighborList, HoldsExactlyThePairsWithinReachOnceInCanonicalOrientation) {
  Fixture f;
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  std::set<std::pair<std::uint64_t, std::uint64_t>> listed;
  for (const NeighborPair& p : f.list.pairs()) {
    EXPECT_LT(f.s.id[p.i], f.s.id[p.j]) << "orientation";
    EXPECT_TRUE(p.i < f.s.n_local() || p.j < f.s.n_local()) << "a pair of two ghosts";
    EXPECT_TRUE(listed.insert({f.s.id[p.i], f.s.id[p.j]}).second) << "listed twice";
  }
  const auto expected = brute_force(f.s, kSkin);
  EXPECT_EQ(listed, expected);
  EXPECT_GT(expected.size(), 1000u) << "too sparse to prove anything";
}

// A build is made into the room the last one left (a sixteenth to spare): one with far more
// pairs, after the particles crowded together, must still list every pair.
TEST(NeighborList, ABuildWithFarMorePairsThanTheLastListsThemAll) {
  Fixture f;
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  const std::size_t before = f.list.pairs().size();
  f.list.hand_history_back(f.s);
  const Vec3 centre = 0.5 * (kLo + kHi);
  for (std::size_t i = 0; i < f.s.size(); ++i) f.s.x[i] = centre + 0.8 * (f.s.x[i] - centre);
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  std::set<std::pair<std::uint64_t, std::uint64_t>> listed;
  for (const NeighborPair& p : f.list.pairs()) listed.insert({f.s.id[p.i], f.s.id[p.j]});
  EXPECT_EQ(listed.size(), f.list.pairs().size()) << "a pair listed twice";
  EXPECT_EQ(listed, brute_force(f.s, kSkin));
  EXPECT_GT(f.list.pairs().size(), before + before / 4) << "not crowded enough to prove anything";
}

// A slab the hopper discharges into lists a few more pairs at every build: its pairs' storage,
// kept between builds below a huge page, must not be made anew (and fault in afresh) at each.
TEST(NeighborList, AListGrowingALittleAtEveryBuildKeepsItsStorage) {
  Fixture f;
  const Vec3 centre = 0.5 * (kLo + kHi);
  std::vector<std::size_t> pairs, storage_bytes;
  for (int build = 0; build < 6; ++build) {
    f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
    pairs.push_back(f.list.pairs().size());
    f.list.hand_history_back(f.s);
    storage_bytes.push_back(f.list.idle_storage().size());
    for (std::size_t i = 0; i < f.s.size(); ++i) f.s.x[i] = centre + 0.995 * (f.s.x[i] - centre);
  }
  for (int build = 1; build < 6; ++build) EXPECT_GT(pairs[build], pairs[build - 1]);
  EXPECT_GT(pairs[5], pairs[2] + pairs[2] / 50) << "grew too little to prove anything";
  ASSERT_GT(storage_bytes[2], 0u) << "the pairs' storage was not kept";
  // The second build may still grow it (the first is made to the exact count).
  for (int build = 3; build < 6; ++build)
    EXPECT_EQ(storage_bytes[build], storage_bytes[2]) << "made anew at build " << build;
}

// A pair of two ghosts is their owners' to evaluate: listed, it would be counted twice. A
// local's pairs with ghosts are listed like its pairs with locals.
TEST(NeighborList, ListsNoPairOfTwoGhosts) {
  Fixture f;
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  const std::size_t n_local = f.s.n_local();
  std::size_t two_locals = 0, with_a_ghost = 0;
  for (const NeighborPair& p : f.list.pairs()) {
    EXPECT_TRUE(p.i < n_local || p.j < n_local) << "two ghosts listed";
    ++(p.i < n_local && p.j < n_local ? two_locals : with_a_ghost);
  }
  EXPECT_GT(two_locals, 100u);
  EXPECT_GT(with_a_ghost, 100u) << "no pairs with ghosts: the test proves nothing";
}

TEST(NeighborList, KeepsEveryTouchingPairWhileMovesStayBelowHalfTheSkin) {
  Fixture f;
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  const Vec3 x0 = f.s.x[0];
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  for (std::size_t i = 0; i < f.s.size(); ++i) {
    const Vec3 dir = Vec3(n(rng), n(rng), n(rng)).normalized();
    f.s.x[i] += 0.4999 * kSkin * dir;  // ghosts too: their owners move them alike
  }
  EXPECT_FALSE(f.list.outdated(f.list.displacements(f.s), 0.0));
  f.list.activate_tiers_if_due(f.list.displacements(f.s), 0.0);
  std::set<std::pair<std::uint64_t, std::uint64_t>> listed;
  for (const NeighborPair& p : f.list.active_pairs()) listed.insert({f.s.id[p.i], f.s.id[p.j]});
  const auto touching = brute_force(f.s, 0.0);
  EXPECT_GT(touching.size(), 100u);
  for (const auto& pair : touching) EXPECT_TRUE(listed.contains(pair));
  // One particle moved past half the skin is seen.
  f.s.x[0] = x0 + Vec3(0.6 * kSkin, 0, 0);
  EXPECT_TRUE(f.list.outdated(f.list.displacements(f.s), 0.0));
}

// A floor at height z and a wall at x = x_side, across the fixture's box.
std::vector<PolygonWall> floor_and_side(double z, double x_side) {
  return {PolygonWall("floor", {Vec3(-1, -1, z), Vec3(1, -1, z), Vec3(1, 1, z), Vec3(-1, 1, z)},
                      std::nullopt),
          PolygonWall(
              "side",
              {Vec3(x_side, -1, -1), Vec3(x_side, 1, -1), Vec3(x_side, 1, 1), Vec3(x_side, -1, 1)},
              std::nullopt)};
}

// One step of a run on one rank (its displacements are all ranks'): the shift as the last step
// left it, then whether the list is outdated, and if not the gap tiers that might now touch.
bool outdated_after_follow(NeighborList& list, const ParticleStore& s) {
  list.follow(list.displacements(s));
  const Displacements moved = list.displacements(s);
  if (list.outdated(moved, 0.0)) return true;
  list.activate_tiers_if_due(moved, 0.0);
  return false;
}

TEST(NeighborList, ACommonDriftOutdatesTheListOnlyPastTheWallMargin) {
  // Walls 2 mm outside the box, farther than the index reaches: every margin is the index's.
  Fixture f;
  f.walls = floor_and_side(-2e-3, -2e-3);
  const WallIndex index(f.grid, f.walls, NeighborList::wall_index_reach_m(1.175e-3, kSkin));
  f.list.build(f.s, f.grid, index, f.walls, 0.0);
  // Every particle, ghosts too, drifts by the same 1.4 skins in small steps: no two come
  // closer, and none reaches its margin (at least a skin and a half).
  const Vec3 step = Vec3(1, -1, 1).normalized() * (0.1 * kSkin);
  for (int k = 0; k < 14; ++k) {
    for (Vec3& x : f.s.x) x += step;
    EXPECT_FALSE(outdated_after_follow(f.list, f.s)) << "step " << k;
  }
  // The largest sphere's margin is 1.5 skins: past it the list is outdated.
  for (int k = 0; k < 2; ++k)
    for (Vec3& x : f.s.x) x += step;
  EXPECT_TRUE(outdated_after_follow(f.list, f.s));
}

// Whether every touching pair is listed and evaluated (active) and every touching wall is a
// candidate.
void expect_every_contact_listed(const ParticleStore& s, NeighborList& list,
                                 const std::vector<PolygonWall>& walls) {
  std::set<std::pair<std::uint64_t, std::uint64_t>> listed;
  for (const NeighborPair& p : list.active_pairs()) listed.insert({s.id[p.i], s.id[p.j]});
  for (const auto& pair : brute_force(s, 0.0)) EXPECT_TRUE(listed.contains(pair));
  for (std::size_t i = 0; i < s.n_local(); ++i)
    for (std::uint32_t k = 0; k < walls.size(); ++k) {
      if (walls[k].distance(s.x[i]) >= s.radius[i]) continue;
      const auto c = list.walls_of(i);
      EXPECT_TRUE(
          std::any_of(c.begin(), c.end(), [&](const WallCandidate& w) { return w.wall == k; }))
          << "particle " << s.id[i] << " touches wall " << k << " unlisted";
    }
}

TEST(NeighborList, ListsEveryContactWhileNotOutdated) {
  // Random moves against brute force: a common drift and each particle's own move of 0.3 to
  // 0.75 skins. In even trials the walls cut through the particles and the drift is
  // up to half a skin; in odd ones they stand outside the index's reach and the drift is up to
  // a skin and a half. Whenever the list says it is not outdated, no contact is missed.
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  int valid = 0, valid_near_walls = 0, valid_beyond_half_skin = 0, outdated = 0;
  for (int trial = 0; trial < 60; ++trial) {
    const bool near_walls = trial % 2 == 0;
    const std::vector<PolygonWall> walls =
        near_walls ? floor_and_side(0.01, 0.02) : floor_and_side(-2e-3, -2e-3);
    ParticleStore s = random_store(1500, 300, 100 + static_cast<std::uint64_t>(trial));
    CellGrid grid(kLo, kHi, 2.001 * 1.175e-3 + kSkin);
    const WallIndex index(grid, walls, NeighborList::wall_index_reach_m(1.175e-3, kSkin));
    NeighborList list(kSkin);
    list.build(s, grid, index, walls, 0.0);
    const Vec3 drift = Vec3(u(rng), u(rng), u(rng)).normalized() * (u(rng) + 1) *
                       ((near_walls ? 0.25 : 0.75) * kSkin);
    // Each particle's own move: forwards or backwards along one axis, so that pairs along it
    // close in by up to twice the move.
    const double own = (0.3 + 0.15 * (trial / 2 % 4)) * kSkin;
    const Vec3 axis = Vec3(u(rng), u(rng), u(rng)).normalized();
    for (Vec3& x : s.x) x += drift + (u(rng) < 0 ? -own : own) * axis;
    if (outdated_after_follow(list, s)) {
      ++outdated;
      continue;
    }
    ++valid;
    valid_near_walls += near_walls;
    valid_beyond_half_skin += drift.norm() > 0.5 * kSkin;
    expect_every_contact_listed(s, list, walls);
  }
  // The test proves something only if both answers occur, near walls too, and the list
  // outlives a drift past half the skin (where LAMMPS' test would rebuild).
  EXPECT_GT(outdated, 5);
  EXPECT_GT(valid_near_walls, 3);
  EXPECT_GT(valid_beyond_half_skin, 3);
  EXPECT_GT(valid, 10);
}

// At the build only the first gap tier is evaluated: exactly the pairs whose gap is under a
// tier's width. Particles that close in step by step bring the later tiers in, each before any
// of its pairs touches, and all of them before the list is outdated.
TEST(NeighborList, EvaluatesEachGapTierFromTheFirstStepItsPairsMightTouch) {
  Fixture f;
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  const double tier_m = kSkin / NeighborList::kGapTiers;
  std::set<std::pair<std::uint64_t, std::uint64_t>> active;
  for (const NeighborPair& p : f.list.active_pairs()) active.insert({f.s.id[p.i], f.s.id[p.j]});
  EXPECT_EQ(active, brute_force(f.s, tier_m));
  EXPECT_LT(f.list.active_pairs().size(), f.list.pairs().size() * 3 / 4)
      << "the tiers save nothing";
  // Locals and ghosts move towards or away from the box's centre plane x = 15 mm in small
  // steps, so that pairs across it close in at twice the speed of either sphere.
  const std::vector<Vec3> x0 = f.s.x;
  const double step_m = 0.02 * kSkin;
  std::size_t last_active = f.list.active_pairs().size();
  int grew = 0;
  for (int k = 1;; ++k) {
    for (std::size_t i = 0; i < f.s.size(); ++i)
      f.s.x[i].x() = x0[i].x() + (x0[i].x() < 0.015 ? k : -k) * step_m;
    if (outdated_after_follow(f.list, f.s)) {
      EXPECT_EQ(f.list.active_pairs().size(), f.list.pairs().size())
          << "outdated at step " << k << " before every tier was evaluated";
      break;
    }
    expect_every_contact_listed(f.s, f.list, f.walls);
    grew += f.list.active_pairs().size() > last_active;
    last_active = f.list.active_pairs().size();
  }
  EXPECT_GT(grew, NeighborList::kGapTiers / 2);
}

TEST(NeighborList, SpringsGoIntoSlotsAndBackToTheirOwnersUnchanged) {
  Fixture f;
  // Each local owns a spring with some of its listed partners of larger id, and one wall.
  const auto pairs = brute_force(f.s, kSkin);
  std::vector<std::vector<std::pair<std::uint64_t, Vec3>>> owned(f.s.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < f.s.size(); ++i)
    for (const auto& [a, b] : pairs)
      if (a == f.s.id[i] && (++k % 3 == 0)) owned[i].push_back({b, Vec3(1e-6 * k, -2e-6, 3e-7)});
  for (std::size_t i = 0; i < f.s.size(); ++i) {
    std::sort(owned[i].begin(), owned[i].end(),
              [](const auto& l, const auto& r) { return l.first < r.first; });
    std::vector<PartnerKey> keys;
    std::vector<Vec3> springs;
    for (const auto& [key, spring] : owned[i]) {
      keys.push_back(particle_key(key));
      springs.push_back(spring);
    }
    f.s.history.set(i, keys, springs);
  }
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  for (std::size_t i = 0; i < f.s.size(); ++i) EXPECT_EQ(f.s.history.count(i), 0);
  std::size_t with_spring = 0;
  for (const NeighborPair& p : f.list.pairs()) {
    if (p.slot == kNoSpring) continue;
    ++with_spring;
    const auto& mine = owned[p.i];
    const auto it = std::find_if(mine.begin(), mine.end(),
                                 [&](const auto& e) { return e.first == f.s.id[p.j]; });
    ASSERT_NE(it, mine.end());
    EXPECT_EQ(f.list.spring(p.slot), it->second);
  }
  std::size_t expected = 0;
  for (const auto& o : owned) expected += o.size();
  EXPECT_EQ(with_spring, expected);
  f.list.store_history(f.s);
  for (std::size_t i = 0; i < f.s.n_local(); ++i) {
    ASSERT_EQ(f.s.history.count(i), static_cast<int>(owned[i].size()));
    for (std::size_t e = 0; e < owned[i].size(); ++e) {
      EXPECT_EQ(f.s.history.partners(i)[e], particle_key(owned[i][e].first));
      EXPECT_EQ(f.s.history.springs(i)[e], owned[i][e].second);
    }
  }
  // Ghosts' springs belong to their owners' ranks: none is stored here.
  for (std::size_t i = f.s.n_local(); i < f.s.size(); ++i) EXPECT_EQ(f.s.history.count(i), 0);
}

// As the force loop does when a contact ends: the pair forgets its slot and gives it back. The
// next contact to begin gets that slot, zeroed, and the slots do not grow; the ended contact is
// not handed back to its owner.
TEST(NeighborList, AnEndedContactsSlotIsReusedZeroed) {
  Fixture f;
  const auto pairs = brute_force(f.s, kSkin);
  ASSERT_FALSE(pairs.empty());
  // A pair whose owner (the smaller id) is a local.
  std::size_t owner = f.s.n_local();
  std::uint64_t partner_id = 0;
  for (const auto& [a, b] : pairs) {
    for (std::size_t i = 0; i < f.s.n_local() && owner == f.s.n_local(); ++i)
      if (f.s.id[i] == a) owner = i;
    partner_id = b;
    if (owner < f.s.n_local()) break;
  }
  ASSERT_LT(owner, f.s.n_local());
  const std::vector<PartnerKey> key = {particle_key(partner_id)};
  const std::vector<Vec3> spring = {Vec3(1e-6, 2e-6, 3e-6)};
  f.s.history.set(owner, key, spring);
  f.list.build(f.s, f.grid, f.index, f.walls, 0.0);
  const auto held = std::find_if(f.list.pairs().begin(), f.list.pairs().end(),
                                 [](const NeighborPair& p) { return p.slot != kNoSpring; });
  ASSERT_NE(held, f.list.pairs().end());
  const std::int32_t slot = held->slot;
  EXPECT_EQ(f.list.spring(slot), spring[0]);
  held->slot = kNoSpring;
  f.list.release_spring(slot);
  const std::int32_t reused = f.list.new_spring();
  EXPECT_EQ(reused, slot);
  EXPECT_EQ(f.list.spring(reused), Vec3::Zero());
  EXPECT_NE(f.list.new_spring(), slot);
  f.list.store_history(f.s);
  EXPECT_EQ(f.s.history.count(owner), 0);
}

TEST(NeighborList, WallCandidatesAreTheWallsWithinRadiusAndHalfTheSkin) {
  ParticleStore s;
  const double r = 1e-3;
  // Centres at r + skin/2 -/+ a little from the floor, then far above it.
  for (const double z : {r + 0.49 * kSkin, r + 0.51 * kSkin, 0.02}) {
    ParticleSpec spec;
    spec.id = s.size() + 1;
    spec.radius_m = r;
    spec.density_kg_m3 = 2500;
    spec.position = Vec3(0.015, 0.015, z);
    s.add_local(spec);
  }
  const std::vector<PolygonWall> walls = {
      PolygonWall("floor", {Vec3(0, 0, 0), Vec3(0.03, 0, 0), Vec3(0.03, 0.03, 0), Vec3(0, 0.03, 0)},
                  std::nullopt),
      PolygonWall("gate", {Vec3(0, 0, 0), Vec3(0.03, 0, 0), Vec3(0.03, 0.03, 0), Vec3(0, 0.03, 0)},
                  0.5)};
  CellGrid grid(kLo, kHi, 2.001 * r + kSkin);
  WallIndex index(grid, walls, r + 0.5 * kSkin);
  NeighborList list(kSkin);
  list.build(s, grid, index, walls, 0.0);
  ASSERT_EQ(list.walls_of(0).size(), 2u);
  EXPECT_EQ(list.walls_of(1).size(), 0u);
  EXPECT_EQ(list.walls_of(2).size(), 0u);
  // A wall gone at the build is not a candidate: walls only ever vanish.
  list.build(s, grid, index, walls, 1.0);
  ASSERT_EQ(list.walls_of(0).size(), 1u);
  EXPECT_EQ(list.walls_of(0)[0].wall, 0u);
}

}  // namespace
}  // namespace grainflow
