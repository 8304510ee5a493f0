#include "engine/checkpoint_checksum.hpp"

#include <algorithm>
#include <bit>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>

#include "engine/particle_fields.hpp"

namespace grainflow::checkpoint_detail {

namespace {

std::uint64_t mix(std::uint64_t h, std::uint64_t word) {
  // splitmix64's finaliser: bijective, with every input bit reaching every output bit.
  std::uint64_t z = (h ^ word) + 0x9E3779B97F4A7C15ull;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}
std::uint64_t mix(std::uint64_t h, double d) {
  return mix(h, std::bit_cast<std::uint64_t>(d));
}
std::uint64_t mix(std::uint64_t h, const Vec3& v) {
  return mix(mix(mix(h, v.x()), v.y()), v.z());
}
std::uint64_t mix(std::uint64_t h, const std::string& s) {
  h = mix(h, static_cast<std::uint64_t>(s.size()));
  for (std::size_t i = 0; i < s.size(); i += 8) {
    std::uint64_t word = 0;
    std::memcpy(&word, s.data() + i, std::min<std::size_t>(8, s.size() - i));
    h = mix(h, word);
  }
  return h;
}

std::uint64_t mix(std::uint64_t h, std::uint32_t v) {
  return mix(h, static_cast<std::uint64_t>(v));
}
std::uint64_t mix(std::uint64_t h, std::int32_t v) {
  return mix(h, static_cast<std::uint32_t>(v));
}

std::uint64_t particle_hash(const ParticleStore& s, std::size_t i, int version,
                            std::span<const std::uint32_t> dropped_order_keys) {
  std::uint64_t h = 0x67726169'6e666c6full;  // "grainflo"
  for_each_field(kCheckpoint, [&](const auto& field) {
    using T = typename std::decay_t<decltype(field)>::value_type;
    if (s.holds(field.use))
      h = mix(h, (s.*(field.member))[i]);
    else if (field.carried_by(kGearOnly))
      h = mix(h, zero_value<T>());
    if (version <= kLastVersionWithStoredMass && std::string_view(field.name) == "radius")
      h = mix(mix(h, s.mass_kg(i)), s.inertia_kg_m2(i));
  });
  if (!dropped_order_keys.empty()) h = mix(h, dropped_order_keys[i]);
  h = mix(h, static_cast<std::uint64_t>(s.history.count(i)));
  for (const PartnerKey key : s.history.partners(i)) h = mix(h, stored_key(key));
  for (const Vec3& spring : s.history.springs(i)) h = mix(h, spring);
  return h;
}

}  // namespace

std::uint64_t meta_hash(const CheckpointMeta& m) {
  const CheckpointParameters& p = m.parameters;
  std::uint64_t h = 0x6d657461'64617461ull;  // "metadata"
  h = mix(h, m.case_name);
  h = mix(h, static_cast<std::uint64_t>(m.step));
  h = mix(h, m.time_s);
  h = mix(h, static_cast<std::uint64_t>(m.particle_count));
  h = mix(h, static_cast<std::uint64_t>(m.ranks));
  h = mix(h, std::uint64_t{m.settled_time_s.has_value()});
  if (m.settled_time_s) h = mix(h, *m.settled_time_s);
  h = mix(h, p.time_step_s);
  h = mix(h, std::uint64_t{p.integrator == IntegratorKind::kVelocityVerlet});
  for (const MaterialConfig* mat : {&p.particle_material, &p.wall_material}) {
    h = mix(h, mat->youngs_modulus_pa);
    h = mix(h, mat->poisson_ratio);
    h = mix(h, mat->density_kg_m3);
    h = mix(h, mat->restitution);
    h = mix(h, mat->friction);
  }
  h = mix(h, p.gravity);
  h = mix(h, p.domain_min);
  h = mix(h, p.domain_max);
  if (m.version >= kFirstVersionWithContactModel) {
    h = mix(h, static_cast<std::uint64_t>(p.tangential));
    h = mix(h, p.wall_pair_restitution);
    h = mix(h, p.wall_pair_friction);
  }
  if (m.version >= kFirstVersionWithRolling) {
    h = mix(h, static_cast<std::uint64_t>(p.rolling));
    h = mix(h, p.rolling_friction);
    h = mix(h, p.wall_pair_rolling_friction);
  }
  if (m.version >= kFirstVersionWithMaxRadius) h = mix(h, m.max_radius_m.value_or(0.0));
  return h;
}

std::uint64_t local_particle_hash(const ParticleStore& s, int version,
                                  std::span<const std::uint32_t> dropped_order_keys) {
  std::uint64_t sum = 0;
  for (std::size_t i = 0; i < s.n_local(); ++i)
    sum += particle_hash(s, i, version, dropped_order_keys);
  return sum;
}

}  // namespace grainflow::checkpoint_detail
