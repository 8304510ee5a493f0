#pragma once
// The checksum of a checkpoint (docs/checkpoint.md, "Checksum"): every particle's fields and
// contact history are hashed word by word, and the hashes are summed (mod 2^64), so the sum does
// not depend on which rank holds which particle. Each step of the hash is a bijection of the
// running value, so changing any one word of a particle always changes its hash, and therefore
// the sum: a flipped bit cannot go unnoticed. A hash of the attributes is added.
#include <cstdint>
#include <span>

#include "engine/checkpoint.hpp"
#include "engine/particle_store.hpp"

namespace grainflow::checkpoint_detail {

/// Files of reproducible runs made before its pair sums were exact also hold particles/order_key
/// (uint32), a field after all the others: checked with them, then dropped, as nothing needs it.
inline constexpr const char* kDroppedOrderKeys = "order_key";

/// The hash of the attributes of a file of meta.version: all but the version, which is checked
/// first, and the checksum itself, so that damage to the step or a parameter is noticed too.
std::uint64_t meta_hash(const CheckpointMeta& meta);

/// The sum of the hashes of the locals [0, n_local) as a file of `version` holds them, with the
/// order keys that older files hold (one per local, or none).
std::uint64_t local_particle_hash(const ParticleStore& s, int version,
                                  std::span<const std::uint32_t> dropped_order_keys = {});

}  // namespace grainflow::checkpoint_detail
