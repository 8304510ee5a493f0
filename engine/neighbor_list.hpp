#pragma once
// Verlet neighbour list with a skin: the particle pairs and particle–wall pairs that may touch
// before the next build, each with the slot of its tangential spring.
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "engine/cell_grid.hpp"
#include "engine/displacements.hpp"
#include "engine/large_page_allocator.hpp"
#include "engine/particle_store.hpp"
#include "engine/wall_index.hpp"
#include "engine/walls.hpp"

namespace grainflow {

/// A pair that may touch: i has the smaller global id (the canonical orientation), so every
/// rank that sees the pair evaluates it alike. slot indexes the spring, kNoSpring if none.
struct NeighborPair {
  std::uint32_t i;
  std::uint32_t j;
  std::int32_t slot;
};

/// A wall local particle `particle` may touch before the next build.
struct WallCandidate {
  std::uint32_t wall;
  std::int32_t slot;
};

inline constexpr std::int32_t kNoSpring = -1;

/// The pairs are made anew at every list build (engine/large_page_allocator).
using PairVector = std::vector<NeighborPair, LargePageAllocator<NeighborPair>>;

/// The build positions are kept in single precision (12 bytes a particle, not 24): a
/// particle's distance from its rounded build position errs by at most this times |x|.
inline constexpr double kBuildPositionRounding = 0x1p-24;

/// Built from the cell grid at a build step (as LAMMPS' `neighbor SKIN bin` with
/// `neigh_modify check yes`): pairs of a local with a local or a ghost whose centres are closer
/// than r_i + r_j + skin, and per local the walls closer than r + skin/2. It stays valid while
/// no two particles have moved towards each other by more than the skin since the build, and
/// no particle has moved as far as its wall margin (the distance it would need to touch a wall
/// it has no candidate for; at least skin/2). LAMMPS asks that no particle move more than
/// skin/2; here the displacements are measured from a shift common to all, their centre, so
/// that a stream falling through a resting bed does not rebuild the list twice as often as
/// it must (docs/performance_history_17.md). Not every listed pair is tested every
/// step: the pairs are kept in gap tiers (kGapTiers), and a tier is evaluated from the first
/// step its pairs might touch, by the same argument, so that the pairs a skin apart are not
/// tested from the build on (docs/performance_history_19.md). Between builds the tangential
/// springs live in its slots: build() takes them from the owners' histories and
/// store_history() puts them back. A slot holds history_width Vec3s (the tangential spring,
/// then the rolling spring if the case has one), as the histories' entries do.
class NeighborList {
 public:
  explicit NeighborList(double skin_m, int history_width = 1)
      : skin_m_(skin_m), tier_gap_m_(skin_m / kGapTiers), width_(history_width) {}

  /// Builds the lists for the store's locals and ghosts (grid binned on all of them) and takes
  /// the store's history's springs as its slots (each pair gets its entry's), leaving the
  /// history empty. The pairs are in the order the cell grid meets them, tier by tier.
  void build(ParticleStore& p, CellGrid& grid, const WallIndex& wall_index,
             const std::vector<PolygonWall>& walls, double t_s);
  /// Writes the springs in use back into the histories of the locals that own them (the
  /// canonical state), replacing what the histories held. The list stays as it was (a
  /// checkpoint in mid-run).
  void store_history(ParticleStore& p) const;
  /// As store_history, but the slots themselves become the histories' springs, moved into
  /// place, so that the springs are never held twice; the list is empty until the next build.
  void hand_history_back(ParticleStore& p);

  /// The pairs' storage while the list is handed back (from hand_history_back to the next
  /// build, when it holds no pair and is kept only below a huge page): room another phase of
  /// the build may use for its transient buffers; empty while the list is built.
  std::span<std::byte> idle_storage();

  /// This rank's locals' displacements since the build, measured from the build positions
  /// rounded to single precision (kBuildPositionRounding |x| bounds the error; the wall margins
  /// allow for it).
  Displacements displacements(const ParticleStore& p) const;
  /// Whether the list may miss a contact, given every rank's displacements merged (each
  /// measured to within `rounding_m`): two particles may have moved towards each other by more
  /// than the skin, or a local may have reached its wall margin.
  bool outdated(const Displacements& all_ranks, double rounding_m) const;
  /// Moves the shift the displacements are measured from to the centre of the merged ones, for
  /// the next step's measure (every rank alike); the build makes it zero.
  void follow(const Displacements& all_ranks);
  /// Adds the pairs of the next gap tiers to the active ones once, given every rank's
  /// displacements merged, they might touch.
  void activate_tiers_if_due(const Displacements& all_ranks, double rounding_m);
  double skin_m() const { return skin_m_; }
  /// The reach a wall index for this list should have (WallIndex): a skin beyond the
  /// candidates' r + skin/2, so that a local far from the walls may move a skin and a half
  /// before its wall margin outdates the list, more than the spread test lets any particle move
  /// from the resting ones (a skin).
  static double wall_index_reach_m(double max_radius_m, double skin_m) {
    return max_radius_m + 1.5 * skin_m;
  }

