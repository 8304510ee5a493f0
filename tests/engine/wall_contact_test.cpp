// Particle–wall contact through Simulation, against analytic results: restitution of a normal
// impact, the undamped Hertz contact duration (Johnson, Contact Mechanics, 1985, eq. 11.24),
// oblique frictional impacts against rigid-body impulse theory (sliding throughout, and the
// Coulomb bound when the contact sticks), and the Hertz equilibrium overlap of a resting sphere.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numbers>
#include <ostream>
#include <string>
#include <vector>

#include "engine/material.hpp"
#include "engine/simulation.hpp"
#include "support/hertz.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

using testing::hertz_contact_time_s;
using testing::hertz_max_overlap_m;
using testing::integrator_name;
using testing::sphere_mass;

constexpr double kRadius = 1.075e-3;  // d = 2.15 mm

/// A floor at z = 0 in a box just large enough (a small cell grid keeps the steps cheap).
CaseConfig wall_case(const MaterialConfig& m, double dt_s, IntegratorKind kind,
                     const Vec3& gravity = Vec3::Zero()) {
  CaseConfig c = testing::test_case(m, dt_s, kind);
  c.domain_min = Vec3(-0.01, -0.01, -0.002);
  c.domain_max = Vec3(0.01, 0.01, 0.01);
  c.gravity = gravity;
  c.walls = {testing::horizontal_wall(0.0, 0.009)};
  return c;
}

/// What one impact on the floor measured.
struct Bounce {
  bool touched = false;
  bool separated = false;
  double t_start_s = 0;  ///< overlap crossing zero, interpolated linearly between steps
  double t_end_s = 0;
  Vec3 v_after = Vec3::Zero();
  Vec3 w_after = Vec3::Zero();
  double ke_before_j = 0;
  double ke_after_j = 0;
  double hertz_time_s = 0;       ///< undamped Hertz contact time at the normal speed
  double hertz_max_overlap = 0;  ///< undamped Hertz maximum overlap (bounds the damped one)
  /// Steps in contact whose friction (F_x; the normal is z) pushed along the slip of the
  /// contact point, v_x - (R - overlap) w_y, and the largest such push.
  int friction_along_slip_steps = 0;
  double worst_friction_along_slip_n = 0;
};

/// A sphere launched at the floor with velocity v0 (v0.z() < 0), `steps_per_contact` steps per
/// Hertz contact time; runs until the contact has ended plus a few steps.
Bounce bounce(const MaterialConfig& material, const Vec3& v0, IntegratorKind kind,
              double steps_per_contact) {
  const PairMaterial pm = combine(material, material);
  const double m = sphere_mass(kRadius), v_n = -v0.z();
  Bounce out;
  out.hertz_time_s = hertz_contact_time_s(m, kRadius, pm.effective_youngs_pa, v_n);
  out.hertz_max_overlap = hertz_max_overlap_m(m, kRadius, pm.effective_youngs_pa, v_n);
  const double dt = out.hertz_time_s / steps_per_contact;
  const CaseConfig config = wall_case(material, dt, kind);
  const double gap = 10.5 * dt * v_n;  // contact starts between steps 10 and 11
  const std::vector<ParticleSpec> specs = {
      testing::sphere(1, kRadius, Vec3(0, 0, kRadius + gap), v0)};
  Simulation sim(config, specs, MPI_COMM_WORLD);
  out.ke_before_j = sim.kinetic_energy_j();

  double previous = -gap;
  int steps_after = 0;
  const auto max_steps = static_cast<std::int64_t>(20 * steps_per_contact);
  while (sim.step_count() < max_steps && steps_after < 5) {
    sim.step();
    const ParticleStore& p = sim.particles();
    const double overlap = kRadius - p.x[0].z();
    const double t = sim.time_s();
    if (overlap > 0) {
      const double slip = p.v[0].x() - (kRadius - overlap) * p.w[0].y();
      const double along = std::abs(slip) > 1e-3 ? p.force_n(0).x() * std::copysign(1.0, slip) : 0;
      if (along > 0) {
        ++out.friction_along_slip_steps;
        out.worst_friction_along_slip_n = std::max(out.worst_friction_along_slip_n, along);
      }
    }
    if (previous <= 0 && overlap > 0) {
      out.touched = true;
      out.t_start_s = t - dt * overlap / (overlap - previous);
    }
    if (out.touched && previous > 0 && overlap <= 0) {
      out.separated = true;
      out.t_end_s = t - dt * overlap / (overlap - previous);
    }
    if (out.separated) ++steps_after;
    previous = overlap;
  }
  out.v_after = sim.particles().v[0];
  out.w_after = sim.particles().w[0];
  out.ke_after_j = sim.kinetic_energy_j();
  return out;
}

