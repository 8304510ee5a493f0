#pragma once
// The one declaration of every per-particle array: its name, its type and the traffic that
// carries it. Storage, messages, checkpoints and the checksum are all generated from it.
#include <cstdint>
#include <tuple>
#include <type_traits>
#include <vector>

#include "engine/particle_store.hpp"

namespace grainflow {

/// Which traffic carries a field (a bit set).
enum FieldUse : unsigned {
  kMigrate = 1u << 0,      ///< travels with a particle to its new owner
  kGhostBuild = 1u << 1,   ///< copied into a neighbour's ghost when ghosts are built
  kGhostUpdate = 1u << 2,  ///< refreshed in the ghost slots every step between builds
  kCheckpoint = 1u << 3,   ///< written to checkpoints (and covered by their checksum)
  kGearOnly = 1u << 4,     ///< only stored when the integrator is Gear's (empty otherwise)
};

/// One per-particle array of the store.
template <class T>
struct ParticleField {
  using value_type = T;
  const char* name;  ///< also the checkpoint dataset's name, particles/NAME
  std::vector<T> ParticleStore::*member;
  unsigned use;
  bool carried_by(unsigned traffic) const { return (use & traffic) != 0; }
};

/// The fields, in the order of messages, checkpoint datasets and the checksum. Contact
/// history is not here: its length varies per particle (engine/contact_history).
inline constexpr std::tuple kParticleFields{
    ParticleField<std::uint64_t>{"id", &ParticleStore::id, kMigrate | kGhostBuild | kCheckpoint},
    ParticleField<double>{"radius", &ParticleStore::radius, kMigrate | kGhostBuild | kCheckpoint},
    ParticleField<std::int32_t>{"layer", &ParticleStore::layer,
                                kMigrate | kGhostBuild | kCheckpoint},
    ParticleField<Vec3>{"x", &ParticleStore::x,
                        kMigrate | kGhostBuild | kGhostUpdate | kCheckpoint},
    ParticleField<Vec3>{"v", &ParticleStore::v,
                        kMigrate | kGhostBuild | kGhostUpdate | kCheckpoint},
    ParticleField<Vec3>{"a", &ParticleStore::a, kMigrate | kCheckpoint},
    ParticleField<Vec3>{"x3", &ParticleStore::x3, kMigrate | kCheckpoint | kGearOnly},
    ParticleField<Vec3>{"x4", &ParticleStore::x4, kMigrate | kCheckpoint | kGearOnly},
    ParticleField<Vec3>{"x5", &ParticleStore::x5, kMigrate | kCheckpoint | kGearOnly},
    ParticleField<Vec3>{"w", &ParticleStore::w,
                        kMigrate | kGhostBuild | kGhostUpdate | kCheckpoint},
    ParticleField<Vec3>{"dw", &ParticleStore::dw, kMigrate | kCheckpoint},
    ParticleField<Vec3>{"w3", &ParticleStore::w3, kMigrate | kCheckpoint | kGearOnly},
    ParticleField<Vec3>{"w4", &ParticleStore::w4, kMigrate | kCheckpoint | kGearOnly},
    ParticleField<Vec3>{"w5", &ParticleStore::w5, kMigrate | kCheckpoint | kGearOnly},
    ParticleField<Vec3>{"force", &ParticleStore::force, kGearOnly},
    ParticleField<Vec3>{"torque", &ParticleStore::torque, kGearOnly},
    ParticleField<std::int32_t>{"contacts", &ParticleStore::contacts, kMigrate},
};

/// Calls f(field) for every field, in table order.
template <class F>
constexpr void for_each_field(F&& f) {
  std::apply([&](const auto&... field) { (f(field), ...); }, kParticleFields);
}

/// Calls f(field) for the fields carried by any of the `traffic` bits, in table order.
template <class F>
constexpr void for_each_field(unsigned traffic, F&& f) {
  for_each_field([&](const auto& field) {
    if (field.carried_by(traffic)) f(field);
  });
}

/// Calls f(field, array) for every field carried by any of the `traffic` bits (kAllFields: every
/// field) that the store holds (the optional arrays only while it keeps them).
inline constexpr unsigned kAllFields = ~0u;
template <class Store, class F>
void for_each_stored(Store& s, unsigned traffic, F&& f) {
  for_each_field([&](const auto& field) {
    if ((traffic == kAllFields || field.carried_by(traffic)) && s.holds(field.use))
      f(field, s.*(field.member));
  });
}

/// A zero of a field's type (Eigen's default constructor leaves a vector uninitialised).
template <class T>
T zero_value() {
  if constexpr (std::is_same_v<T, Vec3>)
    return Vec3::Zero();
  else
    return T{};
}

/// Bytes one particle's fields of the given traffic take in a message (fixed-size types
/// only), for the arrays that store `s` holds.
inline std::size_t field_bytes(unsigned traffic, const ParticleStore& s) {
  std::size_t bytes = 0;
  for_each_stored(s, traffic, [&](const auto& field, const auto&) {
    bytes += sizeof(typename std::decay_t<decltype(field)>::value_type);
  });
  return bytes;
}

}  // namespace grainflow
