#pragma once
// Tangential springs of persisting contacts, at rest with the particle that owns them.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "engine/vec3.hpp"

namespace grainflow {

/// Partner keys: a particle's global id, or a wall index tagged with the top bit. Four bytes,
/// not eight: the keys are held through a list build, where the memory peaks.
using PartnerKey = std::uint32_t;
inline constexpr PartnerKey kWallKeyBit = PartnerKey{1} << 31;
/// The largest global id a key holds (LAMMPS' default tagint limit, and particles.count's).
inline constexpr std::uint64_t kMaxKeyedId = kWallKeyBit - 1;
inline constexpr PartnerKey wall_key(std::size_t wall_index) {
  return kWallKeyBit | static_cast<PartnerKey>(wall_index);
}
/// The key of a particle. Ids past kMaxKeyedId never reach it: they are refused where they
/// enter a store (ParticleStore::add_local, the case's and checkpoint's readers), not at each of
/// a list build's lookups.
inline constexpr PartnerKey particle_key(std::uint64_t id) {
  return static_cast<PartnerKey>(id);
}
/// A stored key's wall tag: checkpoints hold keys in 64 bits, a wall's tagged with bit 63 (as
/// versions 1-4 held keys in memory, so that their checksums still hold).
inline constexpr std::uint64_t kStoredWallBit = std::uint64_t{1} << 63;
/// The key as checkpoints store it.
inline constexpr std::uint64_t stored_key(PartnerKey key) {
  return (key & kWallKeyBit) ? kStoredWallBit | (key & ~kWallKeyBit) : key;
}
/// The key of a stored one; false if it is not one (an id past kMaxKeyedId, a wall past 2^31).
bool key_of_stored(std::uint64_t stored, PartnerKey& key);

/// The history of each pair lives with the particle of smaller global id (walls: with the
/// particle), keyed by the partner, so it travels with that particle through migration,
/// re-sorting, rebalancing and checkpoints. Between neighbour-list builds the springs live in
/// the list's slots (engine/neighbor_list); the list writes them back here before particles
/// move between ranks or are saved. Each particle's entries are one contiguous run of a flat
/// array, sized to the contacts it has (no fixed slot count): a particle whose run grows is
/// moved to the end, and the array is compacted when more than half of it is stale.
/// Each entry holds width() Vec3s: the tangential spring, then (with rolling resistance) the
/// rolling spring, so that a case without rolling keeps no byte for it.
class ContactHistory {
 public:
  static constexpr int kMaxEntries = 255;  ///< entries one particle may own (a message byte)
  static constexpr int kMaxWidth = 2;

  /// Vec3s per entry, 1 (the default) or 2. Throws std::logic_error once entries exist.
  void set_width(int width);
  int width() const { return width_; }

  /// Particles past the old size start with no entries.
  void resize(std::size_t n_particles);
  std::size_t size() const { return count_.size(); }
  void reserve(std::size_t n_particles) {
    start_.reserve(n_particles);
    count_.reserve(n_particles);
  }

  int count(std::size_t i) const { return count_[i]; }
  /// Entries of all particles together.
  std::size_t entries() const { return live_; }
  std::span<const PartnerKey> partners(std::size_t i) const {
    return {partner_.data() + start_[i], count_[i]};
  }
  /// Entry k's springs are [k width(), (k + 1) width()).
  std::span<const Vec3> springs(std::size_t i) const {
    return {spring_.data() + spring_index(start_[i]), spring_index(count_[i])};
  }
  /// The width() springs particle i holds for this partner, or nullptr.
  const Vec3* find(std::size_t i, PartnerKey partner) const;
  /// The index of particle i's entry for this partner in the flat arrays (its springs are
  /// [index width(), (index + 1) width()) of release_springs()), or -1.
  std::int64_t find_entry(std::size_t i, PartnerKey partner) const;
  /// Gives the flat spring array away (the neighbour list adopts it as its slots, so that the
  /// springs are never held twice); the entries keep their partners until clear_entries().
  std::vector<Vec3> release_springs();

  /// Replaces particle i's entries (width() springs each). Throws RunError past kMaxEntries.
  void set(std::size_t i, std::span<const PartnerKey> partners, std::span<const Vec3> springs);
  /// Copies particle src's entries onto particle dst.
  void copy_particle(std::size_t dst, const ContactHistory& from, std::size_t src);
  /// Empties every particle's entries and frees their storage.
  void clear_entries();
  /// As clear_entries, but the partners' storage is handed over (empty, its capacity kept) for
  /// the caller to reuse rather than freed.
  std::vector<PartnerKey> take_partner_storage();
  /// Replaces every particle's entries by counts[i] zero entries, contiguous in particle
  /// order, for the caller to fill through partners_to_fill / springs_to_fill.
  void assign_counts(std::span<const std::uint32_t> counts);
  /// As assign_counts, but with the entries' partners and springs (width() per entry) moved
  /// in, particle 0's first: exactly one per entry each.
  void assign(std::span<const std::uint32_t> counts, std::vector<PartnerKey>&& partners,
              std::vector<Vec3>&& springs);
  std::span<PartnerKey> partners_to_fill(std::size_t i) {
    return {partner_.data() + start_[i], count_[i]};
  }
  std::span<Vec3> springs_to_fill(std::size_t i) {
    return {spring_.data() + spring_index(start_[i]), spring_index(count_[i])};
  }
  /// Right after assign_counts: every entry, particle 0's first (width() springs an entry),
  /// for one bulk read (as a checkpoint's datasets hold them).
  std::span<PartnerKey> all_partners_to_fill() { return partner_; }
  std::span<Vec3> all_springs_to_fill() { return spring_; }
  /// Keeps the particles with keep[i] != 0 (one flag per particle), in their order.
  void remove(std::span<const std::uint8_t> keep);
  /// New particle k holds old particle order[k]'s entries (order: a permutation).
  void permute(std::span<const std::size_t> order);

  /// Bytes `pack` writes for particle i: a count byte, then 4 bytes per partner key and 24 per
  /// spring (width() per entry). With particles_only, wall entries are left out (ghosts do not
  /// carry them).
  std::size_t packed_size(std::size_t i, bool particles_only) const;
  /// Serialises particle i's entries into out (at least packed_size bytes); returns bytes written.
  std::size_t pack(std::size_t i, std::byte* out, bool particles_only) const;
  /// Replaces particle i's entries by ones `pack` wrote at in; returns bytes read.
  std::size_t unpack(std::size_t i, const std::byte* in);

  /// Heap bytes held (capacity).
  std::size_t memory_bytes() const;

 private:
  std::size_t spring_index(std::size_t entry) const {
    return entry * static_cast<std::size_t>(width_);
  }
  std::size_t entry_bytes() const { return sizeof(PartnerKey) + spring_index(sizeof(Vec3)); }
  std::uint32_t reserve_run(std::size_t i, std::size_t n);
  std::size_t set_runs(std::span<const std::uint32_t> counts);
  void compact();

  std::vector<std::uint32_t> start_;  // per particle: first entry in the flat arrays
  std::vector<std::uint8_t> count_;   // per particle
  std::vector<PartnerKey> partner_;   // flat, runs of particles, some stale
  std::vector<Vec3> spring_;          // width_ per entry
  std::size_t live_ = 0;              // entries in use (the rest of the flat arrays is stale)
  int width_ = 1;
};

}  // namespace grainflow
