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

// The store's arrays as raw pointers, held in registers: through the vectors, each store would
// make the compiler load their data pointers again.
struct GearArrays {
  explicit GearArrays(ParticleStore& p)
      : x(p.x.data()),
        v(p.v.data()),
        a(p.a.data()),
        x3(p.x3.data()),
        x4(p.x4.data()),
        x5(p.x5.data()),
        w(p.w.data()),
        dw(p.dw.data()),
        w3(p.w3.data()),
        w4(p.w4.data()),
        w5(p.w5.data()) {}
  Vec3 *x, *v, *a, *x3, *x4, *x5, *w, *dw, *w3, *w4, *w5;
};
}  // namespace

void Integrator::initialise(ParticleStore& p) const {
  for (std::size_t i = 0; i < p.n_local(); ++i) {
    p.a[i] = p.force_sums()[i] / p.mass_kg(i);  // in place without Gear's arrays
    p.dw[i] = p.torque_sums()[i] / p.inertia_kg_m2(i);
  }
}

void Gear5::predict(ParticleStore& p, double dt_s) const {
  const GearArrays g(p);
  const std::size_t n = p.n_local();
  for (std::size_t i = 0; i < n; ++i) {
    gear_predict(&g.x[i], g.v[i], g.a[i], g.x3[i], g.x4[i], g.x5[i], dt_s);
    gear_predict(nullptr, g.w[i], g.dw[i], g.w3[i], g.w4[i], g.w5[i], dt_s);
  }
}

void Gear5::correct(ParticleStore& p, double dt_s) const {
  const GearArrays g(p);
  const Vec3 *const force = p.force.data(), *const torque = p.torque.data();
  const double* const radius = p.radius.data();
  const double mass_per_cubed_radius = p.mass_per_cubed_radius();
  const std::size_t n = p.n_local();
  for (std::size_t i = 0; i < n; ++i) {
    const double r = radius[i], mass_kg = sphere_mass_kg(mass_per_cubed_radius, r);
    gear_correct(&g.x[i], g.v[i], g.a[i], g.x3[i], g.x4[i], g.x5[i], force[i] / mass_kg, c0_, dt_s);
    gear_correct(nullptr, g.w[i], g.dw[i], g.w3[i], g.w4[i], g.w5[i],
                 torque[i] / sphere_inertia_kg_m2(mass_kg, r), c0_, dt_s);
  }
}

void VelocityVerlet::predict(ParticleStore& p, double dt_s) const {
  const double half_dt = 0.5 * dt_s;
  // Raw pointers, held in registers: through the vectors, each store would make the compiler
  // load their data pointers again.
  Vec3 *const x = p.x.data(), *const v = p.v.data(), *const w = p.w.data();
  const Vec3 *const a = p.a.data(), *const dw = p.dw.data();
  const std::size_t n = p.n_local();
  for (std::size_t i = 0; i < n; ++i) {
    v[i] += half_dt * a[i];
    x[i] += dt_s * v[i];
    w[i] += half_dt * dw[i];
  }
}

void VelocityVerlet::correct(ParticleStore& p, double dt_s) const {
  const double half_dt = 0.5 * dt_s;
  // The sums are a and dw themselves when the store keeps no Gear arrays: turned in place.
  const Vec3 *const force = p.force_sums().data(), *const torque = p.torque_sums().data();
  Vec3 *const a = p.a.data(), *const v = p.v.data(), *const dw = p.dw.data(), *const w = p.w.data();
  const double* const radius = p.radius.data();
  const double mass_per_cubed_radius = p.mass_per_cubed_radius();
  const std::size_t n = p.n_local();
  for (std::size_t i = 0; i < n; ++i) {
    // One division a quantity, not one a component.
    const double r = radius[i], mass_kg = sphere_mass_kg(mass_per_cubed_radius, r);
    a[i] = force[i] * (1.0 / mass_kg);
    v[i] += half_dt * a[i];
    dw[i] = torque[i] * (1.0 / sphere_inertia_kg_m2(mass_kg, r));
    w[i] += half_dt * dw[i];
  }
}

std::unique_ptr<Integrator> make_integrator(IntegratorKind kind, bool damped) {
  if (kind == IntegratorKind::kVelocityVerlet) return std::make_unique<VelocityVerlet>();
  return std::make_unique<Gear5>(damped ? Gear5::kC0VelocityForces : Gear5::kC0PositionForces);
}

}  // namespace grainflow
