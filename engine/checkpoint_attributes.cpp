#include "engine/checkpoint_attributes.hpp"

#include <cmath>
#include <limits>
#include <string>

#include "engine/material.hpp"

namespace grainflow::checkpoint_detail {

using namespace hdf5;  // NOLINT: the attributes are written in the HDF5 layer

namespace {

// Attribute names of the materials, on the root group.
struct MaterialAttributes {
  const char* youngs_modulus;
  const char* poisson_ratio;
  const char* density;
  const char* restitution;
  const char* friction;
};
constexpr MaterialAttributes kParticleMaterial = {
    "particle_youngs_modulus_pa", "particle_poisson_ratio", "particle_density_kg_m3",
    "particle_restitution", "particle_friction"};
constexpr MaterialAttributes kWallMaterial = {"wall_youngs_modulus_pa", "wall_poisson_ratio",
                                              "wall_density_kg_m3", "wall_restitution",
                                              "wall_friction"};

void write_material(hid_t root, const MaterialAttributes& names, const MaterialConfig& m) {
  write_double(root, names.youngs_modulus, m.youngs_modulus_pa);
  write_double(root, names.poisson_ratio, m.poisson_ratio);
  write_double(root, names.density, m.density_kg_m3);
  write_double(root, names.restitution, m.restitution);
  write_double(root, names.friction, m.friction);
}
MaterialConfig read_material(const AttributeReader& r, const MaterialAttributes& names) {
  MaterialConfig m;
  m.youngs_modulus_pa = r.number(names.youngs_modulus);
  m.poisson_ratio = r.number(names.poisson_ratio);
  m.density_kg_m3 = r.number(names.density);
  m.restitution = r.number(names.restitution);
  m.friction = r.number(names.friction);
  return m;
}

TangentialModel read_tangential(const AttributeReader& r) {
  const std::string name = r.text("tangential_model");
  for (const TangentialModel m :
       {TangentialModel::kHistory, TangentialModel::kMindlinForce, TangentialModel::kMindlinRescale,
        TangentialModel::kMindlinRescaleForce})
    if (name == tangential_model_name(m)) return m;
  throw Refusal(std::string(kReading) + "attribute 'tangential_model' is '" + name +
                "', which names no tangential model");
}

RollingModel read_rolling(const AttributeReader& r) {
  const std::string name = r.text("rolling_model");
  for (const RollingModel m : {RollingModel::kNone, RollingModel::kEpsd2})
    if (name == rolling_model_name(m)) return m;
  throw Refusal(std::string(kReading) + "attribute 'rolling_model' is '" + name +
                "', which names no rolling model");
}

}  // namespace

void write_meta(hid_t root, const CheckpointMeta& m, std::uint64_t checksum) {
  write_string(root, "format", kFormat);
  write_int(root, "version", m.version, H5T_STD_I32LE);
  write_string(root, "case_name", m.case_name);
  write_int(root, "step", m.step, H5T_STD_I64LE);
  write_double(root, "time_s", m.time_s);
  write_int(root, "particle_count", m.particle_count, H5T_STD_I64LE);
  write_int(root, "ranks", m.ranks, H5T_STD_I32LE);
  if (m.settled_time_s) write_double(root, "settled_time_s", *m.settled_time_s);
  write_double(root, "max_radius_m", *m.max_radius_m);
  const CheckpointParameters& p = m.parameters;
  write_double(root, "time_step_s", p.time_step_s);
  write_string(root, "integrator", integrator_name(p.integrator));
  write_material(root, kParticleMaterial, p.particle_material);
  write_material(root, kWallMaterial, p.wall_material);
  write_vec3(root, "gravity_m_s2", p.gravity);
  write_vec3(root, "domain_min_m", p.domain_min);
  write_vec3(root, "domain_max_m", p.domain_max);
  write_string(root, "tangential_model", tangential_model_name(p.tangential));
  write_double(root, "wall_pair_restitution", p.wall_pair_restitution);
  write_double(root, "wall_pair_friction", p.wall_pair_friction);
  write_string(root, "rolling_model", rolling_model_name(p.rolling));
  write_double(root, "rolling_friction", p.rolling_friction);
  write_double(root, "wall_pair_rolling_friction", p.wall_pair_rolling_friction);
  write_uint64(root, "checksum", checksum);
}

CheckpointMeta read_meta(const AttributeReader& r, std::int64_t version) {
  CheckpointMeta m;
  m.case_name = r.text("case_name");
  m.step = r.integer("step");
  m.time_s = r.number("time_s");
  m.particle_count = r.integer("particle_count");
  const std::int64_t ranks = r.integer("ranks");
  if (ranks < 1 || ranks > std::numeric_limits<int>::max())
    throw Refusal(std::string(kReading) + "attribute 'ranks' is " + std::to_string(ranks));
  m.ranks = static_cast<int>(ranks);
  if (r.exists("settled_time_s")) m.settled_time_s = r.number("settled_time_s");
  if (version >= kFirstVersionWithMaxRadius) {
    m.max_radius_m = r.number("max_radius_m");
    if (!(*m.max_radius_m > 0) || !std::isfinite(*m.max_radius_m))
      throw Refusal(std::string(kReading) + "attribute 'max_radius_m' is " +
                    std::to_string(*m.max_radius_m) + ", expected a positive radius in m");
  }
  CheckpointParameters& p = m.parameters;
  p.time_step_s = r.number("time_step_s");
  const std::string integrator = r.text("integrator");
  if (integrator == "gear5")
    p.integrator = IntegratorKind::kGear5;
  else if (integrator == "velocity_verlet")
    p.integrator = IntegratorKind::kVelocityVerlet;
  else
    throw Refusal(std::string(kReading) + "attribute 'integrator' is '" + integrator +
                  "', expected 'gear5' or 'velocity_verlet'");
  p.particle_material = read_material(r, kParticleMaterial);
  p.wall_material = read_material(r, kWallMaterial);
  p.gravity = r.vec3("gravity_m_s2");
  p.domain_min = r.vec3("domain_min_m");
  p.domain_max = r.vec3("domain_max_m");
  if (version >= kFirstVersionWithContactModel) {
    p.tangential = read_tangential(r);
    p.wall_pair_restitution = r.number("wall_pair_restitution");
    p.wall_pair_friction = r.number("wall_pair_friction");
  } else {
    p.wall_pair_restitution = 0.5 * (p.particle_material.restitution + p.wall_material.restitution);
    p.wall_pair_friction = 0.5 * (p.particle_material.friction + p.wall_material.friction);
  }
  if (version >= kFirstVersionWithRolling) {
    p.rolling = read_rolling(r);
    p.rolling_friction = r.number("rolling_friction");
    p.wall_pair_rolling_friction = r.number("wall_pair_rolling_friction");
  }
  return m;
}

std::int64_t readable_version(const AttributeReader& attributes) {
  if (!attributes.exists("format"))
    throw Refusal("not a grainflow checkpoint (no 'format' attribute)");
  std::string format;
  try {
    format = attributes.text("format");
  } catch (const Refusal&) {
    throw Refusal("not a grainflow checkpoint (its 'format' is not text)");
  }
  if (format != kFormat) throw Refusal("not a grainflow checkpoint (format '" + format + "')");
  const std::int64_t version = attributes.integer("version");
  if (version < kOldestReadableCheckpointVersion || version > kCheckpointVersion)
    throw Refusal("checkpoint version " + std::to_string(version) +
                  ", this grainflow reads versions " +
                  std::to_string(kOldestReadableCheckpointVersion) + " to " +
                  std::to_string(kCheckpointVersion));
  return version;
}

}  // namespace grainflow::checkpoint_detail