  /// Gap tiers: a pair whose spheres' gap at the build was k skin / kGapTiers or more is in tier
  /// k (the last tier takes the rest); the pairs are stored tier after tier.
  static constexpr int kGapTiers = 16;
  /// The pairs the force loop evaluates: the first tier, and each later one from the first step
  /// its pairs might touch (activate_tiers_if_due).
  std::span<NeighborPair> active_pairs() {
    return std::span(pairs_).first(tier_end_[static_cast<std::size_t>(active_tiers_ - 1)]);
  }
  std::span<NeighborPair> pairs() { return pairs_; }
  std::span<const NeighborPair> pairs() const { return pairs_; }
  /// The locals that have a wall candidate, in increasing order.
  std::span<const std::uint32_t> near_walls() const { return near_walls_; }
  /// Wall candidates of local i.
  std::span<WallCandidate> walls_of(std::size_t i) {
    return {wall_candidates_.data() + wall_begin_[i], wall_begin_[i + 1] - wall_begin_[i]};
  }
  Vec3& spring(std::int32_t slot) { return springs_[first_of(slot)]; }
  /// The rolling spring of a slot (only with history width 2).
  Vec3& rolling_spring(std::int32_t slot) { return springs_[first_of(slot) + 1]; }
  int history_width() const { return width_; }
  /// A new zero spring's slot (for a contact that began since the build): one an ended contact
  /// gave back if there is one, so that the slots stay as many as the contacts at once.
  std::int32_t new_spring();
  /// Gives back the slot of a contact that ended (its pair or wall candidate holds it no more).
  void release_spring(std::int32_t slot) { free_slots_.push_back(slot); }

  /// Heap bytes held (capacity).
  std::size_t memory_bytes() const;
  std::int64_t builds() const { return builds_; }

 private:
  /// Calls f(a, b) for every pair closer than r_a + r_b + skin, not both ghosts.
  template <class F>
  void for_each_pair_in_reach(const ParticleStore& p, const CellGrid& grid, ReachFilter& filter,
                              F&& f) const;
  std::size_t first_of(std::int32_t slot) const {
    return static_cast<std::size_t>(slot) * static_cast<std::size_t>(width_);
  }
  void build_pairs(const ParticleStore& p, const CellGrid& grid);
  void build_walls(const ParticleStore& p, const CellGrid& grid, const WallIndex& wall_index,
                   const std::vector<PolygonWall>& walls, double t_s);
  /// The histories' entries as store_history lays them out (one run per owner, in key
  /// order): the counts, the partners, and the slot that holds each entry's springs.
  struct HistoryLayout {
    std::vector<std::uint32_t> counts;
    std::vector<PartnerKey> partners;
    std::vector<std::int32_t> slot_of_entry;
  };
  HistoryLayout history_layout(const ParticleStore& p) const;
  /// Entries the histories need room for when they hold `local_entries` of the locals: the
  /// ghosts' of the last build, which come back with the next ghost build, and a thirty-second
  /// for migrants and new contacts.
  std::size_t history_room(std::size_t local_entries) const {
    return local_entries + ghost_entries_ + local_entries / 32 + 64;
  }
  /// n ints in the pairs' storage, which is kept between builds but holds no pair between
  /// hand_history_back and build (or in `fallback` when it is too small).
  std::span<std::int32_t> scratch_from_pairs(std::size_t n, std::vector<std::int32_t>& fallback);
  /// The pairs' storage as bytes while it holds no pair (empty otherwise).
  std::span<std::byte> unused_pairs_storage();
  void adopt_springs(ContactHistory& h);
  /// Renumbers the slots in the order the force loop meets them; `scratch` is storage to use.
  void order_slots_as_list(std::vector<PartnerKey>& scratch);

  double skin_m_;
  double tier_gap_m_;  // the gap tiers' width, m
  int width_;
  bool built_ = false;
  std::int64_t builds_ = 0;
  std::size_t n_local_ = 0;
  PairVector pairs_;
  std::array<std::size_t, kGapTiers> tier_end_{};  // tier k ends at pairs_[tier_end_[k]]
  int active_tiers_ = 1;
  std::vector<std::uint32_t> wall_begin_;  // n_local + 1 offsets into wall_candidates_
  std::vector<WallCandidate> wall_candidates_;
  std::vector<std::uint32_t> near_walls_;  // the locals with a wall candidate
  std::vector<Vec3> springs_;              // width_ per slot
  std::vector<std::int32_t> free_slots_;   // slots of contacts that ended since the build
  std::size_t ghost_entries_ = 0;          // the ghosts' history entries at the last build
  std::size_t slots_at_build_ = 0;         // springs_.size() after the build
  std::size_t begun_ = 0;  // slots added between the last two builds (ended ones are reused)
  std::vector<Eigen::Vector3f> x_at_build_;  // locals' positions at the build, rounded
  // Per local, how far it may move from its build position before it could touch a wall it has
  // no candidate for, m (rounded down, less its build position's rounding).
  std::vector<float> wall_margin_m_;
  Vec3 shift_m_ = Vec3::Zero();  // the displacements are measured from it
  std::array<std::size_t, kGapTiers> pairs_at_last_build_{};  // by tier, for sizing the next
};

}  // namespace grainflow
