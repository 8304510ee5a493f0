#include "engine/integrator.hpp"

namespace grainflow {

namespace {
constexpr double kC1 = 251.0 / 360.0, kC3 = 11.0 / 18.0, kC4 = 1.0 / 6.0, kC5 = 1.0 / 60.0;

// Taylor predictor of a value and its derivatives d1..d5 (d0 is the value; d0 may be null when
// the value itself is not tracked, as for the rotation angle).
void gear_predict(Vec3* d0, Vec3& d1, Vec3& d2, Vec3& d3, Vec3& d4, const Vec3& d5, double h) {
  const double h2 = h * h / 2, h3 = h2 * h / 3, h4 = h3 * h / 4, h5 = h4 * h / 5;
  if (d0) *d0 += h * d1 + h2 * d2 + h3 * d3 + h4 * d4 + h5 * d5;
  d1 += h * d2 + h2 * d3 + h3 * d4 + h4 * d5;
  d2 += h * d3 + h2 * d4 + h3 * d5;
  d3 += h * d4 + h2 * d5;
  d4 += h * d5;
}

// Corrector for the unscaled form: the scaled correction (h^2/2) * (d2_new - d2_pred), fed
// into each scaled derivative r_k = h^k/k! d_k with weight c_k.
void gear_correct(Vec3* d0, Vec3& d1, Vec3& d2, Vec3& d3, Vec3& d4, Vec3& d5, const Vec3& d2_new,
                  double c0, double h) {
  const Vec3 delta = d2_new - d2;
  if (d0) *d0 += (c0 * h * h / 2) * delta;
  d1 += (kC1 * h / 2) * delta;
  d2 = d2_new;
  d3 += (kC3 * 3 / h) * delta;
  d4 += (kC4 * 12 / (h * h)) * delta;
  d5 += (kC5 * 60 / (h * h * h)) * delta;
}
}  // namespace

void Integrator::initialise(ParticleStore& p) const {
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    p.a[i] = p.force_sums()[i] / p.mass_kg(i);  // in place without Gear's arrays
    p.dw[i] = p.torque_sums()[i] / p.inertia_kg_m2(i);
  }
}

void Gear5::predict(ParticleStore& p, double dt_s) const {
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    gear_predict(&p.x[i], p.v[i], p.a[i], p.x3[i], p.x4[i], p.x5[i], dt_s);
    gear_predict(nullptr, p.w[i], p.dw[i], p.w3[i], p.w4[i], p.w5[i], dt_s);
  }
}

void Gear5::correct(ParticleStore& p, double dt_s) const {
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    gear_correct(&p.x[i], p.v[i], p.a[i], p.x3[i], p.x4[i], p.x5[i], p.force[i] / p.mass_kg(i), c0_,
                 dt_s);
    gear_correct(nullptr, p.w[i], p.dw[i], p.w3[i], p.w4[i], p.w5[i],
                 p.torque[i] / p.inertia_kg_m2(i), c0_, dt_s);
  }
}

void VelocityVerlet::predict(ParticleStore& p, double dt_s) const {
  const double half_dt = 0.5 * dt_s;
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    p.v[i] += half_dt * p.a[i];
    p.x[i] += dt_s * p.v[i];
    p.w[i] += half_dt * p.dw[i];
  }
}

void VelocityVerlet::correct(ParticleStore& p, double dt_s) const {
  const double half_dt = 0.5 * dt_s;
  // The sums are a and dw themselves when the store keeps no Gear arrays: turned in place.
  const std::vector<Vec3>& force = p.force_sums();
  const std::vector<Vec3>& torque = p.torque_sums();
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    // One division a quantity, not one a component.
    p.a[i] = force[i] * (1.0 / p.mass_kg(i));
    p.v[i] += half_dt * p.a[i];
    p.dw[i] = torque[i] * (1.0 / p.inertia_kg_m2(i));
    p.w[i] += half_dt * p.dw[i];
  }
}

std::unique_ptr<Integrator> make_integrator(IntegratorKind kind, bool damped) {
  if (kind == IntegratorKind::kVelocityVerlet) return std::make_unique<VelocityVerlet>();
  return std::make_unique<Gear5>(damped ? Gear5::kC0VelocityForces : Gear5::kC0PositionForces);
}

}  // namespace grainflow
