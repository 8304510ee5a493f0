// Convergence of the time integrators on problems with exact solutions. The tests drive the
// Integrator interface directly: one particle in a ParticleStore, the force (or torque) set
// between predict and correct from the predicted state, as the contact code does.
//
// What theory says, and what these tests measured (tables printed when run):
// - Velocity Verlet: global order 2 for position-only forces. The engine's forces see the
//   half-step velocity, so with velocity-dependent forces it is first order (measured 1.00).
// - Gear's six-value predictor-corrector (Allen & Tildesley 1987, app. E; Gear 1971): the
//   predictor is exact for quintics, so with consistent starting values the global error is
//   O(dt^5). Measured: c0 = 3/16 gives 5.0 for position forces and for damped forces;
//   c0 = 3/20 gives 6.0 for position-only forces (exactly 3/20 cancels the dt^5 term: the
//   other values tried, 0.17, 3/16 and 0.2, give 5; a circular Kepler orbit, nonlinear,
//   gave 6.3-6.7 before the asymptotic range) and 5.0 for damped forces. Rotation (a first-order
//   equation for omega; the engine's coefficients reduce exactly to Gear's 5-value first-order set
//   251/720, 1, 11/12, 1/3, 1/24) shows 5.0.
// - The engine starts Gear with x3 = x4 = x5 = 0 (Integrator::initialise sets only a). When the
//   true jerk is not zero, that O(1) error in the higher derivatives leaves a permanent O(dt^2)
//   error: measured order 2.0, error ~12x below Verlet's rather than ~4e6x. DEM runs start
//   out of contact (zero jerk is then exact), so this only matters for starts in contact.
#include "engine/integrator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>
#include <string>
#include <vector>

#include "engine/particle_store.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

using grainflow::testing::sphere;

// Exact solution of x'' = -omega^2 x - 2 zeta omega x' (3-D, underdamped, zeta < 1).
struct Oscillator {
  double omega;  // natural angular frequency, rad/s
  double zeta;   // damping ratio
  Vec3 x0, v0;

  // d^k x / dt^k at t, k >= 0. x(t) = e^{-a t} (A cos(wd t) + B sin(wd t)) is the real part of
  // (A - iB) e^{s t} with s = -a + i wd, so the k-th derivative multiplies by s^k.
  Vec3 derivative(int k, double t) const {
    const double a = zeta * omega, wd = omega * std::sqrt(1 - zeta * zeta);
    const Vec3 A = x0, B = (v0 + a * x0) / wd;
    double re = 1, im = 0;  // s^k
    for (int j = 0; j < k; ++j) {
      const double next_re = -a * re - wd * im, next_im = -a * im + wd * re;
      re = next_re;
      im = next_im;
    }
    const double e = std::exp(-a * t), c = std::cos(wd * t), s = std::sin(wd * t);
    return A * (e * (re * c - im * s)) + B * (e * (re * s + im * c));
  }
};

// How Gear's higher derivatives start: as the engine does (zero), or from the exact solution.
enum class Start { kEngine, kExact };

// Integrates the oscillator over [0, t_end] in n steps; returns the dimensionless state error
// max(|x - x_exact| / |x0|, |v - v_exact| / (omega |x0|)).
double oscillator_error(const Integrator& integrator, const Oscillator& osc, double t_end, int n,
                        Start start) {
  ParticleStore p;
  p.add_local(sphere(1, 1.0e-3, osc.x0, osc.v0));
  const double m = p.mass_kg(0);
  const double k = m * osc.omega * osc.omega, c = 2 * m * osc.zeta * osc.omega;
  const auto set_force = [&] { p.force_sums()[0] = -k * p.x[0] - c * p.v[0]; };
  set_force();
  integrator.initialise(p);
  if (start == Start::kExact) {
    p.x3[0] = osc.derivative(3, 0);
    p.x4[0] = osc.derivative(4, 0);
    p.x5[0] = osc.derivative(5, 0);
  }
  const double dt = t_end / n;
  for (int s = 0; s < n; ++s) {
    integrator.predict(p, dt);
    set_force();
    integrator.correct(p, dt);
  }
  const double scale = osc.x0.norm();
  return std::max((p.x[0] - osc.derivative(0, t_end)).norm() / scale,
                  (p.v[0] - osc.derivative(1, t_end)).norm() / (osc.omega * scale));
}

