#pragma once
// Effective contact parameters of a pair of materials and the Rayleigh time-step bound.
#include <string>

#include "engine/case_config.hpp"

namespace grainflow {

/// Hertz–Mindlin parameters that depend only on the two materials (LIGGGHTS gran_model_hertz).
struct PairMaterial {
  double effective_youngs_pa = 0;  ///< E*: 1/E* = (1-nu_i^2)/E_i + (1-nu_j^2)/E_j
  double effective_shear_pa = 0;   ///< G*: 1/G* = 2(2-nu_i)(1+nu_i)/E_i + 2(2-nu_j)(1+nu_j)/E_j
  double restitution = 0;          ///< normal coefficient of restitution e of the pair
  double beta = 0;                 ///< ln e / sqrt(ln^2 e + pi^2); 0 for e = 1
  double friction = 0;             ///< Coulomb coefficient of the pair
  TangentialModel tangential = TangentialModel::kHistory;
  RollingModel rolling = RollingModel::kNone;
  double rolling_friction = 0;  ///< mu_r: the rolling torque is at most mu_r R* F_n
};

/// Combines two materials; friction and restitution of a pair are taken as the mean of the two,
/// the tangential model is the default (history).
PairMaterial combine(const MaterialConfig& a, const MaterialConfig& b);

/// The particle–particle pair of a case: materials.particle with itself, contacts.tangential.
PairMaterial particle_pair(const CaseConfig& config);

/// The particle–wall pair of a case: E* and G* from materials.particle and materials.wall;
/// e and mu from [contacts.particle_wall] where given, else the mean of the two materials'.
PairMaterial wall_pair(const CaseConfig& config);

/// The case-file name of a tangential model ("history", "mindlin_force", ...).
std::string tangential_model_name(TangentialModel model);

/// The case-file name of a rolling model ("none", "epsd2").
std::string rolling_model_name(RollingModel model);

/// One line per pair with the parameters the contact laws use (E*, G*, e, mu, beta, models, mu_r),
/// for `grainflow check`.
std::string describe_pairs(const CaseConfig& config);

/// Rayleigh time of a sphere of this radius: pi R sqrt(rho/G) / (0.1631 nu + 0.8766)
/// (Li, Xu, Thornton 2005; the bound LIGGGHTS' fix check/timestep/gran reports).
double rayleigh_time_s(double radius_m, const MaterialConfig& m);

/// Largest time step accepted without an explicit override, as a fraction of the Rayleigh time
/// of the smallest particle. Velocity Verlet: 0.2 (LIGGGHTS' check/timestep/gran warns above).
/// Gear5: 0.04, because its stability interval on a damped oscillator shrinks as the damping
/// rises (omega dt < 0.21 at the damping ratio 0.37 of a tangential mode at e = 0.5, against
/// 1.39 for Verlet); a dense bed at 0.075 T_R never came to rest and at 0.11 T_R blew up
/// (docs/theory.md, "Time step").
double max_time_step_rayleigh_fraction(IntegratorKind integrator);

}  // namespace grainflow
