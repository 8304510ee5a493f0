#pragma once
// Initial particles: polydisperse spheres on a jittered cubic lattice without overlaps, or
// read from a data file.
#include <string>
#include <vector>

#include "engine/case_config.hpp"
#include "engine/particle_store.hpp"

namespace grainflow {

/// The case's initial particles, with layers by height. From the lattice: the region's sites
/// lowest layer first (sites of a layer in random order), diameters uniform in [min, max], ids
/// 1..N. From particles.file: its atoms, checked against count, diameters and density. Throws
/// InputError naming the case file when the region cannot hold `count` particles or the file
/// does not match the case, or when two of its particles overlap by more than
/// particles.max_initial_overlap of the smaller radius (the pair is named).
std::vector<ParticleSpec> generate_particles(const CaseConfig& config);

/// For particles from a file, one line naming its deepest overlap (or that none overlap) and
/// the bound it is within, for `grainflow check`; empty for generated particles.
std::string initial_overlap_note(const CaseConfig& config);

}  // namespace grainflow
