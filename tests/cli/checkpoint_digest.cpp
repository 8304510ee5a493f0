// checkpoint_digest FILE: prints a checkpoint's step, particle count and a digest of every
// particle's saved state (each field's bits and its springs, in id order), so that a script can
// compare two checkpoints bit for bit. Run on one rank.
#include <mpi.h>

#include <algorithm>
#include <bit>
#include <cstdint>
#include <iostream>
#include <numeric>
#include <vector>

#include "engine/checkpoint.hpp"
#include "engine/errors.hpp"
#include "engine/particle_fields.hpp"

namespace {

std::uint64_t mix(std::uint64_t h, std::uint64_t word) {
  h ^= word + 0x9E3779B97F4A7C15ull + (h << 6) + (h >> 2);
  return h * 0xBF58476D1CE4E5B9ull;
}
std::uint64_t mix(std::uint64_t h, double d) {
  return mix(h, std::bit_cast<std::uint64_t>(d));
}
std::uint64_t mix(std::uint64_t h, const grainflow::Vec3& v) {
  return mix(mix(mix(h, v.x()), v.y()), v.z());
}
std::uint64_t mix(std::uint64_t h, std::uint32_t v) {
  return mix(h, static_cast<std::uint64_t>(v));
}
std::uint64_t mix(std::uint64_t h, std::int32_t v) {
  return mix(h, static_cast<std::uint32_t>(v));
}

std::uint64_t digest(const grainflow::ParticleStore& s) {
  std::vector<std::size_t> order(s.n_local());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return s.id[a] < s.id[b]; });
  std::uint64_t h = 0;
  for (const std::size_t i : order) {
    // The arrays the file holds (a velocity Verlet run's Gear derivatives are not read).
    grainflow::for_each_stored(s, grainflow::kCheckpoint,
                               [&](const auto&, const auto& array) { h = mix(h, array[i]); });
    for (int k = 0; k < s.history.count(i); ++k) {
      h = mix(h, grainflow::stored_key(s.history.partners(i)[k]));
      h = mix(h, s.history.springs(i)[k]);
    }
  }
  return h;
}

}  // namespace

int main(int argc, char** argv) {
  MPI_Init(&argc, &argv);
  int code = 0;
  if (argc != 2) {
    std::cerr << "usage: checkpoint_digest FILE\n";
    code = 2;
  } else {
    try {
      grainflow::ParticleStore store;
      const grainflow::CheckpointMeta meta =
          grainflow::read_checkpoint(argv[1], store, MPI_COMM_WORLD);
      std::cout << "step " << meta.step << " particles " << store.n_local() << " digest "
                << std::hex << digest(store) << std::endl;
    } catch (const std::exception& e) {
      std::cerr << "checkpoint_digest: " << e.what() << std::endl;
      code = 1;
    }
  }
  MPI_Finalize();
  return code;
}
