#include "engine/particle_store.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>

#include "engine/memory_usage.hpp"
#include "engine/particle_fields.hpp"
#include "engine/vector_growth.hpp"

namespace grainflow {

namespace {
// Kept runs [begin, end) of the locals after the first dropped one, in order.
using Runs = std::vector<std::pair<std::size_t, std::size_t>>;

// Slides the kept runs down to `first` (the first dropped index), preserving order; untouched
// below it. Runs are long when few particles leave, so this is a handful of block copies.
template <class T>
void compact(std::vector<T>& field, std::size_t first, const Runs& runs) {
  std::size_t dst = first;
  for (const auto& [begin, end] : runs) {
    std::copy(field.begin() + static_cast<std::ptrdiff_t>(begin),
              field.begin() + static_cast<std::ptrdiff_t>(end),
              field.begin() + static_cast<std::ptrdiff_t>(dst));
    dst += end - begin;
  }
}

// The permuted copy has room for `rows`. (Permuting in place, cycle by cycle, saves the copy's
// 24 B a particle, but made the next steps' pair loop 10 % slower at 100k spheres.)
template <class T>
void permute(std::vector<T>& field, std::span<const std::size_t> order, std::size_t rows) {
  std::vector<T> sorted;
  reserve_faulted_in(sorted, rows, order.size());
  for (std::size_t k = 0; k < order.size(); ++k) sorted.push_back(field[order[k]]);
  field.swap(sorted);
}

// The arrays of the fields a ghost carries hold the locals and the ghosts; the others (the
// integrator's state, the force sums, the contact counts) the locals only.
bool held_for_ghosts(unsigned field_use) {
  return (field_use & kGhostBuild) != 0;
}
}  // namespace

void ParticleStore::resize(std::size_t n_local, std::size_t n_total) {
  for_each_stored(*this, kAllFields, [&](const auto& field, auto& array) {
    const std::size_t n = held_for_ghosts(field.use) ? n_total : n_local;
    resize_with_spare(array, n, zero_value<typename std::decay_t<decltype(field)>::value_type>());
  });
  history.resize(n_total);
  n_local_ = n_local;
}

void ParticleStore::reserve(std::size_t n) {
  for_each_stored(*this, kAllFields, [&](const auto&, auto& array) { array.reserve(n); });
  history.reserve(n);
}

bool ParticleStore::holds(unsigned field_use) const {
  return gear_ || (field_use & kGearOnly) == 0;
}

void ParticleStore::set_gear_derivatives(bool on) {
  if (on == gear_) return;
  gear_ = on;
  set_optional(kGearOnly, on);
}

void ParticleStore::set_optional(unsigned field_use, bool on) {
  for_each_field([&](const auto& field) {
    if (!field.carried_by(field_use)) return;
    auto& array = this->*(field.member);
    if (on) {
      array.assign(held_for_ghosts(field.use) ? size() : n_local_,
                   zero_value<typename std::decay_t<decltype(field)>::value_type>());
    } else {
      array.clear();
      array.shrink_to_fit();
    }
  });
}

std::size_t ParticleStore::memory_bytes() const {
  std::size_t bytes = history.memory_bytes();
  for_each_stored(*this, kAllFields, [&](const auto& field, const auto& array) {
    bytes += array.capacity() * sizeof(typename std::decay_t<decltype(field)>::value_type);
  });
  return bytes;
}

void ParticleStore::add_local(const ParticleSpec& spec) {
  // Ghosts sit after the locals: appending a local would silently turn a ghost into one.
  if (n_ghost() != 0) throw std::logic_error("ParticleStore::add_local with ghosts present");
  // Contact histories key partners by id in 32 bits (the inputs refuse larger ids).
  if (spec.id > kMaxKeyedId)
    throw std::logic_error("particle id " + std::to_string(spec.id) +
                           " past the partner keys' range");
  set_density_kg_m3(spec.density_kg_m3);  // one for all: mass and inertia follow from r
  const std::size_t i = size();
  resize(i + 1, i + 1);
  id[i] = spec.id;
  radius[i] = spec.radius_m;
  layer[i] = spec.layer;
  x[i] = spec.position;
  v[i] = spec.velocity;
  w[i] = spec.angular_velocity;
  contacts[i] = 0;
}

void ParticleStore::set_density_kg_m3(double density_kg_m3) {
  if (!std::isnan(density_kg_m3_) && density_kg_m3 != density_kg_m3_)
    throw std::logic_error("ParticleStore: the store's particles already have another density");
  density_kg_m3_ = density_kg_m3;
  // As the masses were computed before they were derived: rho * 4 / 3 * pi * r * r * r.
  mass_per_cubed_radius_ = density_kg_m3 * 4.0 / 3.0 * std::numbers::pi;
}

void ParticleStore::clear_ghosts() {
  ghosts_at_last_clear_ = n_ghost();
  resize(n_local_, n_local_);
}

void ParticleStore::remove_locals(std::span<const std::uint8_t> keep) {
  if (keep.size() != n_local_ || n_ghost() != 0)
    throw std::logic_error("ParticleStore::remove_locals needs one flag per local and no ghosts");
  const std::size_t n = keep.size();
  const std::size_t first =
      static_cast<std::size_t>(std::find(keep.begin(), keep.end(), 0) - keep.begin());
  if (first == n) return;
  Runs runs;
  for (std::size_t i = first; i < n;) {
    while (i < n && !keep[i]) ++i;
    const std::size_t begin = i;
    while (i < n && keep[i]) ++i;
    if (i > begin) runs.emplace_back(begin, i);
  }
  // Field by field: each pass streams through one array.
  for_each_stored(*this, kAllFields,
                  [&](const auto&, auto& array) { compact(array, first, runs); });
  history.remove(keep);
  std::size_t k = first;
  for (const auto& [begin, end] : runs) k += end - begin;
  resize(k, k);
}

std::size_t ParticleStore::append_locals(std::size_t n) {
  if (n_ghost() != 0) throw std::logic_error("ParticleStore::append_locals with ghosts present");
  const std::size_t first = size();
  resize(first + n, first + n);
  return first;
}

std::size_t ParticleStore::append_ghosts(std::size_t n) {
  const std::size_t first = size();
  resize(n_local_, first + n);
  return first;
}

void ParticleStore::permute_locals(std::span<const std::size_t> order) {
  if (order.size() != n_local_ || n_ghost() != 0)
    throw std::logic_error(
        "ParticleStore::permute_locals needs a permutation of the locals and no ghosts");
  // Room for the locals and as many ghosts as the last build had, with the usual spare: the
  // ghosts appended right after must not reallocate every array, and the capacity that moved
  // planes left behind is not carried on.
  const std::size_t rows = with_spare(n_local_ + ghosts_at_last_clear_);
  for_each_stored(*this, kAllFields, [&](const auto& field, auto& array) {
    permute(array, order, held_for_ghosts(field.use) ? rows : with_spare(n_local_));
  });
  history.permute(order);
}

double ParticleStore::kinetic_energy_j() const {
  double e = 0;
  for (std::size_t i = 0; i < n_local_; ++i)
    e += 0.5 * (mass_kg(i) * v[i].squaredNorm() + inertia_kg_m2(i) * w[i].squaredNorm());
  return e;
}

}  // namespace grainflow
