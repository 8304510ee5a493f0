// The deepest overlap of initial particles: the grid search finds what a brute-force search
// over all pairs finds, for packed, sparse and widely spread positions.
#include "engine/initial_overlap.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace grainflow {
namespace {

std::optional<Overlap> brute_force(const std::vector<ParticleSpec>& p) {
  std::optional<Overlap> deepest;
  for (std::size_t i = 0; i < p.size(); ++i)
    for (std::size_t j = i + 1; j < p.size(); ++j) {
      const double depth = p[i].radius_m + p[j].radius_m - (p[i].position - p[j].position).norm();
      const Overlap o{std::min(p[i].id, p[j].id), std::max(p[i].id, p[j].id), depth,
                      std::min(p[i].radius_m, p[j].radius_m)};
      if (depth > 0 && (!deepest || o.fraction() > deepest->fraction())) deepest = o;
    }
  return deepest;
}

std::vector<ParticleSpec> random_particles(std::size_t n, double box_m, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> x(0, box_m), r(0.5e-3, 1.5e-3);
  std::vector<ParticleSpec> p(n);
  for (std::size_t i = 0; i < n; ++i) {
    p[i].id = i + 1;
    p[i].radius_m = r(rng);
    p[i].position = Vec3(x(rng), x(rng), x(rng));
  }
  return p;
}

TEST(DeepestOverlap, FindsWhatBruteForceFinds) {
  for (const double box_m : {0.01, 0.05, 0.5}) {
    for (unsigned seed = 1; seed <= 5; ++seed) {
      const auto particles = random_particles(400, box_m, seed);
      const auto expected = brute_force(particles);
      const auto found = deepest_overlap(particles);
      ASSERT_EQ(found.has_value(), expected.has_value()) << box_m << " " << seed;
      if (!expected) continue;
      EXPECT_EQ(found->id_a, expected->id_a);
      EXPECT_EQ(found->id_b, expected->id_b);
      EXPECT_DOUBLE_EQ(found->fraction(), expected->fraction());
      EXPECT_EQ(particles[found->index_a].id, found->id_a);
      EXPECT_EQ(particles[found->index_b].id, found->id_b);
    }
  }
}

TEST(DeepestOverlap, NamesThePairAndItsFractionOfTheSmallerRadius) {
  std::vector<ParticleSpec> p(3);
  p[0] = {7, 1e-3, 2500, Vec3(0, 0, 0)};
  p[1] = {3, 2e-3, 2500, Vec3(2.5e-3, 0, 0)};  // overlaps 7 by 0.5 mm, half of 1 mm
  p[2] = {9, 1e-3, 2500, Vec3(1e300, 0, 0)};   // far away: the grid must not overflow
  const auto o = deepest_overlap(p);
  ASSERT_TRUE(o);
  EXPECT_EQ(o->id_a, 3u);
  EXPECT_EQ(o->id_b, 7u);
  EXPECT_NEAR(o->depth_m, 0.5e-3, 1e-15);
  EXPECT_NEAR(o->fraction(), 0.5, 1e-12);
  EXPECT_EQ(o->index_a, 1u);  // where each id is in the input, for its line in a file
  EXPECT_EQ(o->index_b, 0u);
  EXPECT_FALSE(deepest_overlap({p[0], p[2]}));
  EXPECT_FALSE(deepest_overlap({p[0]}));
}

}  // namespace
}  // namespace grainflow
