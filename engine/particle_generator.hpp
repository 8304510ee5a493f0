#pragma once
// Initial particles: polydisperse spheres on a jittered cubic lattice without overlaps, or
// read from a data file.
#include <cstdint>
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

/// Which of the `total` particles (by position k = 0, 1, ... in generate_particles' order) a
/// rank starts with: the rank-th of `ranks` equal consecutive blocks. The lattices are made
/// lowest first, so a block is nearly a z slab: with z planes at equal counts few particles
/// then leave their first rank (migration buffers are a run's largest transient).
struct ParticleShare {
  int rank = 0;
  int ranks = 1;
  std::int64_t first(std::int64_t total, int r) const { return total * r / ranks; }
  bool holds(std::int64_t k, std::int64_t total) const {
    return k >= first(total, rank) && k < first(total, rank + 1);
  }
};

/// The share's particles of generate_particles(config), identical to them (layers included),
/// without holding the others: a rank of a large run needs memory for its share only (a file's
/// or the reference hopper's particles are made whole first, then cut to the share).
std::vector<ParticleSpec> generate_particles(const CaseConfig& config, ParticleShare share);

/// For particles from a file, one line naming its deepest overlap (or that none overlap) and
/// the bound it is within, for `grainflow check`; empty for generated particles.
std::string initial_overlap_note(const CaseConfig& config);

}  // namespace grainflow