// ---------------------------------------------------------------------------------------------
// Normal impact

struct RestitutionCase {
  IntegratorKind integrator;
  double restitution;
};

void PrintTo(const RestitutionCase& c, std::ostream* os) {
  *os << integrator_name(c.integrator) << ", e = " << c.restitution;
}

class WallCoefficientOfRestitution : public ::testing::TestWithParam<RestitutionCase> {};

TEST_P(WallCoefficientOfRestitution, NormalImpact) {
  const RestitutionCase& rc = GetParam();
  const Bounce b =
      bounce(testing::test_material(rc.restitution, 0.0), Vec3(0, 0, -1.0), rc.integrator, 200);
  ASSERT_TRUE(b.touched && b.separated);
  const double e = b.v_after.z() / 1.0;
  std::printf("  wall e: %s, e_in = %.2f: measured %.5f, t_c = %.4e s\n",
              integrator_name(rc.integrator), rc.restitution, e, b.t_end_s - b.t_start_s);
  // 1%: the damping makes e exact for the continuous law at any speed; 1% is left for the time
  // discretisation at 200 steps per contact. (A rebound downwards would give e < 0.)
  EXPECT_NEAR(e, rc.restitution, 0.01 * rc.restitution);
  EXPECT_EQ(b.v_after.x(), 0.0);
  EXPECT_EQ(b.v_after.y(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(Cases, WallCoefficientOfRestitution,
                         ::testing::Values(RestitutionCase{IntegratorKind::kGear5, 0.5},
                                           RestitutionCase{IntegratorKind::kGear5, 0.9},
                                           RestitutionCase{IntegratorKind::kVelocityVerlet, 0.5},
                                           RestitutionCase{IntegratorKind::kVelocityVerlet, 0.9}),
                         [](const ::testing::TestParamInfo<RestitutionCase>& info) {
                           return std::string(integrator_name(info.param.integrator)) + "_e" +
                                  std::to_string(
                                      static_cast<int>(std::lround(100 * info.param.restitution)));
                         });

class WallContactDuration : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(WallContactDuration, UndampedMatchesHertz) {
  const Bounce b = bounce(testing::test_material(1.0, 0.0), Vec3(0, 0, -1.0), GetParam(), 400);
  ASSERT_TRUE(b.touched && b.separated);
  const double t_c = b.t_end_s - b.t_start_s;
  std::printf("  wall t_c: %s: measured %.6e s, Hertz %.6e s; KE_after/KE_before - 1 %.2e\n",
              integrator_name(GetParam()), t_c, b.hertz_time_s, b.ke_after_j / b.ke_before_j - 1);
  // 0.5% (tighter than the 2% asked for): start and end are interpolated linearly between steps
  // of t_c/400, an O((dt/t_c)^2) error; the constant is exact, not the rounded 2.87.
  EXPECT_NEAR(t_c, b.hertz_time_s, 0.005 * b.hertz_time_s);
  // 1e-6: an elastic bounce creates no energy; both schemes are at least second order and one
  // collision at 400 steps changes it by ~1e-9 (a sign error would be O(1)).
  EXPECT_NEAR(b.ke_after_j / b.ke_before_j, 1.0, 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Cases, WallContactDuration,
                         ::testing::Values(IntegratorKind::kGear5, IntegratorKind::kVelocityVerlet),
                         [](const ::testing::TestParamInfo<IntegratorKind>& info) {
                           return std::string(integrator_name(info.param));
                         });

// ---------------------------------------------------------------------------------------------
// Oblique impact with friction
//
// Rigid-body impulse theory (solid sphere, I = 2/5 m R^2, no initial spin): the normal impulse
// is P_n = (1 + e) m v_n. While the contact slides, the tangential impulse is mu P_n, so
//   v_t' = v_t - mu (1 + e) v_n,   omega' = (5/2) mu (1 + e) v_n / R,
// and the slip speed v_t - R omega falls at (1 + m R^2 / I) mu = (7/2) mu per unit P_n / m.
// The contact therefore slides throughout iff v_t > (7/2) mu (1 + e) v_n, i.e.
// tan(theta) > (7/2) mu (1 + e) with theta the incidence angle from the normal
// (2.10, theta > 64.5 deg, for mu = 0.4, e = 0.5; 2.66, theta > 69.4 deg, for e = 0.9).
// The engine's lever arm is R - overlap, not R: a stiff E = 1e9 Pa at v_n = 0.5 m/s keeps the
// undamped maximum overlap at 0.7% of R, and the spin is checked within that bracket.

constexpr double kMu = 0.4;
constexpr double kStiffE = 1.0e9;
constexpr double kObliqueVn = 0.5;

/// The value of tan(theta) above which the contact slides throughout.
double sliding_threshold(double e) {
  return 3.5 * kMu * (1 + e);
}

struct ObliqueCase {
  double restitution;
  double angle_deg;  ///< incidence angle from the wall normal
};

void PrintTo(const ObliqueCase& c, std::ostream* os) {
  *os << "e = " << c.restitution << ", theta = " << c.angle_deg << " deg";
}

class ObliqueImpact : public ::testing::TestWithParam<ObliqueCase> {};

TEST_P(ObliqueImpact, SlidesThroughoutAsRigidBodyTheory) {
  const ObliqueCase& oc = GetParam();
  const double tan_theta = std::tan(oc.angle_deg * std::numbers::pi / 180);
  ASSERT_GT(tan_theta, sliding_threshold(oc.restitution)) << "not a sliding case";
  const double v_n = kObliqueVn, v_t = v_n * tan_theta;
  const Bounce b = bounce(testing::test_material(oc.restitution, kMu, kStiffE), Vec3(v_t, 0, -v_n),
                          IntegratorKind::kGear5, 200);
  ASSERT_TRUE(b.touched && b.separated);

  const double impulse = kMu * (1 + oc.restitution) * v_n;  // rigid-body mu P_n / m
  const double dv_t_ratio = (v_t - b.v_after.x()) / impulse;
  const double spin_ratio = b.w_after.y() * kRadius / (2.5 * impulse);
  const double slip_after = b.v_after.x() - kRadius * b.w_after.y();
  std::printf(
      "  oblique e = %.2f, theta = %.1f deg: (v_t - v_t')/(mu(1+e)v_n) = %.5f, "
      "omega' R/(5/2 mu(1+e)v_n) = %.5f, e_n = %.5f, d_max/R = %.4f\n",
      oc.restitution, oc.angle_deg, dv_t_ratio, spin_ratio, b.v_after.z() / v_n,
      b.hertz_max_overlap / kRadius);

  // Normal rebound unaffected by friction: 1% as for the normal impact.
  EXPECT_NEAR(b.v_after.z() / v_n, oc.restitution, 0.01 * oc.restitution);
  // Tolerance on the impulse ratios. e = 0.9: 1%, for the time discretisation (< 0.5%) and the
  // unclamped dashpot's tensile end phase (0.1% of P_n at e = 0.9). e = 0.5: 4%, because there
  // that tensile phase is 3.35% of P_n (1-D integration of the normal law), compressive impulse
  // beyond (1 + e) m v_n that a Coulomb slider on the compressive force necessarily carries.
  const double tol = oc.restitution >= 0.9 ? 0.01 : 0.04;
  EXPECT_NEAR(dv_t_ratio, 1.0, tol) << "tangential impulse is not mu P_n";
  // Spin: the lever arm R - overlap lowers omega' by at most d_max / R below the rigid value.
  EXPECT_LE(spin_ratio, 1.0 + tol);
  EXPECT_GE(spin_ratio, 1.0 - b.hertz_max_overlap / kRadius - tol);
  // Still sliding forwards at the end (rigid theory: slip = v_t - (7/2) mu (1 + e) v_n > 0).
  EXPECT_GT(slip_after, 0.0);
  EXPECT_EQ(b.v_after.y(), 0.0);
}

INSTANTIATE_TEST_SUITE_P(
    Cases, ObliqueImpact,
    ::testing::Values(ObliqueCase{0.9, 75}, ObliqueCase{0.9, 80}, ObliqueCase{0.9, 85},
                      ObliqueCase{0.5, 70}, ObliqueCase{0.5, 78}, ObliqueCase{0.5, 85}),
    [](const ::testing::TestParamInfo<ObliqueCase>& info) {
      return "e" + std::to_string(static_cast<int>(std::lround(100 * info.param.restitution))) +
             "_theta" + std::to_string(static_cast<int>(info.param.angle_deg));
    });

class SlidingFriction : public ::testing::TestWithParam<double> {};

TEST_P(SlidingFriction, OpposesSlipAtEveryStep) {
  // Pointwise Coulomb: while the contact point slips (here at > 1 m/s throughout, 80 deg), the
  // friction force must never push along the slip.
  const double e = GetParam(), v_n = kObliqueVn;
  const double v_t = v_n * std::tan(80.0 * std::numbers::pi / 180);
  const Bounce b = bounce(testing::test_material(e, kMu, kStiffE), Vec3(v_t, 0, -v_n),
                          IntegratorKind::kGear5, 200);
  ASSERT_TRUE(b.touched && b.separated);
  std::printf(
      "  sliding friction e = %.2f: %d of ~%d contact steps push along the slip, "
      "worst %.3e N\n",
      e, b.friction_along_slip_steps,
      static_cast<int>(std::lround((b.t_end_s - b.t_start_s) / b.hertz_time_s * 200)),
      b.worst_friction_along_slip_n);
  // Exact: a sign condition, no tolerance.
  EXPECT_EQ(b.friction_along_slip_steps, 0);
}

INSTANTIATE_TEST_SUITE_P(Restitution, SlidingFriction, ::testing::Values(0.5, 0.9),
                         [](const ::testing::TestParamInfo<double>& info) {
                           return "e" +
                                  std::to_string(static_cast<int>(std::lround(100 * info.param)));
                         });

class ObliqueImpactSticking : public ::testing::TestWithParam<double> {};

TEST_P(ObliqueImpactSticking, TangentialImpulseWithinCoulombBound) {
  // Below the threshold the slip stops during the contact (rigid theory: v_t' = 5/7 v_t; the
  // tangential compliance changes that), but whatever happens the tangential impulse cannot
  // exceed mu P_n, its value for sliding throughout.
  const double e = 0.9, fraction = GetParam();
  const double v_n = kObliqueVn, v_t = v_n * fraction * sliding_threshold(e);
  const Bounce b = bounce(testing::test_material(e, kMu, kStiffE), Vec3(v_t, 0, -v_n),
                          IntegratorKind::kGear5, 200);
  ASSERT_TRUE(b.touched && b.separated);
  const double impulse = kMu * (1 + e) * v_n;
  const double dv_t_ratio = (v_t - b.v_after.x()) / impulse;
  std::printf(
      "  sticking tan(theta) = %.2f x threshold: (v_t - v_t')/(mu(1+e)v_n) = %.5f, "
      "rigid stick value %.5f\n",
      fraction, dv_t_ratio, 2.0 / 7.0 * v_t / impulse);
  EXPECT_GT(dv_t_ratio, 0.0) << "friction must slow the tangential motion";
  // 1% over the bound: as for the sliding impulse at e = 0.9.
  EXPECT_LE(dv_t_ratio, 1.01);
}

INSTANTIATE_TEST_SUITE_P(Fractions, ObliqueImpactSticking, ::testing::Values(0.25, 0.5, 0.8),
                         [](const ::testing::TestParamInfo<double>& info) {
                           return "Threshold" +
                                  std::to_string(static_cast<int>(std::lround(100 * info.param))) +
                                  "Percent";
                         });

// ---------------------------------------------------------------------------------------------
// A sphere resting on the floor

class RestingSphere : public ::testing::TestWithParam<IntegratorKind> {};

TEST_P(RestingSphere, SettlesAtHertzOverlap) {
  const MaterialConfig material = testing::test_material(0.5, 0.4);
  const PairMaterial pm = combine(material, material);
  const double g = 9.81, m = sphere_mass(kRadius);
  // m g = 4/3 E* sqrt(R) delta^(3/2).
  const double delta =
      std::pow(3 * m * g / (4 * pm.effective_youngs_pa * std::sqrt(kRadius)), 2.0 / 3.0);
  // The oscillation about equilibrium (k = 3/2 m g / delta, damping ratio sqrt(5/6) |beta| ~ 0.2
  // at e = 0.5) decays as exp(-433 t / s): after 50 ms it is below 1e-9 of its start.
  const double dt = 1.0e-6;  // 0.0034 Rayleigh times, ~ 3000 steps per oscillation
  const CaseConfig config = wall_case(material, dt, GetParam(), Vec3(0, 0, -g));
  const std::vector<ParticleSpec> specs = {testing::sphere(1, kRadius, Vec3(0, 0, kRadius))};
  Simulation sim(config, specs, MPI_COMM_WORLD);
  sim.run_until(0.05);
  const double measured = kRadius - sim.particles().x[0].z();
  std::printf("  resting %s: overlap %.6e m, Hertz %.6e m, |v| = %.2e m/s\n",
              integrator_name(GetParam()), measured, delta, sim.particles().v[0].norm());
  // 1%, as asked: the oscillation has died out (above), so only rounding in z ~ R remains
  // (1e-19 m against delta = 3e-6 m); a wrong stiffness exponent or E* would be off by > 10%.
  EXPECT_NEAR(measured, delta, 0.01 * delta);
  // At rest: 1e-6 m/s is ~1e-4 of the peak speed (omega delta ~ 7e-3 m/s) of the settling.
  EXPECT_LT(sim.particles().v[0].norm(), 1e-6);
}

INSTANTIATE_TEST_SUITE_P(Cases, RestingSphere,
                         ::testing::Values(IntegratorKind::kGear5, IntegratorKind::kVelocityVerlet),
                         [](const ::testing::TestParamInfo<IntegratorKind>& info) {
                           return std::string(integrator_name(info.param));
                         });

// ---------------------------------------------------------------------------------------------
// A floor of two coplanar triangles (as an STL mesh gives): on their shared diagonal a sphere
// is seen by both, and must feel one contact, the same as on a single square floor.

/// Force and contact count on a sphere at rest at (x, y) with overlap `overlap_m`, after one
/// step on `floor` (no gravity: the only force is the wall's).
struct FloorPush {
  Vec3 force;
  int contacts;
};

FloorPush push_on(const std::vector<WallConfig>& floor, double x, double y, double overlap_m) {
  const MaterialConfig material = testing::test_material(0.5, 0.4);
  CaseConfig config = wall_case(material, 1.0e-7, IntegratorKind::kVelocityVerlet);
  config.walls = floor;
  Simulation sim(config, {testing::sphere(1, kRadius, Vec3(x, y, kRadius - overlap_m))},
                 MPI_COMM_WORLD);
  sim.step();
  return {sim.particles().force_n(0), sim.particles().contacts[0]};
}

TEST(TwoTriangleFloor, SphereOnTheSharedDiagonalFeelsOneContact) {
  constexpr double h = 0.009;
  const std::vector<WallConfig> square = {testing::horizontal_wall(0.0, h)};
  // The square cut along its diagonal from (-h, -h) to (h, h).
  const std::vector<WallConfig> triangles = {
      WallConfig{"lower", {{-h, -h, 0}, {h, -h, 0}, {h, h, 0}}, {}},
      WallConfig{"upper", {{-h, -h, 0}, {h, h, 0}, {-h, h, 0}}, {}}};
  const double overlap = 2e-5;
  const PairMaterial pm =
      combine(testing::test_material(0.5, 0.4), testing::test_material(0.5, 0.4));
  // Hertz: F = 4/3 E* sqrt(R) delta^(3/2); the sphere barely moves in one step of 1e-7 s.
  const double hertz_n =
      4.0 / 3.0 * pm.effective_youngs_pa * std::sqrt(kRadius) * std::pow(overlap, 1.5);
  // Along the diagonal, its ends included, and a hair off it either side (within and beyond
  // the walls' edge tolerance).
  for (const double s : {-1.0, -0.999, -0.7, -0.31, 0.0, 0.123, 0.5, 0.98, 1.0}) {
    for (const double off : {0.0, 1e-15, -1e-15, 1e-9, -1e-9}) {
      const double x = s * h + off, y = s * h - off;
      const FloorPush one = push_on(square, x, y, overlap);
      const FloorPush two = push_on(triangles, x, y, overlap);
      EXPECT_EQ(two.contacts, 1) << "s = " << s << ", off = " << off;
      EXPECT_EQ(one.contacts, 1) << "s = " << s << ", off = " << off;
      // Within the walls' edge tolerance (1e-12 of their size, ~1e-14 m) of the diagonal the
      // contact point is the nearest point of the edge, not the projection: the normal tilts by
      // at most that over R, 1e-11. A second contact would double the force.
      EXPECT_NEAR((two.force - one.force).norm(), 0.0, 1e-10 * one.force.norm())
          << "s = " << s << ", off = " << off;
      EXPECT_NEAR(two.force.z(), one.force.z(), 1e-12 * one.force.z())
          << "s = " << s << ", off = " << off;
      // Inside the square's corner sectors the sphere sees only the corner, so only for
      // |s| < 1 is the whole push the Hertz force of its overlap.
      if (std::abs(s) < 1) {
        EXPECT_NEAR(two.force.z(), hertz_n, 1e-3 * hertz_n) << "s = " << s << ", off = " << off;
      }
    }
  }
}

}  // namespace
}  // namespace grainflow