// Rotation under torque T = I (alpha - lambda omega): omega(t) = omega_inf + (omega0 - omega_inf)
// e^{-lambda t} with omega_inf = alpha / lambda; lambda = 0 is constant torque,
// omega(t) = omega0 + alpha t. Returns |omega - omega_exact| / |omega0|.
double rotation_error(const Integrator& integrator, const Vec3& w0, const Vec3& alpha,
                      double lambda, double t_end, int n, Start start) {
  ParticleStore p;
  p.add_local(sphere(1, 1.0e-3, Vec3::Zero(), Vec3::Zero(), w0));
  const double inertia = p.inertia_kg_m2(0);
  const auto set_torque = [&] { p.torque_sums()[0] = inertia * (alpha - lambda * p.w[0]); };
  set_torque();
  integrator.initialise(p);
  const Vec3 w_inf = lambda == 0 ? Vec3::Zero() : Vec3(alpha / lambda);
  if (start == Start::kExact && lambda != 0) {  // d^k omega/dt^k = (-lambda)^k (w0 - w_inf)
    p.w3[0] = std::pow(lambda, 2) * (w0 - w_inf);
    p.w4[0] = -std::pow(lambda, 3) * (w0 - w_inf);
    p.w5[0] = std::pow(lambda, 4) * (w0 - w_inf);
  }
  const double dt = t_end / n;
  for (int s = 0; s < n; ++s) {
    integrator.predict(p, dt);
    set_torque();
    integrator.correct(p, dt);
  }
  const Vec3 exact = lambda == 0 ? Vec3(w0 + alpha * t_end)
                                 : Vec3(w_inf + (w0 - w_inf) * std::exp(-lambda * t_end));
  return (p.w[0] - exact).norm() / w0.norm();
}

// Errors for n0, 2 n0, 4 n0, ... steps and the observed orders log2(e_k / e_{k+1}); prints
// the table.
struct Convergence {
  std::vector<double> dt, error, order;
};

Convergence converge(const std::string& label, double t_end, int n0, int levels,
                     const std::function<double(int)>& error_for_steps) {
  Convergence c;
  std::printf("%s\n  %11s %11s %7s\n", label.c_str(), "dt [s]", "error", "order");
  for (int l = 0, n = n0; l < levels; ++l, n *= 2) {
    c.dt.push_back(t_end / n);
    c.error.push_back(error_for_steps(n));
    if (l == 0) {
      std::printf("  %11.4e %11.4e\n", c.dt[l], c.error[l]);
    } else {
      c.order.push_back(std::log2(c.error[l - 1] / c.error[l]));
      std::printf("  %11.4e %11.4e %7.3f\n", c.dt[l], c.error[l], c.order.back());
    }
  }
  return c;
}

void expect_orders_near(const Convergence& c, double expected, double tolerance) {
  for (std::size_t l = 0; l < c.order.size(); ++l)
    EXPECT_NEAR(c.order[l], expected, tolerance)
        << "between dt = " << c.dt[l] << " and " << c.dt[l + 1] << " s";
}

void expect_orders_at_least(const Convergence& c, double lowest) {
  for (std::size_t l = 0; l < c.order.size(); ++l)
    EXPECT_GE(c.order[l], lowest) << "between dt = " << c.dt[l] << " and " << c.dt[l + 1] << " s";
}

// omega = 1000 rad/s: a period of 6.3 ms, the scale of a DEM contact. 3-D initial state with
// |v0| / (omega |x0|) ~ 0.3; end times off the extrema of x and v.
constexpr double kOmega = 1000.0;
constexpr double kPeriod = 2 * std::numbers::pi / kOmega;
const Vec3 kX0(1.0e-3, -0.5e-3, 0.25e-3);
const Vec3 kV0(0.3, 0.2, -0.1);
// Damping ratio of the Hertz dashpot for restitution 0.5: -ln e / sqrt(ln^2 e + pi^2).
const double kZetaE05 = -std::log(0.5) / std::hypot(std::log(0.5), std::numbers::pi);

