#include "engine/contact_history.hpp"

#include <algorithm>
#include <cstring>
#include <limits>
#include <stdexcept>
#include <string>

#include "engine/errors.hpp"

namespace grainflow {

namespace {
constexpr std::size_t kEntryBytes = sizeof(std::uint64_t) + sizeof(Vec3);
static_assert(sizeof(Vec3) == 3 * sizeof(double), "springs are copied as packed doubles");
}  // namespace

std::uint32_t ContactHistory::take_block() {
  std::uint32_t b = 0;
  if (!free_.empty()) {
    b = free_.back();
    free_.pop_back();
  } else {
    if (count_.size() >= std::numeric_limits<std::uint32_t>::max())
      throw RunError("contact history: too many particles for 32-bit block indices");
    b = static_cast<std::uint32_t>(count_.size());
    count_.push_back(0);
    marked_.push_back(0);
    partner_.resize(partner_.size() + kSlots, 0);
    spring_.resize(spring_.size() + kSlots, Vec3::Zero());
  }
  count_[b] = 0;
  marked_[b] = 0;
  return b;
}

void ContactHistory::resize(std::size_t n) {
  const std::size_t old = block_.size();
  // Freed last to first, so that particles appended next get their blocks back in order.
  for (std::size_t i = old; i > n; --i) free_.push_back(block_[i - 1]);
  block_.resize(n);
  for (std::size_t i = old; i < n; ++i) block_[i] = take_block();
}

Vec3& ContactHistory::spring(std::size_t i, std::uint64_t partner, std::uint64_t owner_id) {
  const std::uint32_t b = block_[i];
  const std::size_t base = std::size_t{b} * kSlots;
  const int n = count_[b];
  for (int k = 0; k < n; ++k) {
    if (partner_[base + k] == partner) {
      marked_[b] |= static_cast<std::uint16_t>(1u << k);
      return spring_[base + k];
    }
  }
  if (n == kSlots)
    throw RunError("particle " + std::to_string(owner_id) + " owns more than " +
                   std::to_string(kSlots) + " contacts at once (overlaps are far too large)");
  partner_[base + n] = partner;
  spring_[base + n] = Vec3::Zero();
  marked_[b] |= static_cast<std::uint16_t>(1u << n);
  count_[b] = static_cast<std::uint8_t>(n + 1);
  return spring_[base + n];
}

Vec3 ContactHistory::find(std::size_t i, std::uint64_t partner) const {
  const std::uint32_t b = block_[i];
  const std::size_t base = std::size_t{b} * kSlots;
  for (int k = 0; k < count_[b]; ++k)
    if (partner_[base + k] == partner) return spring_[base + k];
  return Vec3::Zero();
}

void ContactHistory::drop_unmarked(std::size_t n) {
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t b = block_[i];
    const std::size_t base = std::size_t{b} * kSlots;
    int kept = 0;
    for (int k = 0; k < count_[b]; ++k) {
      if (marked_[b] & (1u << k)) {
        partner_[base + kept] = partner_[base + k];
        spring_[base + kept] = spring_[base + k];
        ++kept;
      }
    }
    count_[b] = static_cast<std::uint8_t>(kept);
    marked_[b] = 0;
  }
}

void ContactHistory::copy_particle(std::size_t dst, const ContactHistory& from, std::size_t src) {
  if (&from == this && dst == src) return;
  set(dst, from.partners(src), from.springs(src));
}

void ContactHistory::set(std::size_t i, std::span<const std::uint64_t> partners,
                         std::span<const Vec3> springs) {
  if (partners.size() > kSlots || springs.size() != partners.size())
    throw RunError("contact history of one particle holds " + std::to_string(partners.size()) +
                   " entries; at most " + std::to_string(kSlots) + " fit");
  const std::size_t n = partners.size();
  const std::uint32_t b = block_[i];
  const auto base = static_cast<std::ptrdiff_t>(std::size_t{b} * kSlots);
  std::copy_n(partners.begin(), n, partner_.begin() + base);
  std::copy_n(springs.begin(), n, spring_.begin() + base);
  count_[b] = static_cast<std::uint8_t>(n);
  marked_[b] = 0;
}

void ContactHistory::remove(std::span<const std::uint8_t> keep) {
  if (keep.size() != block_.size())
    throw std::logic_error("ContactHistory::remove needs one flag per particle");
  std::size_t k = 0;
  for (std::size_t i = 0; i < keep.size(); ++i) {
    if (keep[i])
      block_[k++] = block_[i];
    else
      free_.push_back(block_[i]);
  }
  block_.resize(k);
}

std::size_t ContactHistory::packed_size(std::size_t i, bool particles_only) const {
  std::size_t n = static_cast<std::size_t>(count(i));
  if (particles_only) {
    n = 0;
    for (const std::uint64_t key : partners(i)) n += (key & kWallKeyBit) == 0;
  }
  return 1 + n * kEntryBytes;
}

std::size_t ContactHistory::pack(std::size_t i, std::byte* out, bool particles_only) const {
  const std::size_t base = this->base(i);
  const std::size_t n = static_cast<std::size_t>(count(i));
  std::byte* const keys = out + 1;
  std::size_t kept = n;
  if (!particles_only) {
    std::memcpy(keys, &partner_[base], n * sizeof(std::uint64_t));
    std::memcpy(keys + n * sizeof(std::uint64_t), spring_[base].data(), n * sizeof(Vec3));
  } else {
    kept = 0;
    for (std::size_t k = 0; k < n; ++k) kept += (partner_[base + k] & kWallKeyBit) == 0;
    std::byte* key_out = keys;
    std::byte* spring_out = keys + kept * sizeof(std::uint64_t);
    for (std::size_t k = 0; k < n; ++k) {
      if (partner_[base + k] & kWallKeyBit) continue;
      std::memcpy(key_out, &partner_[base + k], sizeof(std::uint64_t));
      std::memcpy(spring_out, spring_[base + k].data(), sizeof(Vec3));
      key_out += sizeof(std::uint64_t);
      spring_out += sizeof(Vec3);
    }
  }
  const auto count = static_cast<std::uint8_t>(kept);
  std::memcpy(out, &count, 1);
  return 1 + kept * kEntryBytes;
}

std::size_t ContactHistory::unpack(std::size_t i, const std::byte* in) {
  std::uint8_t count = 0;
  std::memcpy(&count, in, 1);
  if (count > kSlots)
    throw RunError("contact history message holds " + std::to_string(count) +
                   " entries for one particle; at most " + std::to_string(kSlots) + " fit");
  const std::uint32_t b = block_[i];
  const std::size_t base = std::size_t{b} * kSlots;
  const std::size_t n = count;
  std::memcpy(&partner_[base], in + 1, n * sizeof(std::uint64_t));
  std::memcpy(spring_[base].data(), in + 1 + n * sizeof(std::uint64_t), n * sizeof(Vec3));
  count_[b] = count;
  marked_[b] = 0;
  return 1 + n * kEntryBytes;
}

}  // namespace grainflow
