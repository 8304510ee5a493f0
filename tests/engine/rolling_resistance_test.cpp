// The epsd2 rolling law (engine/rolling_resistance.hpp) against its equations step by step, and
// the second spring per contact it needs: ContactHistory and NeighborList of width 2 keep both
// springs of every entry together through set, pack/unpack, permute, remove, compaction, a list
// build and store_history; width 1 stores no rolling spring at all.
#include "engine/rolling_resistance.hpp"

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <vector>

#include "engine/cell_grid.hpp"
#include "engine/contact_history.hpp"
#include "engine/neighbor_list.hpp"
#include "engine/wall_index.hpp"

namespace grainflow {
namespace {

const Vec3 kNormal(0, 0, 1);

TEST(Epsd2, ElasticSpringGrowsByKtRSquaredTimesTheTangentialRotation) {
  Vec3 spring = Vec3::Zero();
  const double k_t = 2.0e3, r = 4e-3, dt = 1e-5, f_n = 10, mu_r = 0.2;
  const Vec3 w(3.0, -1.0, 50.0);  // the normal part (twisting) is not resisted
  const Vec3 torque = epsd2_rolling_torque(kNormal, w, k_t, f_n, r, mu_r, spring, dt);
  const Vec3 expected = k_t * r * r * dt * Vec3(3.0, -1.0, 0.0);
  EXPECT_NEAR((spring - expected).norm(), 0, 1e-15 * expected.norm());
  EXPECT_EQ(torque, -spring);
  // A second step adds the same increment: the spring is incremental, the stiffness today's.
  epsd2_rolling_torque(kNormal, w, 2 * k_t, f_n, r, mu_r, spring, dt);
  EXPECT_NEAR((spring - 3 * expected).norm(), 0, 1e-15 * expected.norm());
}

TEST(Epsd2, TorqueIsCappedAtMuRTimesRTimesTheCompressiveNormalForce) {
  Vec3 spring = Vec3::Zero();
  const double k_t = 2.0e3, r = 4e-3, dt = 1e-3, f_n = 0.5, mu_r = 0.1;
  const Vec3 w(0.0, 400.0, 0.0);
  const Vec3 torque = epsd2_rolling_torque(kNormal, w, k_t, f_n, r, mu_r, spring, dt);
  EXPECT_NEAR(spring.norm(), mu_r * r * f_n, 1e-15);
  EXPECT_NEAR(spring.normalized().dot(Vec3(0, 1, 0)), 1.0, 1e-15);
  EXPECT_EQ(torque, -spring);
  // A pulling normal force (the dashpot's tail) leaves no rolling resistance.
  epsd2_rolling_torque(kNormal, w, k_t, -0.1, r, mu_r, spring, dt);
  EXPECT_EQ(spring, Vec3::Zero());
}

TEST(Epsd2, StoredTorqueTurnsIntoTheNewTangentPlaneAtItsLength) {
  Vec3 spring(2e-4, 0, 0);
  const Vec3 tilted = Vec3(0.1, 0, 1).normalized();
  epsd2_rolling_torque(tilted, Vec3::Zero(), 1e3, 100, 1e-3, 1.0, spring, 1e-5);
  EXPECT_NEAR(spring.dot(tilted), 0, 1e-18);
  EXPECT_NEAR(spring.norm(), 2e-4, 1e-18);
}

std::vector<Vec3> two_springs(double k) {
  return {Vec3(k, 2 * k, 3 * k), Vec3(-k, 0.5 * k, 7 * k)};
}

TEST(ContactHistoryWidth, TwoSpringsPerEntryTravelTogether) {
  ContactHistory h;
  h.set_width(2);
  h.resize(3);
  const std::vector<PartnerKey> keys = {5, 9, wall_key(2)};
  std::vector<Vec3> springs;
  for (int k = 0; k < 3; ++k)
    for (const Vec3& s : two_springs(k + 1)) springs.push_back(s);
  h.set(1, keys, springs);
  ASSERT_EQ(h.count(1), 3);
  ASSERT_EQ(h.springs(1).size(), 6u);
  EXPECT_EQ(*(h.find(1, 9) + 1), two_springs(2)[1]);
  // Ghost packing drops the wall entry with both of its springs.
  std::vector<std::byte> buffer(h.packed_size(1, true));
  EXPECT_EQ(buffer.size(), 1 + 2 * (sizeof(PartnerKey) + 2 * 24u));
  EXPECT_EQ(h.pack(1, buffer.data(), true), buffer.size());
  EXPECT_EQ(h.unpack(0, buffer.data()), buffer.size());
  ASSERT_EQ(h.count(0), 2);
  for (std::size_t k = 0; k < 4; ++k) EXPECT_EQ(h.springs(0)[k], springs[k]);
  // Permuting and removing particles keeps each run intact.
  h.permute(std::vector<std::size_t>{2, 1, 0});
  const std::vector<std::uint8_t> keep = {0, 1, 1};
  h.remove(keep);
  ASSERT_EQ(h.size(), 2u);
  EXPECT_EQ(h.count(0), 3);
  EXPECT_EQ(h.count(1), 2);
  EXPECT_EQ(h.springs(0)[5], springs[5]);
  EXPECT_EQ(h.springs(1)[3], springs[3]);
  EXPECT_THROW(h.set_width(1), std::logic_error);
}

TEST(ContactHistoryWidth, WidthOneKeepsTwentyFourBytesLessPerEntry) {
  ContactHistory one, two;
  two.set_width(2);
  one.resize(1);
  two.resize(1);
  one.set(0, std::vector<PartnerKey>{1, 2}, std::vector<Vec3>(2, Vec3::Ones()));
  two.set(0, std::vector<PartnerKey>{1, 2}, std::vector<Vec3>(4, Vec3::Ones()));
  EXPECT_EQ(two.packed_size(0, false) - one.packed_size(0, false), 2 * 24u);
  EXPECT_THROW(one.set(0, std::vector<PartnerKey>{1}, std::vector<Vec3>(2, Vec3::Ones())),
               std::logic_error);
}

TEST(NeighborListWidth, RollingSpringsGoIntoSlotsAndBack) {
  ParticleStore s;
  s.history.set_width(2);
  for (int k = 0; k < 3; ++k) {
    ParticleSpec p;
    p.id = 10 + static_cast<std::uint64_t>(k);
    p.radius_m = 1e-3;
    p.density_kg_m3 = 2500;
    p.position = Vec3(5e-3 + 1.9e-3 * k, 5e-3, 5e-3);
    s.add_local(p);
  }
  // Particle 0 owns its contact with 1, particle 1 its contact with 2.
  s.history.set(0, std::vector<PartnerKey>{11}, two_springs(1));
  s.history.set(1, std::vector<PartnerKey>{12}, two_springs(2));
  std::vector<PolygonWall> walls;
  CellGrid grid(Vec3::Zero(), Vec3::Constant(0.02), 2.5e-3);
  WallIndex index(grid, walls, 1.5e-3);
  NeighborList list(0.4e-3, 2);
  list.build(s, grid, index, walls, 0.0);
  int found = 0;
  for (const NeighborPair& pair : list.pairs()) {
    if (pair.slot == kNoSpring) continue;
    const double k = pair.i == 0 ? 1 : 2;
    EXPECT_EQ(list.spring(pair.slot), two_springs(k)[0]);
    EXPECT_EQ(list.rolling_spring(pair.slot), two_springs(k)[1]);
    list.rolling_spring(pair.slot) *= 2;
    ++found;
  }
  EXPECT_EQ(found, 2);
  list.store_history(s);
  EXPECT_EQ(s.history.springs(0)[1], 2 * two_springs(1)[1]);
  EXPECT_EQ(s.history.springs(1)[0], two_springs(2)[0]);
  // A list of another width refuses the store.
  NeighborList narrow(0.4e-3, 1);
  EXPECT_THROW(narrow.build(s, grid, index, walls, 0.0), std::logic_error);
}

// Partner keys are 32 bits in memory and 64 in checkpoints (walls tagged with bit 63 there, as
// versions 1-4 held them): the two forms map onto each other, and a stored key out of the
// 32-bit range is refused, not cut short.
TEST(ContactHistoryKeys, StoredKeysRoundTripAndOutOfRangeOnesAreRefused) {
  for (const PartnerKey key :
       {PartnerKey{0}, PartnerKey{7}, particle_key(kMaxKeyedId), wall_key(0), wall_key(41)}) {
    PartnerKey back = 1;
    ASSERT_TRUE(key_of_stored(stored_key(key), back));
    EXPECT_EQ(back, key);
  }
  EXPECT_EQ(stored_key(wall_key(3)), (std::uint64_t{1} << 63) | 3);
  EXPECT_EQ(stored_key(particle_key(12345)), 12345u);
  PartnerKey key = 0;
  EXPECT_FALSE(key_of_stored(kMaxKeyedId + 1, key));
  EXPECT_FALSE(key_of_stored((std::uint64_t{1} << 63) | (std::uint64_t{1} << 40), key));
  // An id past the keys' range is refused where it enters a store, not at each lookup.
  ParticleStore store;
  ParticleSpec spec;
  spec.id = kMaxKeyedId + 1;
  spec.radius_m = 1e-3;
  spec.density_kg_m3 = 2500;
  EXPECT_THROW(store.add_local(spec), std::logic_error);
  spec.id = kMaxKeyedId;
  store.add_local(spec);
  EXPECT_EQ(store.n_local(), 1u);
}

}  // namespace
}  // namespace grainflow