TEST(IntegratorAccuracy, VelocityVerletIsSecondOrderForPositionForces) {
  const VelocityVerlet verlet;
  const Oscillator osc{kOmega, 0.0, kX0, kV0};
  const double t_end = 1.3 * kPeriod;
  // omega dt from 0.16 to 0.005, the asymptotic range (Verlet is stable up to omega dt = 2).
  const Convergence c = converge("Velocity Verlet, harmonic oscillator", t_end, 50, 6, [&](int n) {
    return oscillator_error(verlet, osc, t_end, n, Start::kEngine);
  });
  // Order 2; +-0.2 leaves room for the O(dt^4) term at the coarsest dt (measured 2.00-2.002).
  expect_orders_near(c, 2.0, 0.2);
}

TEST(IntegratorAccuracy, Gear5PositionForceCoefficientIsFifthOrder) {
  const Gear5 gear(Gear5::kC0PositionForces);
  const Oscillator osc{kOmega, 0.0, kX0, kV0};
  // 13.3 periods, so the growing phase error dominates start-up transients and the errors
  // (1e-5 .. 1e-11) stay far above round-off (~1e-14 after 6400 steps).
  const double t_end = 13.3 * kPeriod;
  const Convergence c =
      converge("Gear5 c0 = 3/16, harmonic oscillator, exact start", t_end, 800, 4,
               [&](int n) { return oscillator_error(gear, osc, t_end, n, Start::kExact); });
  // Global order 5 (6-value form, quintic predictor); +-0.25 covers the pre-asymptotic
  // 4.87 at omega dt = 0.1 (measured 4.87, 4.97, 4.99).
  expect_orders_near(c, 5.0, 0.25);
}

TEST(IntegratorAccuracy, Gear5VelocityForceCoefficientIsSixthOrderForPositionForces) {
  const Gear5 gear(Gear5::kC0VelocityForces);
  const Oscillator osc{kOmega, 0.0, kX0, kV0};
  const double t_end = 13.3 * kPeriod;
  const Convergence c =
      converge("Gear5 c0 = 3/20, harmonic oscillator, exact start", t_end, 800, 4,
               [&](int n) { return oscillator_error(gear, osc, t_end, n, Start::kExact); });
  // Measured 5.98, 5.99, 6.00: c0 = 3/20 cancels the dt^5 term for x'' = f(x). At least 5.5
  // catches any coefficient change that falls back to (or below) the generic order 5.
  expect_orders_at_least(c, 5.5);
}

TEST(IntegratorAccuracy, Gear5KeepsFifthOrderWithVelocityDependentForces) {
  // Damped oscillator, damping ratio of an e = 0.5 contact: the force depends on velocity.
  const Oscillator osc{kOmega, kZetaE05, kX0, kV0};
  const double t_end = 1.3 * kPeriod;  // the amplitude decays to 17 %: errors stay measurable
  for (const double c0 : {Gear5::kC0VelocityForces, Gear5::kC0PositionForces}) {
    const Gear5 gear(c0);
    const Convergence c = converge(
        "Gear5 c0 = " + std::string(c0 == Gear5::kC0VelocityForces ? "3/20" : "3/16") +
            ", damped oscillator (zeta 0.2155), exact start",
        t_end, 100, 5, [&](int n) { return oscillator_error(gear, osc, t_end, n, Start::kExact); });
    // Order 5 (measured 4.97-5.00 for both c0); +-0.3 for the pre-asymptotic first level.
    expect_orders_near(c, 5.0, 0.3);
  }
  const VelocityVerlet verlet;
  const Convergence v =
      converge("Velocity Verlet, damped oscillator (zeta 0.2155)", t_end, 50, 6,
               [&](int n) { return oscillator_error(verlet, osc, t_end, n, Start::kEngine); });
  // Forces see the half-step velocity: first order (measured 1.00-1.04). At least 0.8 asserts
  // convergence without forbidding a more accurate velocity estimate.
  expect_orders_at_least(v, 0.8);
}

