// Each rank's share of the generated particles is its block of the whole set, identical to it
// (ids, sizes, positions, layers), whichever the source; a region too small is refused.
#include <gtest/gtest.h>

#include <cstring>
#include <string>
#include <vector>

#include "engine/errors.hpp"
#include "engine/particle_generator.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

CaseConfig lattice_case(std::int64_t count) {
  CaseConfig c = testing::test_case(testing::test_material(0.5, 0.4), 1e-6);
  ParticleSourceConfig& s = c.particles;
  s.count = count;
  s.diameter_min_m = 1.8e-3;
  s.diameter_max_m = 2.2e-3;
  s.region_min = Vec3(-0.02, -0.015, 0.0);
  s.region_max = Vec3(0.02, 0.015, 0.05);
  s.lattice_spacing_m = 2.5e-3;
  s.jitter_m = 0.1e-3;
  s.seed = 7;
  s.layers = 5;
  return c;
}

bool same(const ParticleSpec& a, const ParticleSpec& b) {
  return a.id == b.id && a.radius_m == b.radius_m && a.density_kg_m3 == b.density_kg_m3 &&
         a.position == b.position && a.velocity == b.velocity &&
         a.angular_velocity == b.angular_velocity && a.layer == b.layer;
}

void expect_shares_make_the_whole(const CaseConfig& c) {
  const std::vector<ParticleSpec> all = generate_particles(c);
  ASSERT_EQ(std::ssize(all), c.particles.count);
  for (int ranks = 1; ranks <= 5; ++ranks) {
    std::vector<ParticleSpec> joined;
    for (int rank = 0; rank < ranks; ++rank) {
      const std::vector<ParticleSpec> share = generate_particles(c, ParticleShare{rank, ranks});
      // Equal blocks: no share more than one particle larger than another.
      EXPECT_LE(std::ssize(share), c.particles.count / ranks + 1) << rank << " of " << ranks;
      EXPECT_GE(std::ssize(share), c.particles.count / ranks) << rank << " of " << ranks;
      joined.insert(joined.end(), share.begin(), share.end());
    }
    ASSERT_EQ(joined.size(), all.size()) << ranks << " ranks";
    for (std::size_t k = 0; k < all.size(); ++k)
      ASSERT_TRUE(same(joined[k], all[k])) << ranks << " ranks, particle " << k;
  }
}

TEST(ParticleGenerator, SharesOfALatticeAreItsBlocks) {
  expect_shares_make_the_whole(lattice_case(1001));
}

TEST(ParticleGenerator, SharesOfTheReferenceHopperAreItsBlocks) {
  CaseConfig c = lattice_case(3000);
  c.particles.source = ParticleSource::kReferenceHopper;
  expect_shares_make_the_whole(c);
}

TEST(ParticleGenerator, LayersSpanAllParticlesNotTheShare) {
  // The top rank's share alone would start its layers at its own lowest particle.
  const CaseConfig c = lattice_case(1001);
  const std::vector<ParticleSpec> top = generate_particles(c, ParticleShare{3, 4});
  int highest = 0;
  for (const ParticleSpec& p : top) highest = std::max(highest, p.layer);
  EXPECT_EQ(highest, c.particles.layers - 1);
  EXPECT_GT(top.front().layer, 0);
}

TEST(ParticleGenerator, ARegionTooSmallIsRefusedWithItsSiteCount) {
  // 16 x 12 sites a layer, 20 layers: 3840 sites.
  const CaseConfig c = lattice_case(5000);
  try {
    generate_particles(c, ParticleShare{1, 2});
    FAIL() << "accepted 5000 particles in 3840 sites";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the region holds 3840 lattice sites"), std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace grainflow
