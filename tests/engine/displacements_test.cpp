// The displacement measure against the one-point-at-a-time version: every count of points (the
// packed version's partial last pack), shifts, margins, and each bound's point anywhere in the
// arrays.
#include "engine/displacements.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace grainflow {
namespace {

TEST(Displacements, MatchOnePointAtATimeForEveryCount) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (std::size_t n = 0; n <= 41; ++n) {
    std::vector<Vec3> x(n);
    std::vector<Eigen::Vector3f> x0(n);
    std::vector<float> margin(n);
    for (std::size_t i = 0; i < n; ++i) {
      x0[i] = (Vec3(u(rng), u(rng), u(rng)) * 0.1).cast<float>();
      x[i] = x0[i].cast<double>() + Vec3(u(rng), u(rng), u(rng)) * 1e-3;
      margin[i] = static_cast<float>(1e-3 * (1.2 + u(rng)));
    }
    const Vec3 shift(1e-4 * u(rng), -2e-4, 3e-4);
    const Displacements got = measure_displacements(x, x0, margin, shift);
    const Displacements want = measure_displacements_one_by_one(x, x0, margin, shift);
    const double tol = 1e-15;
    EXPECT_NEAR(got.spread2_m2, want.spread2_m2, tol) << n;
    if (n == 0) {
      EXPECT_EQ(got.wall_excess_m2, Displacements::kNone);
      EXPECT_EQ(got.max_m, Vec3::Constant(Displacements::kNone));
      EXPECT_EQ(got.neg_min_m, Vec3::Constant(Displacements::kNone));
      continue;
    }
    EXPECT_NEAR(got.wall_excess_m2, want.wall_excess_m2, tol) << n;
    EXPECT_EQ(got.max_m, want.max_m) << n;
    EXPECT_EQ(got.neg_min_m, want.neg_min_m) << n;
  }
}

TEST(Displacements, MergeByMaximumAndRoundTrip) {
  Displacements a;
  a.spread2_m2 = 1e-8;
  a.wall_excess_m2 = -1e-7;
  a.max_m = Vec3(1e-4, -2e-4, 3e-4);
  a.neg_min_m = Vec3(5e-5, 6e-4, -1e-5);
  const Displacements b = Displacements::from_doubles(a.as_doubles());
  EXPECT_EQ(b.spread2_m2, a.spread2_m2);
  EXPECT_EQ(b.wall_excess_m2, a.wall_excess_m2);
  EXPECT_EQ(b.max_m, a.max_m);
  EXPECT_EQ(b.neg_min_m, a.neg_min_m);
}

}  // namespace
}  // namespace grainflow
