#include "engine/contact_history.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>
#include <utility>

#include "engine/errors.hpp"
#include "engine/vector_growth.hpp"

namespace grainflow {

namespace {
static_assert(sizeof(Vec3) == 3 * sizeof(double), "springs are copied as packed doubles");
}  // namespace

bool key_of_stored(std::uint64_t stored, PartnerKey& key) {
  const std::uint64_t value = stored & ~kStoredWallBit;
  if (value > kMaxKeyedId) return false;
  key = static_cast<PartnerKey>(value) | ((stored & kStoredWallBit) ? kWallKeyBit : 0);
  return true;
}

void ContactHistory::set_width(int width) {
  if (width == width_) return;
  if (width < 1 || width > kMaxWidth)
    throw std::logic_error("ContactHistory::set_width: width must be 1 or 2");
  if (live_ != 0 || !partner_.empty())
    throw std::logic_error("ContactHistory::set_width: entries exist");
  width_ = width;
}

void ContactHistory::resize(std::size_t n) {
  for (std::size_t i = n; i < count_.size(); ++i) live_ -= count_[i];
  resize_with_spare(start_, n, 0);
  resize_with_spare(count_, n, 0);
}

const Vec3* ContactHistory::find(std::size_t i, PartnerKey partner) const {
  const std::int64_t k = find_entry(i, partner);
  return k < 0 ? nullptr : &spring_[spring_index(static_cast<std::size_t>(k))];
}

std::int64_t ContactHistory::find_entry(std::size_t i, PartnerKey partner) const {
  const std::uint32_t s = start_[i];
  for (std::uint32_t k = s; k < s + count_[i]; ++k)
    if (partner_[k] == partner) return k;
  return -1;
}

std::vector<Vec3> ContactHistory::release_springs() {
  return std::exchange(spring_, {});
}

std::uint32_t ContactHistory::reserve_run(std::size_t i, std::size_t n) {
  if (n > static_cast<std::size_t>(kMaxEntries))
    throw RunError("a particle owns " + std::to_string(n) + " contacts at once; at most " +
                   std::to_string(kMaxEntries) + " fit (overlaps are far too large)");
  const std::size_t old = count_[i];
  live_ = live_ - old + n;
  // Shrinking or equal: in place. Growing: a new run at the end; the old one goes stale.
  if (n <= old) {
    count_[i] = static_cast<std::uint8_t>(n);
    return start_[i];
  }
  count_[i] = 0;
  if (partner_.size() > 2 * live_ + 1024) compact();
  if (partner_.size() + n > std::numeric_limits<std::uint32_t>::max())
    throw RunError("contact history: more than 4e9 entries on one rank");
  start_[i] = static_cast<std::uint32_t>(partner_.size());
  count_[i] = static_cast<std::uint8_t>(n);
  // By an eighth when full, not by doubling: these arrays are a large part of the memory.
  const std::size_t entries = partner_.size() + n;
  if (entries > partner_.capacity()) partner_.reserve(entries + entries / 8 + 64);
  if (spring_index(entries) > spring_.capacity())
    spring_.reserve(spring_index(entries + entries / 8 + 64));
  partner_.resize(entries);
  spring_.resize(spring_index(entries), Vec3::Zero());
  return start_[i];
}

void ContactHistory::compact() {
  std::vector<PartnerKey> partners;
  std::vector<Vec3> springs;
  partners.reserve(live_ + live_ / 4);
  springs.reserve(spring_index(live_ + live_ / 4));
  for (std::size_t i = 0; i < count_.size(); ++i) {
    const std::uint32_t s = start_[i];
    start_[i] = static_cast<std::uint32_t>(partners.size());
    partners.insert(partners.end(), partner_.begin() + s, partner_.begin() + s + count_[i]);
    const auto first = spring_.begin() + static_cast<std::ptrdiff_t>(spring_index(s));
    springs.insert(springs.end(), first,
                   first + static_cast<std::ptrdiff_t>(spring_index(count_[i])));
  }
  partner_.swap(partners);
  spring_.swap(springs);
}

void ContactHistory::set(std::size_t i, std::span<const PartnerKey> partners,
                         std::span<const Vec3> springs) {
  if (springs.size() != spring_index(partners.size()))
    throw std::logic_error("ContactHistory::set: not width() springs per partner");
  const std::uint32_t s = reserve_run(i, partners.size());
  std::copy(partners.begin(), partners.end(), partner_.begin() + s);
  std::copy(springs.begin(), springs.end(),
            spring_.begin() + static_cast<std::ptrdiff_t>(spring_index(s)));
}

void ContactHistory::copy_particle(std::size_t dst, const ContactHistory& from, std::size_t src) {
  if (&from == this && dst == src) return;
  if (from.width_ != width_)
    throw std::logic_error("ContactHistory::copy_particle: histories of different widths");
  // Copied out first: the source run may move when the destination's grows.
  const std::vector<PartnerKey> partners(from.partners(src).begin(), from.partners(src).end());
  const std::vector<Vec3> springs(from.springs(src).begin(), from.springs(src).end());
  set(dst, partners, springs);
}

void ContactHistory::clear_entries() {
  std::fill(count_.begin(), count_.end(), 0);
  std::fill(start_.begin(), start_.end(), 0);
  partner_.clear();
  partner_.shrink_to_fit();
  spring_.clear();
  spring_.shrink_to_fit();
  live_ = 0;
}

std::vector<PartnerKey> ContactHistory::take_partner_storage() {
  std::vector<PartnerKey> storage = std::exchange(partner_, {});
  storage.clear();
  clear_entries();
  return storage;
}

// Empties the history and lays out counts[i] entries per particle, contiguous in particle
// order; returns the total.
std::size_t ContactHistory::set_runs(std::span<const std::uint32_t> counts) {
  if (counts.size() != count_.size())
    throw std::logic_error("ContactHistory: one count per particle needed");
  clear_entries();
  std::size_t total = 0;
  for (std::size_t i = 0; i < counts.size(); ++i) {
    if (counts[i] > static_cast<std::uint32_t>(kMaxEntries))
      throw RunError("a particle owns " + std::to_string(counts[i]) +
                     " contacts at once; at most " + std::to_string(kMaxEntries) + " fit");
    start_[i] = static_cast<std::uint32_t>(total);
    count_[i] = static_cast<std::uint8_t>(counts[i]);
    total += counts[i];
  }
  live_ = total;
  return total;
}

void ContactHistory::assign_counts(std::span<const std::uint32_t> counts) {
  const std::size_t total = set_runs(counts);
  // Room for the histories that migrants and ghosts bring before the next build, so that the
  // flat arrays do not double.
  partner_.reserve(total + total / 4 + 64);
  spring_.reserve(spring_index(total + total / 4 + 64));
  partner_.assign(total, 0);
  spring_.assign(spring_index(total), Vec3::Zero());
}

void ContactHistory::assign(std::span<const std::uint32_t> counts,
                            std::vector<PartnerKey>&& partners, std::vector<Vec3>&& springs) {
  const std::size_t total = set_runs(counts);
  if (partners.size() != total || springs.size() != spring_index(total))
    throw std::logic_error("ContactHistory::assign: not one partner and width() springs an entry");
  partner_ = std::move(partners);
  spring_ = std::move(springs);
}

void ContactHistory::remove(std::span<const std::uint8_t> keep) {
  if (keep.size() != count_.size())
    throw std::logic_error("ContactHistory::remove needs one flag per particle");
  std::size_t k = 0;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (keep[i]) {
      start_[k] = start_[i];
      count_[k++] = count_[i];
    } else {
      live_ -= count_[i];
    }
  }
  start_.resize(k);
  count_.resize(k);
}

