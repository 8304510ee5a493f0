#pragma once
// Initial particles from a LAMMPS data file of atom style sphere (the peers' init_N.data).
#include <filesystem>
#include <vector>

#include "engine/particle_store.hpp"

namespace grainflow {

/// Reads the Atoms section ("id type diameter density x y z", SI units) of a LAMMPS data file,
/// in file order. Throws InputError naming FILE:LINE on anything else: a missing or short
/// Atoms section, a malformed line, a repeated id, a non-positive diameter or density, or a
/// section this reader does not take (velocities are not read: particles start at rest).
std::vector<ParticleSpec> read_lammps_data(const std::filesystem::path& path);

}  // namespace grainflow
