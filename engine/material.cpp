#include "engine/material.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace grainflow {

namespace {
double damping_beta(double restitution) {
  const double log_e = std::log(restitution);
  return log_e / std::sqrt(log_e * log_e + std::numbers::pi * std::numbers::pi);
}
}  // namespace

PairMaterial combine(const MaterialConfig& a, const MaterialConfig& b) {
  PairMaterial p;
  p.effective_youngs_pa = 1.0 / ((1 - a.poisson_ratio * a.poisson_ratio) / a.youngs_modulus_pa +
                                 (1 - b.poisson_ratio * b.poisson_ratio) / b.youngs_modulus_pa);
  p.effective_shear_pa =
      1.0 / (2 * (2 - a.poisson_ratio) * (1 + a.poisson_ratio) / a.youngs_modulus_pa +
             2 * (2 - b.poisson_ratio) * (1 + b.poisson_ratio) / b.youngs_modulus_pa);
  p.restitution = 0.5 * (a.restitution + b.restitution);
  p.beta = damping_beta(p.restitution);
  p.friction = 0.5 * (a.friction + b.friction);
  return p;
}

PairMaterial particle_pair(const CaseConfig& config) {
  PairMaterial p = combine(config.particle_material, config.particle_material);
  p.tangential = config.contacts.tangential;
  p.rolling = config.contacts.rolling;
  p.rolling_friction = config.contacts.rolling_friction;
  return p;
}

PairMaterial wall_pair(const CaseConfig& config) {
  PairMaterial p = combine(config.particle_material, config.wall_material);
  if (config.contacts.wall_restitution) {
    p.restitution = *config.contacts.wall_restitution;
    p.beta = damping_beta(p.restitution);
  }
  if (config.contacts.wall_friction) p.friction = *config.contacts.wall_friction;
  p.tangential = config.contacts.tangential;
  p.rolling = config.contacts.rolling;
  p.rolling_friction =
      config.contacts.wall_rolling_friction.value_or(config.contacts.rolling_friction);
  return p;
}

std::string tangential_model_name(TangentialModel model) {
  switch (model) {
    case TangentialModel::kHistory:
      return "history";
    case TangentialModel::kMindlinForce:
      return "mindlin_force";
    case TangentialModel::kMindlinRescale:
      return "mindlin_rescale";
    case TangentialModel::kMindlinRescaleForce:
      return "mindlin_rescale_force";
  }
  return "unknown";
}

std::string rolling_model_name(RollingModel model) {
  return model == RollingModel::kEpsd2 ? "epsd2" : "none";
}

std::string describe_pairs(const CaseConfig& config) {
  const auto line = [](const char* name, const PairMaterial& p) {
    std::array<char, 384> buf{};
    std::snprintf(buf.data(), buf.size(),
                  "%s: E* = %.6g Pa, G* = %.6g Pa, e = %.6g, mu = %.6g, beta = %.6g, "
                  "tangential = %s, rolling = %s",
                  name, p.effective_youngs_pa, p.effective_shear_pa, p.restitution, p.friction,
                  p.beta, tangential_model_name(p.tangential).c_str(),
                  rolling_model_name(p.rolling).c_str());
    std::string text(buf.data());
    if (p.rolling == RollingModel::kEpsd2) {
      std::snprintf(buf.data(), buf.size(), ", mu_r = %.6g (k_r = k_t R*^2, |M_r| <= mu_r R* F_n)",
                    p.rolling_friction);
      text += buf.data();
    }
    return text + "\n";
  };
  const char* wall_source = config.contacts.wall_restitution || config.contacts.wall_friction
                                ? "particle-wall ([contacts.particle_wall]; a key left out is the "
                                  "mean of the materials)"
                                : "particle-wall (e, mu: mean of materials.particle and .wall)";
  return line("particle-particle", particle_pair(config)) + line(wall_source, wall_pair(config));
}

double rayleigh_time_s(double radius_m, const MaterialConfig& m) {
  const double shear_modulus = m.youngs_modulus_pa / (2 * (1 + m.poisson_ratio));
  return std::numbers::pi * radius_m * std::sqrt(m.density_kg_m3 / shear_modulus) /
         (0.1631 * m.poisson_ratio + 0.8766);
}

double max_time_step_rayleigh_fraction(IntegratorKind integrator) {
  return integrator == IntegratorKind::kGear5 ? 0.04 : 0.2;
}

}  // namespace grainflow
