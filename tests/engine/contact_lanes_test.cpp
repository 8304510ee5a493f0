// The contact law on a pack of contacts (engine/lanes): each lane gives what one contact gives,
// whichever lane it is in and whatever the other lanes hold. Reproducible mode rests on the
// second: a pair seen by two ranks lands in different lanes of different packs on each.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <limits>

#include "engine/contact_model.hpp"
#include "engine/lanes.hpp"
#include "engine/material.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

// Contacts that take the law's four paths: sticking, sliding, unloading with the dashpot
// pulling (F_n < 0, no friction), and a spring out of the tangent plane (a rotated frame); a
// pack wider than four repeats them with other overlaps and springs.
std::array<ContactKinematics, kLanes> pack_contacts(int step) {
  const double grow = 1e-7 * step;
  std::array<ContactKinematics, 4> base;
  base[0] = {Vec3::UnitZ(), 2e-5 + grow, Vec3(1e-3, 0, -0.01), 5e-4, 2e-5};
  base[1] = {Vec3(0.6, 0, 0.8), 1e-5 + grow, Vec3(2.0, -1.0, -0.1), 6e-4, 3e-5};
  base[2] = {Vec3(0, 0.8, 0.6), 1e-6, Vec3(0.3, 0, 0.9), 4e-4, 1e-5};
  base[3] = {Vec3(1, 1, 1).normalized(), 3e-5 - grow, Vec3(-0.2, 0.1, 0.05), 5.5e-4, 2.5e-5};
  std::array<ContactKinematics, kLanes> c;
  for (int s = 0; s < kLanes; ++s) {
    c[s] = base[s % 4];
    c[s].overlap_m *= 1 + 0.25 * (s / 4);
  }
  return c;
}

std::array<Vec3, kLanes> pack_springs() {
  const std::array<Vec3, 4> base{Vec3::Zero(), Vec3(1e-6, 2e-6, 0), Vec3(0, 0, 3e-7),
                                 Vec3(2e-6, -1e-6, 5e-7)};
  std::array<Vec3, kLanes> spring;
  for (int s = 0; s < kLanes; ++s) spring[s] = base[s % 4] * (1.0 / (1 + s / 4));
  return spring;
}

// Contact s in lane (a * s + b) mod kLanes, a odd: every lane once.
std::array<int, kLanes> lanes(int a, int b) {
  std::array<int, kLanes> lane_of;
  for (int s = 0; s < kLanes; ++s) lane_of[s] = ((a * s + b) % kLanes + kLanes) % kLanes;
  return lane_of;
}
const std::array<int, kLanes> kInOrder = lanes(1, 0);

KinematicsOf<Lanes, Lanes3> pack_of(const std::array<ContactKinematics, kLanes>& c,
                                    const std::array<int, kLanes>& lane_of) {
  KinematicsOf<Lanes, Lanes3> k;
  for (int s = 0; s < kLanes; ++s) {
    const int l = lane_of[s];
    k.normal.set_lane(l, c[s].normal);
    k.overlap_m[l] = c[s].overlap_m;
    k.relative_velocity.set_lane(l, c[s].relative_velocity);
    k.effective_radius_m[l] = c[s].effective_radius_m;
    k.effective_mass_kg[l] = c[s].effective_mass_kg;
  }
  return k;
}

struct LaneRun {
  std::array<Vec3, kLanes> force, spring;  // per contact (not per lane), after the last step
};

// 30 steps of the contacts in a pack, contact s in lane lane_of[s].
LaneRun run_pack(const HertzMindlin& law, const std::array<int, kLanes>& lane_of) {
  Lanes3 spring{};
  const std::array<Vec3, kLanes> start = pack_springs();
  for (int s = 0; s < kLanes; ++s) spring.set_lane(lane_of[s], start[s]);
  ForceOf<Lanes, Lanes3> f{};
  KinematicsOf<Lanes, Lanes3> k{};
  for (int step = 0; step < 30; ++step) {
    k = pack_of(pack_contacts(step), lane_of);
    f = law.evaluate(k, spring, 1e-5);
  }
  LaneRun out;
  const Lanes3 total = f.total(k.normal);
  for (int s = 0; s < kLanes; ++s) {
    out.force[s] = total.lane(lane_of[s]);
    out.spring[s] = spring.lane(lane_of[s]);
  }
  return out;
}

