#pragma once
// Initial particles from a LAMMPS data file of atom style sphere (the peers' init_N.data).
#include <filesystem>
#include <vector>

#include "engine/particle_store.hpp"

namespace grainflow {

/// Reads the Atoms section ("id type diameter density x y z", SI units) of a LAMMPS data file,
/// in file order, and its optional Velocities section ("id vx vy vz wx wy wz", m/s and rad/s;
/// every atom once, in any order; without it particles start at rest). Throws InputError naming
/// FILE:LINE on anything else: a missing or short section, a malformed line, a repeated or
/// unknown id, a non-positive diameter or density, or a section this reader does not take.
/// With `atom_lines`, also each atom's line in the file (1-based, in the same order), so that a
/// later check can say where a particle it refuses is.
std::vector<ParticleSpec> read_lammps_data(const std::filesystem::path& path,
                                           std::vector<int>* atom_lines = nullptr);

}  // namespace grainflow
