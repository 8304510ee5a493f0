// The LAMMPS data reader: the Atoms section as written, and the optional Velocities section
// (atom-ID vx vy vz wx wy wz, any order) mapped onto the atoms by id. Refusals are checked through
// `grainflow check` on tests/data/bad_cases/velocities_*.toml.
#include "engine/lammps_data.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <vector>

namespace grainflow {
namespace {

const std::filesystem::path kParticles = std::filesystem::path(GRAINFLOW_TEST_DATA) / "particles";

TEST(LammpsData, WithoutVelocitiesParticlesStartAtRest) {
  const std::vector<ParticleSpec> atoms = read_lammps_data(kParticles / "three_atoms.data");
  ASSERT_EQ(atoms.size(), 3u);
  for (const ParticleSpec& p : atoms) {
    EXPECT_EQ(p.velocity, Vec3::Zero());
    EXPECT_EQ(p.angular_velocity, Vec3::Zero());
  }
  EXPECT_EQ(atoms[1].position, Vec3(0.005, 0.0, 0.05));
}

TEST(LammpsData, GivesEachAtomsLineInTheFile) {
  // Atoms 3, 2, then a comment line, then 1: lines count as in the file, comments included.
  std::vector<int> lines = {99};  // cleared first
  const std::vector<ParticleSpec> atoms =
      read_lammps_data(kParticles / "overlap_99_percent.data", &lines);
  ASSERT_EQ(atoms.size(), 3u);
  EXPECT_EQ(atoms[0].id, 3u);
  EXPECT_EQ(atoms[2].id, 1u);
  EXPECT_EQ(lines, (std::vector<int>{12, 13, 15}));
}

TEST(LammpsData, VelocitiesAreMappedOntoTheAtomsById) {
  const std::vector<ParticleSpec> atoms =
      read_lammps_data(kParticles / "three_atoms_velocities.data");
  ASSERT_EQ(atoms.size(), 3u);
  // Atoms stay in file order (ids 1, 2, 3); the Velocities section lists 3, 1, 2.
  EXPECT_EQ(atoms[0].id, 1u);
  EXPECT_EQ(atoms[0].velocity, Vec3(0.1, 0.2, -0.5));
  EXPECT_EQ(atoms[0].angular_velocity, Vec3(10, 0, 0));
  EXPECT_EQ(atoms[1].velocity, Vec3::Zero());
  EXPECT_EQ(atoms[1].angular_velocity, Vec3(0, -20, 0));
  EXPECT_EQ(atoms[2].velocity, Vec3(0.3, 0, -1.5));
  EXPECT_EQ(atoms[2].angular_velocity, Vec3(0, 0, 30));
}

}  // namespace
}  // namespace grainflow
