// The peers' initial lattice: grainflow's port of gen_init.py gives exactly the particles of the
// init_N.data file the script writes (run here by Python), read by the LAMMPS data reader.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include <unistd.h>

#include "engine/errors.hpp"
#include "engine/lammps_data.hpp"
#include "engine/reference_lattice.hpp"

namespace grainflow {
namespace {

// Runs the peers' script (a copy in tests/data/peers) for N particles; returns the data file.
std::filesystem::path peers_data_file(int n) {
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("grainflow-gen-init-" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  const std::filesystem::path file = dir / ("init_" + std::to_string(n) + ".data");
  const std::string command = std::string(GRAINFLOW_PYTHON) + " " + GRAINFLOW_TEST_DATA +
                              "/peers/gen_init.py " + std::to_string(n) + " " + file.string() +
                              " nostl > /dev/null";
  EXPECT_EQ(std::system(command.c_str()), 0) << command;
  return file;
}

bool same_bits(double a, double b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

TEST(ReferenceLattice, EqualsThePeersInitialFileBitForBit) {
  constexpr int kCount = 20000;
  const std::filesystem::path file = peers_data_file(kCount);
  const std::vector<ParticleSpec> peers = read_lammps_data(file);
  const std::vector<ParticleSpec> ours = reference_hopper_lattice(kCount, 2500.0);
  ASSERT_EQ(peers.size(), static_cast<std::size_t>(kCount));
  ASSERT_EQ(ours.size(), peers.size());
  std::size_t differing = 0, first = ours.size();
  for (std::size_t i = 0; i < ours.size(); ++i) {
    bool same = ours[i].id == peers[i].id && same_bits(ours[i].radius_m, peers[i].radius_m) &&
                same_bits(ours[i].density_kg_m3, peers[i].density_kg_m3);
    for (int a = 0; a < 3; ++a) same = same && same_bits(ours[i].position[a], peers[i].position[a]);
    if (same) continue;
    ++differing;
    first = std::min(first, i);
  }
  EXPECT_EQ(differing, 0u) << "first at index " << first << ": ours id " << ours[first].id << " r "
                           << ours[first].radius_m << " x " << ours[first].position.x()
                           << ", the file's id " << peers[first].id << " r "
                           << peers[first].radius_m << " x " << peers[first].position.x();
  std::filesystem::remove_all(file.parent_path());
}

TEST(ReferenceLattice, RefusesMoreParticlesThanTheHopperHolds) {
  EXPECT_THROW(reference_hopper_lattice(10'000'000, 2500.0), InputError);
}

}  // namespace
}  // namespace grainflow