void ContactHistory::permute(std::span<const std::size_t> order) {
  if (order.size() != count_.size())
    throw std::logic_error("ContactHistory::permute needs one index per particle");
  std::vector<std::uint32_t> start(order.size());
  std::vector<std::uint8_t> count(order.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    start[k] = start_[order[k]];
    count[k] = count_[order[k]];
  }
  start_.swap(start);
  count_.swap(count);
}

std::size_t ContactHistory::packed_size(std::size_t i, bool particles_only) const {
  std::size_t n = static_cast<std::size_t>(count(i));
  if (particles_only) {
    n = 0;
    for (const PartnerKey key : partners(i)) n += (key & kWallKeyBit) == 0;
  }
  return 1 + n * entry_bytes();
}

std::size_t ContactHistory::pack(std::size_t i, std::byte* out, bool particles_only) const {
  const auto keys = partners(i);
  const auto values = springs(i);
  std::byte* key_out = out + 1;
  std::size_t kept = 0;
  for (std::size_t k = 0; k < keys.size(); ++k) kept += !particles_only || !(keys[k] & kWallKeyBit);
  std::byte* spring_out = key_out + kept * sizeof(PartnerKey);
  const std::size_t spring_bytes = spring_index(sizeof(Vec3));
  for (std::size_t k = 0; k < keys.size(); ++k) {
    if (particles_only && (keys[k] & kWallKeyBit)) continue;
    std::memcpy(key_out, &keys[k], sizeof(PartnerKey));
    std::memcpy(spring_out, values[spring_index(k)].data(), spring_bytes);
    key_out += sizeof(PartnerKey);
    spring_out += spring_bytes;
  }
  const auto count = static_cast<std::uint8_t>(kept);
  std::memcpy(out, &count, 1);
  return 1 + kept * entry_bytes();
}

std::size_t ContactHistory::unpack(std::size_t i, const std::byte* in) {
  std::uint8_t count = 0;
  std::memcpy(&count, in, 1);
  const std::uint32_t s = reserve_run(i, count);
  const std::size_t n = count;
  if (n == 0) return 1;
  std::memcpy(&partner_[s], in + 1, n * sizeof(PartnerKey));
  std::memcpy(spring_[spring_index(s)].data(), in + 1 + n * sizeof(PartnerKey),
              spring_index(n) * sizeof(Vec3));
  return 1 + n * entry_bytes();
}

std::size_t ContactHistory::memory_bytes() const {
  return start_.capacity() * sizeof(std::uint32_t) + count_.capacity() +
         partner_.capacity() * sizeof(PartnerKey) + spring_.capacity() * sizeof(Vec3);
}

}  // namespace grainflow
