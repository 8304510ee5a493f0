// Whether a checkpoint can continue under a case: the parameters it records and the check.
#include <array>
#include <bit>
#include <charconv>
#include <cstdint>
#include <string>

#include "engine/checkpoint.hpp"
#include "engine/errors.hpp"
#include "engine/material.hpp"

namespace grainflow {

const char* integrator_name(IntegratorKind k) {
  return k == IntegratorKind::kGear5 ? "gear5" : "velocity_verlet";
}

CheckpointParameters parameters_of(const CaseConfig& config) {
  CheckpointParameters p;
  p.time_step_s = config.time_step_s;
  p.integrator = config.integrator;
  p.particle_material = config.particle_material;
  p.wall_material = config.wall_material;
  p.gravity = config.gravity;
  p.domain_min = config.domain_min;
  p.domain_max = config.domain_max;
  p.tangential = config.contacts.tangential;
  const PairMaterial wall = wall_pair(config);
  p.wall_pair_restitution = wall.restitution;
  p.wall_pair_friction = wall.friction;
  p.rolling = config.contacts.rolling;
  p.rolling_friction = particle_pair(config).rolling_friction;
  p.wall_pair_rolling_friction = wall.rolling_friction;
  return p;
}

namespace {

std::string number_text(double x) {
  std::array<char, 32> buf{};
  const auto end = std::to_chars(buf.data(), buf.data() + buf.size(), x).ptr;
  return std::string(buf.data(), end);
}
std::string vector_text(const Vec3& v) {
  std::string s = "[";
  for (int k = 0; k < 3; ++k) {
    if (k) s += ", ";
    s += number_text(v[k]);
  }
  s += ']';
  return s;
}
bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}
bool same_bits(const Vec3& a, const Vec3& b) {
  return same_bits(a.x(), b.x()) && same_bits(a.y(), b.y()) && same_bits(a.z(), b.z());
}

}  // namespace

void require_compatible(const std::filesystem::path& path, const CheckpointMeta& meta,
                        const CaseConfig& config) {
  const CheckpointParameters& saved = meta.parameters;
  const CheckpointParameters now = parameters_of(config);
  const auto refuse = [&](const std::string& key, const std::string& saved_text,
                          const std::string& case_text, const std::string& unit) {
    const std::string u = unit.empty() ? "" : " " + unit;
    throw InputError(path.string() + ": checkpoint was written with " + key + " = " + saved_text +
                     u + "; the case has " + case_text + u);
  };
  const auto number = [&](const std::string& key, double a, double b, const std::string& unit) {
    if (!same_bits(a, b)) refuse(key, number_text(a), number_text(b), unit);
  };
  const auto vector = [&](const std::string& key, const Vec3& a, const Vec3& b,
                          const std::string& unit) {
    if (!same_bits(a, b)) refuse(key, vector_text(a), vector_text(b), unit);
  };
  const auto material = [&](const std::string& table, const MaterialConfig& a,
                            const MaterialConfig& b) {
    number(table + ".youngs_modulus", a.youngs_modulus_pa, b.youngs_modulus_pa, "Pa");
    number(table + ".poisson_ratio", a.poisson_ratio, b.poisson_ratio, "");
    number(table + ".density", a.density_kg_m3, b.density_kg_m3, "kg/m^3");
    number(table + ".restitution", a.restitution, b.restitution, "");
    number(table + ".friction", a.friction, b.friction, "");
  };

  // In the order of the case file.
  number("time.step", saved.time_step_s, now.time_step_s, "s");
  if (saved.integrator != now.integrator)
    refuse("time.integrator", std::string("\"") + integrator_name(saved.integrator) + "\"",
           std::string("\"") + integrator_name(now.integrator) + "\"", "");
  vector("domain.min", saved.domain_min, now.domain_min, "m");
  vector("domain.max", saved.domain_max, now.domain_max, "m");
  vector("physics.gravity", saved.gravity, now.gravity, "m/s^2");
  material("materials.particle", saved.particle_material, now.particle_material);
  material("materials.wall", saved.wall_material, now.wall_material);
  if (saved.tangential != now.tangential)
    refuse("contacts.tangential",
           std::string("\"") + tangential_model_name(saved.tangential) + "\"",
           std::string("\"") + tangential_model_name(now.tangential) + "\"", "");
  number("contacts.particle_wall.restitution", saved.wall_pair_restitution,
         now.wall_pair_restitution, "");
  number("contacts.particle_wall.friction", saved.wall_pair_friction, now.wall_pair_friction, "");
  if (saved.rolling != now.rolling)
    refuse("contacts.rolling", std::string("\"") + rolling_model_name(saved.rolling) + "\"",
           std::string("\"") + rolling_model_name(now.rolling) + "\"", "");
  number("contacts.rolling_friction", saved.rolling_friction, now.rolling_friction, "");
  number("contacts.particle_wall.rolling_friction", saved.wall_pair_rolling_friction,
         now.wall_pair_rolling_friction, "");
}

}  // namespace grainflow
