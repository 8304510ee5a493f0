// require_compatible: a checkpoint continues only under a case with the parameters it was
// written with, each refused by its key (bitwise, not approximately).
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "checkpoint_test_config.hpp"
#include "engine/checkpoint.hpp"
#include "engine/errors.hpp"

namespace grainflow {
namespace {

// ---------------------------------------------------------------------------------------------
// Compatibility with the case a restart continues (not collective).

class Compatibility : public ::testing::Test {
 protected:
  Compatibility() {
    config = testing::checkpoint_test_config(0);
    meta.parameters = parameters_of(config);
  }
  // The message require_compatible gives, or "" if it accepts.
  std::string refusal(const CaseConfig& c) const {
    try {
      require_compatible("run/filled.h5", meta, c);
      return "";
    } catch (const InputError& e) {
      return e.what();
    }
  }
  CaseConfig config;
  CheckpointMeta meta;
};

TEST_F(Compatibility, AcceptsTheSameCase) {
  EXPECT_EQ(refusal(config), "");
}

TEST_F(Compatibility, TimeStep) {
  CaseConfig c = config;
  c.time_step_s = 1e-5;
  EXPECT_EQ(refusal(c),
            "run/filled.h5: checkpoint was written with time.step = 3e-05 s; the case has 1e-05 s");
  c.time_step_s = std::nextafter(3e-5, 1.0);  // bitwise, not approximately
  EXPECT_NE(refusal(c).find("time.step = 3e-05 s"), std::string::npos) << refusal(c);
}

TEST_F(Compatibility, TangentialModelAndWallPair) {
  CaseConfig c = config;
  c.contacts.tangential = TangentialModel::kMindlinForce;
  EXPECT_EQ(refusal(c),
            "run/filled.h5: checkpoint was written with contacts.tangential = \"history\"; the "
            "case has \"mindlin_force\"");
  c = config;
  c.contacts.wall_friction = 0.1;
  EXPECT_NE(refusal(c).find("contacts.particle_wall.friction"), std::string::npos) << refusal(c);
}

TEST_F(Compatibility, Integrator) {
  CaseConfig c = config;
  c.integrator = IntegratorKind::kVelocityVerlet;
  EXPECT_EQ(refusal(c),
            "run/filled.h5: checkpoint was written with time.integrator = \"gear5\"; the case has "
            "\"velocity_verlet\"");
}

void expect_material_keys(const std::string& table, MaterialConfig CaseConfig::*material,
                          const CaseConfig& config,
                          const std::function<std::string(const CaseConfig&)>& refusal) {
  const std::vector<std::pair<std::string, double MaterialConfig::*>> keys = {
      {"youngs_modulus", &MaterialConfig::youngs_modulus_pa},
      {"poisson_ratio", &MaterialConfig::poisson_ratio},
      {"density", &MaterialConfig::density_kg_m3},
      {"restitution", &MaterialConfig::restitution},
      {"friction", &MaterialConfig::friction}};
  for (const auto& [key, field] : keys) {
    CaseConfig c = config;
    (c.*material).*field *= 1.5;
    const std::string m = refusal(c);
    EXPECT_NE(m.find("checkpoint was written with " + table + "." + key + " = "), std::string::npos)
        << m;
  }
}

TEST_F(Compatibility, ParticleMaterial) {
  expect_material_keys("materials.particle", &CaseConfig::particle_material, config,
                       [&](const CaseConfig& c) { return refusal(c); });
  CaseConfig c = config;
  c.particle_material.friction = 0.5;
  EXPECT_EQ(refusal(c),
            "run/filled.h5: checkpoint was written with materials.particle.friction = 0.4; the "
            "case has 0.5");
}

TEST_F(Compatibility, WallMaterial) {
  expect_material_keys("materials.wall", &CaseConfig::wall_material, config,
                       [&](const CaseConfig& c) { return refusal(c); });
  CaseConfig c = config;
  c.wall_material.youngs_modulus_pa = 1e6;
  EXPECT_EQ(refusal(c),
            "run/filled.h5: checkpoint was written with materials.wall.youngs_modulus = 2e+06 "
            "Pa; the case has 1e+06 Pa");
}

TEST_F(Compatibility, Gravity) {
  CaseConfig c = config;
  c.gravity.z() = -9.8;
  EXPECT_EQ(refusal(c),
            "run/filled.h5: checkpoint was written with physics.gravity = [0.125, -0.0625, -9.81] "
            "m/s^2; the case has [0.125, -0.0625, -9.8] m/s^2");
}

TEST_F(Compatibility, Domain) {
  CaseConfig c = config;
  c.domain_min.x() = -0.06;
  EXPECT_NE(refusal(c).find("domain.min = [-0.05, -0.06, -0] m; the case has [-0.06, -0.06, -0] m"),
            std::string::npos)
      << refusal(c);
  c = config;
  c.domain_max.z() = 0.45;
  EXPECT_NE(refusal(c).find("domain.max = [0.05, 0.06, 0.41] m; the case has [0.05, 0.06, 0.45] m"),
            std::string::npos)
      << refusal(c);
  c = config;
  c.domain_min.z() = 0.0;  // was -0.0: another number to a bitwise comparison
  EXPECT_NE(refusal(c).find("domain.min"), std::string::npos);
}

}  // namespace
}  // namespace grainflow
