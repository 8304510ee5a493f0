#pragma once
// The peers' initial particles for the reference hopper, as ../shared/peers/common/gen_init.py
// makes them, reproduced number for number so that grainflow starts from their init_N.data.
#include <cstdint>
#include <vector>

#include "engine/particle_store.hpp"

namespace grainflow {

/// gen_init.py's constants: diameters uniform in [1.95, 2.35] mm, 2.5 mm lattice, +-0.07 mm
/// jitter, seed 12345, inside the reference hopper (orifice plane z = 0.10 m, 40 mm orifice,
/// 0.10 m section, top 0.33 m) with 1.325 mm clearance.
inline constexpr double kReferenceDiameterMin = 1.95e-3;
inline constexpr double kReferenceDiameterMax = 2.35e-3;

/// The first `count` sites of gen_init.py's lattice, lowest layer first, each layer in the order
/// of Python's random.shuffle, with its diameter and jitter drawn from the same Mersenne Twister
/// stream (Python's random module, seeded 12345), and rounded as init_N.data prints them
/// (%.6e diameters, %.7e positions), so the values equal what LAMMPS and LIGGGHTS read. Ids
/// 1..count, density as given, layer 0. Throws InputError when the hopper holds fewer sites.
std::vector<ParticleSpec> reference_hopper_lattice(std::int64_t count, double density_kg_m3);

}  // namespace grainflow
