#pragma once
// Tangential spring displacements of persisting contacts, kept per particle in fixed slots.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "engine/vec3.hpp"

namespace grainflow {

/// Partner keys: a particle's global id, or a wall index tagged with the top bit.
inline constexpr std::uint64_t kWallKeyBit = std::uint64_t{1} << 63;
inline constexpr std::uint64_t wall_key(std::size_t wall_index) {
  return kWallKeyBit | wall_index;
}

/// History of each pair lives with the particle of smaller global id (walls: with the particle),
/// keyed by the partner, so it travels with that particle through migration and re-sorting.
/// Each step, entries that are looked up are marked; `drop_unmarked` then forgets contacts that
/// ended. Each particle holds a block of kSlots slots through an index, so that removing
/// particles, or dropping and re-appending ghosts, moves 4 bytes per particle rather than 512.
class ContactHistory {
 public:
  static constexpr int kSlots = 16;  ///< contacts one particle may own at once

  /// Particles past the old size start with no entries.
  void resize(std::size_t n_particles);
  std::size_t size() const { return block_.size(); }

  /// Spring of particle i with this partner, created as zero if new; marks it as alive.
  /// Throws RunError when particle i already owns kSlots contacts.
  Vec3& spring(std::size_t i, std::uint64_t partner, std::uint64_t owner_id);
  /// Read-only lookup (for ghosts, whose history is not ours to change); zero if absent.
  Vec3 find(std::size_t i, std::uint64_t partner) const;
  /// Forgets the entries of particles [0, n) that were not marked since the last call.
  void drop_unmarked(std::size_t n);

  int count(std::size_t i) const { return count_[block_[i]]; }
  std::span<const std::uint64_t> partners(std::size_t i) const {
    return {&partner_[base(i)], static_cast<std::size_t>(count(i))};
  }
  std::span<const Vec3> springs(std::size_t i) const {
    return {&spring_[base(i)], static_cast<std::size_t>(count(i))};
  }
  /// Copies particle src's entries onto particle dst (for re-sorting and migration).
  void copy_particle(std::size_t dst, const ContactHistory& from, std::size_t src);
  /// Replaces particle i's entries (e.g. from a checkpoint or a message).
  void set(std::size_t i, std::span<const std::uint64_t> partners, std::span<const Vec3> springs);
  /// Keeps the particles with keep[i] != 0 (one flag per particle), in their order, and drops
  /// the rest with their entries.
  void remove(std::span<const std::uint8_t> keep);

  /// Bytes `pack` writes for particle i: a count byte, then 8 bytes per partner key and 24 per
  /// spring. With particles_only, wall entries are left out (ghosts do not carry them).
  std::size_t packed_size(std::size_t i, bool particles_only) const;
  /// Serialises particle i's entries into out (at least packed_size bytes); returns bytes written.
  std::size_t pack(std::size_t i, std::byte* out, bool particles_only) const;
  /// Replaces particle i's entries by ones `pack` wrote at in; returns bytes read. Throws
  /// RunError on a count above kSlots (a corrupt message).
  std::size_t unpack(std::size_t i, const std::byte* in);

 private:
  std::size_t base(std::size_t i) const { return std::size_t{block_[i]} * kSlots; }
  std::uint32_t take_block();

  std::vector<std::uint32_t> block_;    // per particle: its block of slots
  std::vector<std::uint8_t> count_;     // per block: slots in use
  std::vector<std::uint16_t> marked_;   // per block, bit k: slot k was used this step
  std::vector<std::uint64_t> partner_;  // kSlots per block
  std::vector<Vec3> spring_;            // kSlots per block
  std::vector<std::uint32_t> free_;     // blocks no particle holds
};

}  // namespace grainflow