// The same 30 steps, one contact at a time.
LaneRun run_one_by_one(const HertzMindlin& law) {
  LaneRun out;
  out.spring = pack_springs();
  for (int step = 0; step < 30; ++step) {
    const std::array<ContactKinematics, kLanes> c = pack_contacts(step);
    for (int s = 0; s < kLanes; ++s) {
      const ContactForce f = law.evaluate(c[s], out.spring[s], 1e-5);
      out.force[s] = f.total(c[s].normal);
    }
  }
  return out;
}

class LanesPerModel : public ::testing::TestWithParam<TangentialModel> {
 protected:
  HertzMindlin law() const {
    PairMaterial m = combine(testing::test_material(0.5, 0.4), testing::test_material(0.5, 0.4));
    m.tangential = GetParam();
    return HertzMindlin(m);
  }
};

TEST_P(LanesPerModel, EachLaneIsWhatOneContactGives) {
  const HertzMindlin hm = law();
  const LaneRun pack = run_pack(hm, kInOrder);
  const LaneRun one = run_one_by_one(hm);
  for (int s = 0; s < kLanes; ++s) {
    // The scalar and the packed code may fuse multiply-adds differently: rounding apart only.
    EXPECT_LE((pack.force[s] - one.force[s]).norm(), 1e-12 * one.force[s].norm())
        << "contact " << s;
    EXPECT_LE((pack.spring[s] - one.spring[s]).norm(), 1e-12 * one.spring[s].norm() + 1e-30)
        << "contact " << s;
    EXPECT_GT(one.force[s].norm(), 0) << "contact " << s;
  }
}

TEST_P(LanesPerModel, ResultDoesNotDependOnTheLane) {
  const HertzMindlin hm = law();
  const LaneRun in_order = run_pack(hm, kInOrder);
  const LaneRun reversed = run_pack(hm, lanes(-1, -1));
  const LaneRun rotated = run_pack(hm, lanes(1, -1));
  for (int s = 0; s < kLanes; ++s) {
    EXPECT_EQ(in_order.force[s], reversed.force[s]) << "contact " << s;  // bit for bit
    EXPECT_EQ(in_order.force[s], rotated.force[s]) << "contact " << s;
    EXPECT_EQ(in_order.spring[s], reversed.spring[s]) << "contact " << s;
  }
}

TEST_P(LanesPerModel, AnInvalidLaneLeavesTheOthersAlone) {
  // The pair kernel's padding and its rare lanes whose distance rounds to no contact compute
  // garbage (a negative overlap: NaN); the other lanes must not see it.
  const HertzMindlin hm = law();
  std::array<ContactKinematics, kLanes> c = pack_contacts(0);
  constexpr int kBad = kLanes - 1;
  const ContactKinematics spare = c[kBad];
  c[kBad].overlap_m = -1e-6;
  c[kBad].effective_mass_kg = std::numeric_limits<double>::quiet_NaN();
  Lanes3 spring{};
  const std::array<Vec3, kLanes> start = pack_springs();
  for (int s = 0; s < kLanes; ++s) spring.set_lane(s, start[s]);
  const ForceOf<Lanes, Lanes3> f = hm.evaluate(pack_of(c, kInOrder), spring, 1e-5);
  c[kBad] = spare;
  Lanes3 clean_spring{};
  for (int s = 0; s < kLanes; ++s) clean_spring.set_lane(s, start[s]);
  const ForceOf<Lanes, Lanes3> g = hm.evaluate(pack_of(c, kInOrder), clean_spring, 1e-5);
  EXPECT_TRUE(std::isnan(f.normal_n[kBad]));
  for (int s = 0; s < kBad; ++s) {
    EXPECT_EQ(f.normal_n[s], g.normal_n[s]) << "lane " << s;
    EXPECT_EQ(f.tangential.lane(s), g.tangential.lane(s)) << "lane " << s;
    EXPECT_EQ(spring.lane(s), clean_spring.lane(s)) << "lane " << s;
  }
}

INSTANTIATE_TEST_SUITE_P(AllTangentialModels, LanesPerModel,
                         ::testing::Values(TangentialModel::kHistory,
                                           TangentialModel::kMindlinForce,
                                           TangentialModel::kMindlinRescale,
                                           TangentialModel::kMindlinRescaleForce));

}  // namespace
}  // namespace grainflow