TEST(IntegratorAccuracy, Gear5IsFarMoreAccurateThanVerletAtTheSameStep) {
  const Oscillator osc{kOmega, 0.0, kX0, kV0};
  const double t_end = 1.3 * kPeriod;
  const int n = 800;  // omega dt = 0.01
  const double verlet = oscillator_error(VelocityVerlet(), osc, t_end, n, Start::kEngine);
  const Gear5 gear(Gear5::kC0PositionForces);
  const double gear_exact = oscillator_error(gear, osc, t_end, n, Start::kExact);
  const double gear_engine = oscillator_error(gear, osc, t_end, n, Start::kEngine);
  std::printf("omega dt = 0.01: Verlet %.3e, Gear5 exact start %.3e, Gear5 engine start %.3e\n",
              verlet, gear_exact, gear_engine);
  // Measured 3.4e-5 vs 9e-12: ratio 4e6 at omega dt = 0.01; 1e-4 leaves a factor 400.
  EXPECT_LT(gear_exact, 1e-4 * verlet);
  // From the engine's zero start the error is O(dt^2), measured 12x below Verlet's (the start-up
  // error is a fixed multiple of dt^2); a factor 5 catches a regression to Verlet-like accuracy.
  EXPECT_LT(gear_engine, verlet / 5);
}

TEST(IntegratorAccuracy, Gear5FromTheEngineStartIsSecondOrder) {
  // Documents what Integrator::initialise gives: x3..x5 start at zero, the true ones are not.
  const Gear5 gear(Gear5::kC0PositionForces);
  const Oscillator osc{kOmega, 0.0, kX0, kV0};
  const double t_end = 1.3 * kPeriod;
  const Convergence c =
      converge("Gear5 c0 = 3/16, harmonic oscillator, engine start (x3..x5 = 0)", t_end, 100, 5,
               [&](int n) { return oscillator_error(gear, osc, t_end, n, Start::kEngine); });
  // The start-up error is O(dt^2) (measured 2.000); at least 1.8 so that a better start passes.
  expect_orders_at_least(c, 1.8);
}

TEST(IntegratorAccuracy, ConstantTorqueIsExactForBothSchemes) {
  const Vec3 w0(100.0, -50.0, 30.0);       // rad/s
  const Vec3 alpha(2.0e5, 1.0e5, -3.0e5);  // rad/s^2: omega changes by ~10x over the run
  const double t_end = 5.0e-3;
  const VelocityVerlet verlet;
  const Gear5 gear16(Gear5::kC0PositionForces), gear20(Gear5::kC0VelocityForces);
  for (const Integrator* in : std::vector<const Integrator*>{&verlet, &gear16, &gear20}) {
    // Ten large steps; omega is linear in t, which both schemes integrate exactly: round-off only.
    EXPECT_LT(rotation_error(*in, w0, alpha, 0.0, t_end, 10, Start::kEngine), 1e-13);
  }
}

TEST(IntegratorAccuracy, RotationalDecayConvergence) {
  // Torque proportional to -omega (a rotational dashpot) plus a constant part.
  const Vec3 w0(100.0, -50.0, 30.0);
  const Vec3 alpha(2.0e4, 1.0e4, -3.0e4);
  const double lambda = 1000.0;  // 1/s
  const double t_end = 5.0e-3;   // five decay times
  // c0 only weights the (untracked) rotation angle, so one Gear5 covers both coefficient sets.
  const Gear5 gear;
  // lambda dt from 0.0625 down: the explicit corrector is unstable beyond lambda dt ~ 0.15-0.2.
  const Convergence c = converge("Gear5 rotational decay, exact start", t_end, 80, 4, [&](int n) {
    return rotation_error(gear, w0, alpha, lambda, t_end, n, Start::kExact);
  });
  // Order 5 (measured 5.07, 5.04, 5.02); +-0.3 for the pre-asymptotic first level.
  expect_orders_near(c, 5.0, 0.3);
  const Convergence e = converge("Gear5 rotational decay, engine start", t_end, 160, 4, [&](int n) {
    return rotation_error(gear, w0, alpha, lambda, t_end, n, Start::kEngine);
  });
  // Zero start: the O(dt^2) start-up error as for translation (measured 2.000).
  expect_orders_at_least(e, 1.8);
  const VelocityVerlet verlet;
  const Convergence v = converge("Velocity Verlet rotational decay", t_end, 40, 5, [&](int n) {
    return rotation_error(verlet, w0, alpha, lambda, t_end, n, Start::kEngine);
  });
  // Torque sees the half-step omega: first order (measured 0.93-0.99 from lambda dt = 0.125).
  expect_orders_at_least(v, 0.8);
}

}  // namespace
}  // namespace grainflow
