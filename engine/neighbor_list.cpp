#include "engine/neighbor_list.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <span>
#include <stdexcept>
#include <type_traits>
#include <utility>

#include "engine/memory_usage.hpp"
#include "engine/vector_growth.hpp"

namespace grainflow {

namespace {
// Spare capacity kept when a list shrinks: rebuilding at about the same size must not
// reallocate, but a list that once grew must not hold twice its size for the rest of the run.
template <class T, class A>
void trim(std::vector<T, A>& v) {
  if (v.capacity() > v.size() + v.size() / 2 + 64) v.shrink_to_fit();
}

// Moves v's elements into storage with room for exactly `capacity` (at least its size).
template <class T, class A>
void reallocate(std::vector<T, A>& v, std::size_t capacity) {
  std::vector<T, A> moved;
  reserve_faulted_in(moved, capacity, v.size());
  moved.assign(v.begin(), v.end());
  v.swap(moved);
}

// The slot of owner's entry for partner: the history's springs are the slots (adopted).
std::int32_t slot_of(const ContactHistory& h, std::size_t owner, PartnerKey partner) {
  const std::int64_t e = h.find_entry(owner, partner);
  return e < 0 ? kNoSpring : static_cast<std::int32_t>(e);
}

// Whether an array of n pairs is kept from build to build: below a huge page it would fault
// back in page by page (about 10 us a 4 kB page on a paravirtualised VM); above it comes back
// as a few huge pages (LargePageAllocator), so it is freed rather than held beside the rest.
bool kept_between_builds(std::size_t n_pairs) {
  return n_pairs * sizeof(NeighborPair) < LargePageAllocator<NeighborPair>::kHugePageBytes;
}

// Empties the pairs with room for n: the old storage is freed before the new is taken, so that
// the two are never held at once (reserve alone would copy over, holding both). Storage kept
// between builds is made with a sixteenth to spare: a list that grows a little at every build
// (a slab filling as the hopper discharges into it) would otherwise be made anew, and fault in
// afresh, at each. The spare is not written, so it is not resident.
void clear_with_room(PairVector& pairs, std::size_t n) {
  pairs.clear();
  if (pairs.capacity() >= n) return;
  PairVector().swap(pairs);
  pairs.reserve(kept_between_builds(n) ? n + n / 16 : n);
}

// Moves each live slot s to slot dest[s] (an injection of the live slots; -1: not live), in
// place: cycle by cycle, each spring moved once, with one slot in hand.
void move_slots(std::vector<Vec3>& springs, std::span<std::int32_t> dest, std::size_t width) {
  std::array<Vec3, ContactHistory::kMaxWidth> carry;
  const auto slot = [&](std::size_t k) {
    return springs.begin() + static_cast<std::ptrdiff_t>(k * width);
  };
  const auto w = static_cast<std::ptrdiff_t>(width);
  for (std::size_t s = 0; s < dest.size(); ++s) {
    if (dest[s] < 0) continue;
    std::copy(slot(s), slot(s) + w, carry.begin());
    for (std::size_t cur = s;;) {
      const auto d = static_cast<std::size_t>(dest[cur]);
      dest[cur] = -1;
      std::swap_ranges(carry.begin(), carry.begin() + w, slot(d));
      if (dest[d] < 0) break;  // slot d was not live, or its spring has already moved on
      cur = d;
    }
  }
}

}  // namespace

std::int32_t NeighborList::new_spring() {
  const auto width = static_cast<std::ptrdiff_t>(width_);
  if (!free_slots_.empty()) {
    const std::int32_t slot = free_slots_.back();
    free_slots_.pop_back();
    const auto first = springs_.begin() + static_cast<std::ptrdiff_t>(first_of(slot));
    std::fill(first, first + width, Vec3::Zero());
    return slot;
  }
  const std::size_t slots = springs_.size() / static_cast<std::size_t>(width_);
  if (slots >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw std::length_error("NeighborList: more than 2^31 springs on one rank");
  // Past the room adopt_springs left, by an eighth: doubling would hold twice the springs.
  if (springs_.size() == springs_.capacity())
    springs_.reserve(springs_.size() + springs_.size() / 8 + 64 * static_cast<std::size_t>(width_));
  springs_.resize(springs_.size() + static_cast<std::size_t>(width_), Vec3::Zero());
  return static_cast<std::int32_t>(slots);
}

void NeighborList::build(ParticleStore& p, CellGrid& grid, const WallIndex& wall_index,
                         const std::vector<PolygonWall>& walls, double t_s) {
  if (p.size() > std::numeric_limits<std::uint32_t>::max())
    throw std::length_error("NeighborList: more than 2^32 particles on one rank");
  if (p.history.width() != width_)
    throw std::logic_error("NeighborList::build: the history's width is not the list's");
  n_local_ = p.n_local();
  if (built_) begun_ = springs_.size() - std::min(springs_.size(), slots_at_build_);
  // The last build's positions are not needed again: not held through this build's peak.
  std::vector<Eigen::Vector3f>().swap(x_at_build_);
  ghost_entries_ = 0;
  for (std::size_t i = n_local_; i < p.size(); ++i)
    ghost_entries_ += static_cast<std::size_t>(p.history.count(i));
  adopt_springs(p.history);
  grid.bin(p.x);
  build_pairs(p, grid);
  build_walls(p, grid, wall_index, walls, t_s);
  // The slots are the histories' springs; their partners go now, and the histories fill again
  // at store_history() or hand_history_back(). Memory peaks here (pairs, slots and partners).
  sample_memory_peak();
  std::vector<PartnerKey> scratch = p.history.take_partner_storage();
  order_slots_as_list(scratch);
  std::vector<PartnerKey>().swap(scratch);
  shift_m_.setZero();
  reserve_faulted_in(x_at_build_, n_local_, n_local_);
  x_at_build_.resize(n_local_);
  for (std::size_t i = 0; i < n_local_; ++i) x_at_build_[i] = p.x[i].cast<float>();
  slots_at_build_ = springs_.size();
  built_ = true;
  ++builds_;
}

template <class F>
void NeighborList::for_each_pair_in_reach(const ParticleStore& p, const CellGrid& grid,
                                          ReachFilter& filter, F&& f) const {
  const auto n_local = static_cast<std::uint32_t>(n_local_);
  grid.for_each_pair_in_reach(p.x, p.radius, filter,
                              [&](std::uint32_t a, std::uint32_t b, double d2) {
                                // two ghosts: their owners see the pair
                                if (a >= n_local && b >= n_local) return;
                                f(a, b, d2);
                              });
}

void NeighborList::build_pairs(const ParticleStore& p, const CellGrid& grid) {
  ReachFilter filter(grid.origin(), skin_m_);
  // A pair's gap tier: the number of tier gaps, below the last tier, that its spheres' gap
  // spans, measured as the reach test measures (d2 against a squared reach). Branch-free: the
  // tiers are nearly even.
  const auto tier_of = [&](std::uint32_t a, std::uint32_t b, double d2) {
    const double r_sum = p.radius[a] + p.radius[b];
    int t = 0;
    for (int k = 1; k < kGapTiers; ++k) {
      const double reach = r_sum + k * tier_gap_m_;
      t += d2 >= reach * reach;
    }
    return t;
  };
  std::array<std::size_t, kGapTiers> room = pairs_at_last_build_;
  if (std::accumulate(room.begin(), room.end(), std::size_t{0}) == 0) {
    // The first build counts first: growing by doubling would hold up to three times the
    // list at once, the peak of a run's memory.
    for_each_pair_in_reach(p, grid, filter, [&](std::uint32_t a, std::uint32_t b, double d2) {
      ++room[static_cast<std::size_t>(tier_of(a, b, d2))];
    });
  } else {
    // A list changes by a few percent between builds; a sixteenth to spare (the spare is all
    // the pairs hold beyond their need).
    for (std::size_t& r : room) r += r / 16 + 64;
  }
  // Each tier is filled into its own region, in the order the grid meets its pairs.
  std::array<std::size_t, kGapTiers + 1> region{};
  std::array<std::size_t, kGapTiers> end{}, missed{};
  const auto fill = [&] {
    for (int k = 0; k < kGapTiers; ++k) region[k + 1] = region[k] + room[k];
    clear_with_room(pairs_, region[kGapTiers]);
    fault_in_at_once(pairs_.data(), region[kGapTiers] * sizeof(NeighborPair));
    pairs_.resize(region[kGapTiers]);
    std::copy(region.begin(), region.end() - 1, end.begin());
    missed.fill(0);
    for_each_pair_in_reach(p, grid, filter, [&](std::uint32_t a, std::uint32_t b, double d2) {
      const auto t = static_cast<std::size_t>(tier_of(a, b, d2));
      if (end[t] == region[t + 1]) {
        ++missed[t];
        return;
      }
      const bool a_first = p.id[a] < p.id[b];
      pairs_[end[t]++] = {a_first ? a : b, a_first ? b : a, kNoSpring};
    });
    return std::accumulate(missed.begin(), missed.end(), std::size_t{0}) > 0;
  };
  while (fill())
    for (int k = 0; k < kGapTiers; ++k)
      room[k] += missed[k] + missed[k] / 16 + (missed[k] ? 64 : 0);
  sample_memory_peak();  // the pairs made, the filter's points still held
  filter = ReachFilter(grid.origin(), skin_m_);
  // The tiers one after the other, each still in the grid's order.
  std::size_t found = 0;
  for (int k = 0; k < kGapTiers; ++k) {
    const auto first = pairs_.begin() + static_cast<std::ptrdiff_t>(region[k]);
    if (region[k] != found)  // found < region[k]: a copy down
      std::copy(first, pairs_.begin() + static_cast<std::ptrdiff_t>(end[k]),
                pairs_.begin() + static_cast<std::ptrdiff_t>(found));
    pairs_at_last_build_[k] = end[k] - region[k];
    found += pairs_at_last_build_[k];
    tier_end_[k] = found;
  }
  pairs_.resize(found);
  trim(pairs_);
  active_tiers_ = 1;
  for (std::size_t k = 0; k < pairs_.size(); ++k) {
    NeighborPair& pair = pairs_[k];
    pair.slot = slot_of(p.history, pair.i, particle_key(p.id[pair.j]));
    // A pair of a later tier cannot have touched a step ago; if one did, all are evaluated.
    if (pair.slot != kNoSpring && k >= tier_end_[0]) active_tiers_ = kGapTiers;
  }
}

void NeighborList::order_slots_as_list(std::vector<PartnerKey>& scratch) {
  // The adopted slots are in the histories' order (by owner, then partner); the force loop
  // walks the pairs, then each local's walls, and reads every slot it meets: in that order the
  // slots stream through the cache, as the copied slots of the old list did.
  const auto width = static_cast<std::size_t>(width_);
  // The destinations live in the partners' storage, which is free now (the same size, the same
  // moment): not a fresh block that would fault in page by page. An int32 may be read and
  // written through the storage of the uint32 it shares its representation with.
  scratch.resize(springs_.size() / width);
  const std::span<std::int32_t> dest(reinterpret_cast<std::int32_t*>(scratch.data()),
                                     scratch.size());
  std::fill(dest.begin(), dest.end(), -1);
  std::int32_t next = 0;
  const auto renumber = [&](std::int32_t& slot) {
    if (slot == kNoSpring) return;
    dest[static_cast<std::size_t>(slot)] = next;
    slot = next++;
  };
  for (NeighborPair& pair : pairs_) renumber(pair.slot);
  for (WallCandidate& c : wall_candidates_) renumber(c.slot);
  move_slots(springs_, dest, width);
  springs_.resize(static_cast<std::size_t>(next) * width);  // the rest: springs no pair holds
  free_slots_.clear();
}

void NeighborList::adopt_springs(ContactHistory& h) {
  // Room for as many slots as were added since the last build (and a quarter more), so that
  // they do not grow in mid-run; ended contacts' slots are reused, so few are (at the first
  // build, or after a quiet spell, a thirty-second of the springs).
  const auto width = static_cast<std::size_t>(width_);
  const std::size_t held = h.entries() * width;  // in Vec3s, as springs_
  springs_ = h.release_springs();
  if (springs_.size() / width >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
    throw std::length_error("NeighborList: more than 2^31 springs on one rank");
  const std::size_t want = springs_.size() + std::max(begun_ + begun_ / 4, held / 32) + 64 * width;
  if (springs_.capacity() < want) {
    reallocate(springs_, want);
  }
}

void NeighborList::build_walls(const ParticleStore& p, const CellGrid& grid,
                               const WallIndex& wall_index, const std::vector<PolygonWall>& walls,
                               double t_s) {
  // Walls only ever vanish, so one absent now stays absent until the next build.
  resize_with_spare(wall_begin_, n_local_ + 1, 0);
  resize_with_spare(wall_margin_m_, n_local_, 0.0f);
  wall_candidates_.clear();
  near_walls_.clear();
  for (std::size_t i = 0; i < n_local_; ++i) {
    wall_begin_[i] = static_cast<std::uint32_t>(wall_candidates_.size());
    const double r = p.radius[i], reach = r + 0.5 * skin_m_;
    // Every wall the index does not list is farther than its reach.
    double margin = wall_index.reach_m() - r;
    if (!(margin >= 0.5 * skin_m_))
      throw std::logic_error("NeighborList::build: the wall index reaches less than r + skin/2");
    for (const std::uint32_t k : wall_index.near(grid.cell_index(p.x[i]))) {
      // The plane is never farther than the polygon: a wall beyond the margin is no candidate
      // either (the margin is at least skin/2).
      if (!walls[k].present_at(t_s) || std::abs(walls[k].plane_distance(p.x[i])) - r >= margin)
        continue;
      const double distance = walls[k].distance(p.x[i]);
      if (distance < reach)
        wall_candidates_.push_back({k, slot_of(p.history, i, wall_key(k))});
      else
        margin = std::min(margin, distance - r);
    }
    if (wall_candidates_.size() > wall_begin_[i])
      near_walls_.push_back(static_cast<std::uint32_t>(i));
    // Less the error of the rounded build position (kBuildPositionRounding |x|), rounded down.
    wall_margin_m_[i] = static_cast<float>((margin - kBuildPositionRounding * p.x[i].norm()) *
                                           (1 - std::ldexp(1.0, -20)));
  }
  wall_begin_[n_local_] = static_cast<std::uint32_t>(wall_candidates_.size());
  trim(wall_candidates_);
  trim(near_walls_);
}

NeighborList::HistoryLayout NeighborList::history_layout(const ParticleStore& p) const {
  if (p.n_local() != n_local_)
    throw std::logic_error("NeighborList::store_history: the locals changed since the build");
  // Springs grouped by owner (a counting sort), each owner's in increasing key order: the
  // history then does not depend on the order of the list.
  HistoryLayout h;
  h.counts = faulted_in_vector<std::uint32_t>(p.size());
  for (const NeighborPair& pair : pairs_)
    if (pair.slot != kNoSpring && pair.i < n_local_) ++h.counts[pair.i];
  for (const std::uint32_t i : near_walls_)
    for (std::uint32_t c = wall_begin_[i]; c < wall_begin_[i + 1]; ++c)
      h.counts[i] += wall_candidates_[c].slot != kNoSpring;
  // next[i] starts at owner i's first entry and ends at its last's successor, so that owner
  // i's entries are [next[i] - counts[i], next[i]) once all are put.
  std::vector<std::uint32_t> next = faulted_in_vector<std::uint32_t>(p.size());
  std::uint32_t total = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    next[i] = total;
    total += h.counts[i];
  }
  reserve_faulted_in(h.partners, history_room(total), total);
  h.partners.resize(total);
  h.slot_of_entry = faulted_in_vector<std::int32_t>(total);
  const auto put = [&](std::size_t i, PartnerKey key, std::int32_t slot) {
    const std::uint32_t e = next[i]++;
    h.partners[e] = key;
    h.slot_of_entry[e] = slot;
  };
  for (const NeighborPair& pair : pairs_)
    if (pair.slot != kNoSpring && pair.i < n_local_)
      put(pair.i, particle_key(p.id[pair.j]), pair.slot);
  for (const std::uint32_t i : near_walls_)
    for (std::uint32_t c = wall_begin_[i]; c < wall_begin_[i + 1]; ++c)
      if (wall_candidates_[c].slot != kNoSpring)
        put(i, wall_key(wall_candidates_[c].wall), wall_candidates_[c].slot);
  // Insertion sort by key: a particle owns a handful of contacts.
  for (std::size_t i = 0; i < n_local_; ++i) {
    const std::uint32_t first = next[i] - h.counts[i];
    for (std::uint32_t s = first + 1; s < next[i]; ++s)
      for (std::uint32_t u = s; u > first && h.partners[u] < h.partners[u - 1]; --u) {
        std::swap(h.partners[u], h.partners[u - 1]);
        std::swap(h.slot_of_entry[u], h.slot_of_entry[u - 1]);
      }
  }
  return h;
}

void NeighborList::store_history(ParticleStore& p) const {
  if (!built_) return;
  HistoryLayout h = history_layout(p);
  std::vector<Vec3> springs;
  springs.reserve(h.partners.capacity() * static_cast<std::size_t>(width_));
  for (const std::int32_t slot : h.slot_of_entry) {
    const auto first = springs_.begin() + static_cast<std::ptrdiff_t>(first_of(slot));
    springs.insert(springs.end(), first, first + width_);
  }
  p.history.assign(h.counts, std::move(h.partners), std::move(springs));
}

void NeighborList::hand_history_back(ParticleStore& p) {
  if (!built_) return;
  HistoryLayout h = history_layout(p);
  const auto width = static_cast<std::size_t>(width_);
  begun_ = springs_.size() - std::min(springs_.size(), slots_at_build_);
  // The pairs' storage holds the slots' destinations now. A block smaller than a huge page
  // faults back in page by page when made anew (about 10 us a 4 kB page on a paravirtualised
  // VM: 3 ms a build at 20k spheres), so the next build makes the pairs into it. A larger block
  // comes back as a few huge pages (LargePageAllocator), so it is freed once the springs have
  // moved: not held through migration and the ghost build, beside the histories.
  pairs_.clear();
  tier_end_.fill(0);
  std::vector<std::int32_t> own_dest;
  const std::span<std::int32_t> dest = scratch_from_pairs(springs_.size() / width, own_dest);
  std::fill(dest.begin(), dest.end(), -1);
  for (std::size_t e = 0; e < h.slot_of_entry.size(); ++e)
    dest[static_cast<std::size_t>(h.slot_of_entry[e])] = static_cast<std::int32_t>(e);
  std::vector<std::int32_t>().swap(h.slot_of_entry);
  move_slots(springs_, dest, width);
  if (!kept_between_builds(pairs_.capacity())) PairVector().swap(pairs_);
  sample_memory_peak();  // the other moment of the peak: the slots and the new partners
  springs_.resize(h.partners.size() * width);
  // The springs' storage goes to the histories and comes back at the next build: the room it
  // keeps is what they need until then, not what it once had (a checkpoint's read leaves a
  // quarter). The copy holds the springs twice, so the pairs' storage goes first (the next
  // build makes it anew, once), and the copy does not raise the peak.
  const std::size_t room = h.partners.capacity() * width;
  if (springs_.capacity() > room + room / 16) {
    PairVector().swap(pairs_);
    reallocate(springs_, room);
  }
  p.history.assign(h.counts, std::move(h.partners), std::move(springs_));
  springs_ = {};
  std::vector<std::int32_t>().swap(free_slots_);
  built_ = false;
}

std::span<std::int32_t> NeighborList::scratch_from_pairs(std::size_t n,
                                                         std::vector<std::int32_t>& fallback) {
  static_assert(std::is_trivially_destructible_v<NeighborPair> &&
                alignof(NeighborPair) >= alignof(std::int32_t));
  if (!pairs_.empty()) throw std::logic_error("NeighborList: scratch from pairs in use");
  const std::span<std::byte> room = unused_pairs_storage();
  if (room.size() < n * sizeof(std::int32_t)) {
    fallback.resize(n);
    return fallback;
  }
  // The storage holds no pair now: ints may live in it until the next build makes pairs there.
  auto* ints = reinterpret_cast<std::int32_t*>(static_cast<void*>(room.data()));
  std::uninitialized_fill_n(ints, n, 0);
  return {ints, n};
}

std::span<std::byte> NeighborList::unused_pairs_storage() {
  static_assert(std::is_trivially_destructible_v<NeighborPair>);
  if (!pairs_.empty()) return {};
  return {reinterpret_cast<std::byte*>(pairs_.data()), pairs_.capacity() * sizeof(NeighborPair)};
}

std::span<std::byte> NeighborList::idle_storage() {
  return built_ ? std::span<std::byte>() : unused_pairs_storage();
}

Displacements NeighborList::displacements(const ParticleStore& p) const {
  // A build that failed part way has no positions: as good as moved (the failure stops the run
  // at the next reduction anyway).
  if (x_at_build_.size() != n_local_ || wall_margin_m_.size() < n_local_) {
    Displacements d;
    d.spread2_m2 = std::numeric_limits<double>::infinity();
    return d;
  }
  return measure_displacements(std::span(p.x).first(n_local_), x_at_build_,
                               std::span(wall_margin_m_).first(n_local_), shift_m_);
}

bool NeighborList::outdated(const Displacements& all_ranks, double rounding_m) const {
  // Two particles i, j that were not listed were r_i + r_j + skin apart or more; they have come
  // closer by at most |d_i - d_j| <= |d_i - shift| + |d_j - shift|.
  const double half_skin = 0.5 * skin_m_ - rounding_m;
  return half_skin <= 0 || all_ranks.wall_excess_m2 > 0 ||
         !(all_ranks.spread2_m2 <= half_skin * half_skin);
}

void NeighborList::activate_tiers_if_due(const Displacements& all_ranks, double rounding_m) {
  // A pair of tier k had a gap of k tier_gap_m_ or more at the build; its spheres have come
  // closer by at most |d_i - d_j| <= |d_i - shift| + |d_j - shift| (outdated's argument).
  while (active_tiers_ < kGapTiers) {
    const double half_gap = 0.5 * active_tiers_ * tier_gap_m_ - rounding_m;
    if (half_gap > 0 && all_ranks.spread2_m2 < half_gap * half_gap) return;
    ++active_tiers_;
  }
}

void NeighborList::follow(const Displacements& all_ranks) {
  // The centre of the displacements' bounding box: the spread from it is at most half the
  // box's diagonal. With no local anywhere, the shift stays.
  const Vec3 lo = -all_ranks.neg_min_m, hi = all_ranks.max_m;
  if ((lo.array() <= hi.array()).all()) shift_m_ = 0.5 * (lo + hi);
}

std::size_t NeighborList::memory_bytes() const {
  return pairs_.capacity() * sizeof(NeighborPair) + wall_begin_.capacity() * sizeof(std::uint32_t) +
         wall_candidates_.capacity() * sizeof(WallCandidate) + springs_.capacity() * sizeof(Vec3) +
         near_walls_.capacity() * sizeof(std::uint32_t) +
         x_at_build_.capacity() * sizeof(Eigen::Vector3f) +
         wall_margin_m_.capacity() * sizeof(float) + free_slots_.capacity() * sizeof(std::int32_t);
}

}  // namespace grainflow
