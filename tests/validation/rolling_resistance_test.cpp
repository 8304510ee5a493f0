// Rolling resistance (contacts.rolling = "epsd2") of a sphere on a plane against rigid-body
// theory, computed here from the case's parameters, not by the engine. With the rolling torque
// at its plastic limit M = mu_r R F_n and no slip (v = R w), energy gives
//   (m + I / R^2) dv/dt = m g sin(theta) - M / R,  I = 2/5 m R^2,  F_n = m g cos(theta),
// so on a level plane the sphere decelerates at a = 5/7 mu_r g and stops after t = v0 / a, at
// d = v0^2 / (2 a); on an incline it stays at rest while tan(theta) <= mu_r (the torques about
// the contact point balance) and rolls down at a = 5/7 g (sin(theta) - mu_r cos(theta)) above.
// Between two spheres (the pair path: R* = R/2, torques -M on i and +M on j), a head-on impact
// of a spinning sphere on one at rest, both sliding throughout: the rolling run's spins differ
// from those of the same run without rolling resistance by the rolling impulse,
// I dw = -/+ mu_r R* int max(F_n, 0) dt = mu_r R* m* (1 + e) v_rel (the sliding friction is the
// same in both runs), and the total angular momentum is conserved.
// The case is tests/data/validation_cases/rolling_plane.toml; the incline tilts its gravity.
// Side by side, LIGGGHTS 3.8 ran the same sphere with rolling_friction epsd2
// (tests/data/liggghts_reference, in.rolling and make_reference.sh): x and v_x every 50 steps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "engine/case_reader.hpp"
#include "engine/particle_generator.hpp"
#include "engine/simulation.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

CaseConfig rolling_case() {
  const char* dir = std::getenv("GRAINFLOW_VALIDATION_CASES");
  return read_case_file(fs::path(dir != nullptr ? dir : GRAINFLOW_VALIDATION_CASES) /
                        "rolling_plane.toml");
}

/// The sphere's x position and x velocity at every step.
struct Track {
  std::vector<double> t_s, x_m, v_m_s;
};

Track run(const CaseConfig& c, const std::vector<ParticleSpec>& specs) {
  Simulation sim(c, specs, MPI_COMM_WORLD);
  Track track;
  while (sim.time_s() < c.end_time_s) {
    sim.step();
    const ParticleStore& p = sim.particles();
    track.t_s.push_back(sim.time_s());
    track.x_m.push_back(p.x[0].x());
    track.v_m_s.push_back(p.v[0].x());
  }
  return track;
}

/// LIGGGHTS' track of the same run (t, x, z, v_x, w_y every 50 steps).
Track liggghts_track(const std::string& file) {
  const char* dir = std::getenv("GRAINFLOW_LIGGGHTS_REFERENCE");
  std::ifstream in(fs::path(dir != nullptr ? dir : GRAINFLOW_LIGGGHTS_REFERENCE) / file);
  EXPECT_TRUE(in) << "cannot read " << file;
  std::string header;
  std::getline(in, header);
  Track k;
  double t = 0, x = 0, z = 0, v = 0, w = 0;
  while (in >> t >> x >> z >> v >> w) {
    k.t_s.push_back(t);
    k.x_m.push_back(x);
    k.v_m_s.push_back(v);
  }
  EXPECT_GT(k.t_s.size(), 100u) << file;
  return k;
}

/// The largest difference of x and of v_x between two tracks at the reference's times (the
/// engine's track has every step; times are matched to the nearest step).
struct TrackDifference {
  double x_m = 0, v_m_s = 0;
};
TrackDifference difference(const Track& engine, const Track& reference, double dt_s) {
  TrackDifference d;
  for (std::size_t s = 0; s < reference.t_s.size(); ++s) {
    const auto step = static_cast<std::size_t>(std::llround(reference.t_s[s] / dt_s));
    if (step == 0 || step > engine.t_s.size()) continue;
    d.x_m = std::max(d.x_m, std::abs(engine.x_m[step - 1] - reference.x_m[s]));
    d.v_m_s = std::max(d.v_m_s, std::abs(engine.v_m_s[step - 1] - reference.v_m_s[s]));
  }
  return d;
}

/// Least-squares slope of v(t) over [t0, t1].
double slope(const Track& k, double t0_s, double t1_s) {
  double n = 0, st = 0, sv = 0, stt = 0, stv = 0;
  for (std::size_t s = 0; s < k.t_s.size(); ++s) {
    if (k.t_s[s] < t0_s || k.t_s[s] > t1_s) continue;
    n += 1;
    st += k.t_s[s];
    sv += k.v_m_s[s];
    stt += k.t_s[s] * k.t_s[s];
    stv += k.t_s[s] * k.v_m_s[s];
  }
  return (n * stv - st * sv) / (n * stt - st * st);
}

TEST(RollingResistance, SphereRollingOnAPlaneStopsWhereThePlasticTorqueSays) {
  const CaseConfig c = rolling_case();
  const std::vector<ParticleSpec> specs = generate_particles(c);
  ASSERT_EQ(specs.size(), 1u);
  const double v0 = specs[0].velocity.x(), r = specs[0].radius_m;
  ASSERT_NEAR(specs[0].angular_velocity.y() * r, v0, 1e-12) << "the data file starts it rolling";
  // The sphere meets only the plane: the particle-wall pair's mu_r.
  const double g = -c.gravity.z();
  const double mu_r = c.contacts.wall_rolling_friction.value_or(c.contacts.rolling_friction);
  const double a = 5.0 / 7.0 * mu_r * g;
  const double t_stop = v0 / a, d_stop = v0 * v0 / (2 * a);
  ASSERT_LT(1.5 * t_stop, c.end_time_s);

  const Track k = run(c, specs);
  EXPECT_NEAR(-slope(k, 0.1 * t_stop, 0.9 * t_stop), a, 0.01 * a) << "deceleration";
  // The first step at which the sphere has stopped (v falls to zero within 1 % of v0).
  std::size_t stop = 0;
  while (stop < k.t_s.size() && k.v_m_s[stop] > 0.01 * v0) ++stop;
  ASSERT_LT(stop, k.t_s.size()) << "never stopped";
  const double t_measured = k.t_s[stop] + k.v_m_s[stop] / a;  // to v = 0 at the same rate
  EXPECT_NEAR(t_measured, t_stop, 0.01 * t_stop) << "stopping time";
  const double x0 = specs[0].position.x();
  EXPECT_NEAR(k.x_m.back() - x0, d_stop, 0.01 * d_stop) << "stopping distance";
  // At rest afterwards: the elastic rolling spring holds it (no creep, no rolling back).
  const std::size_t late = k.t_s.size() - k.t_s.size() / 8;
  for (std::size_t s = late; s < k.t_s.size(); ++s) {
    ASSERT_LT(std::abs(k.x_m[s] - k.x_m.back()), 1e-4 * d_stop) << "moves at t = " << k.t_s[s];
    ASSERT_LT(std::abs(k.v_m_s[s]), 1e-3 * v0) << "moves at t = " << k.t_s[s];
  }
  const TrackDifference lig =
      difference(k, liggghts_track("rolling_plane_liggghts.txt"), c.time_step_s);
  EXPECT_LT(lig.x_m, 2e-3 * d_stop) << "against LIGGGHTS";
  EXPECT_LT(lig.v_m_s, 5e-3 * v0) << "against LIGGGHTS";
  std::printf("rolling on a plane against LIGGGHTS: max |dx| = %.3g m, max |dv| = %.3g m/s\n",
              lig.x_m, lig.v_m_s);
  std::printf(
      "rolling on a plane: deceleration %.6f m/s^2 (theory %.6f), stops after %.6f s "
      "(%.6f), at %.6f m (%.6f)\n",
      -slope(k, 0.1 * t_stop, 0.9 * t_stop), a, t_measured, t_stop, k.x_m.back() - x0, d_stop);
}

// The case's sphere at rest on the plane, gravity tilted by theta about y.
Track on_incline(double theta_rad, CaseConfig& c, std::vector<ParticleSpec>& specs) {
  c = rolling_case();
  const double g = c.gravity.norm();
  c.gravity = Vec3(g * std::sin(theta_rad), 0, -g * std::cos(theta_rad));
  specs = generate_particles(c);
  specs[0].velocity.setZero();
  specs[0].angular_velocity.setZero();
  return run(c, specs);
}

TEST(RollingResistance, SphereOnAnInclineRestsBelowAtanMuRAndRollsAbove) {
  const CaseConfig plain = rolling_case();
  const double mu_r =
      plain.contacts.wall_rolling_friction.value_or(plain.contacts.rolling_friction);
  const double critical = std::atan(mu_r);
  {
    CaseConfig c;
    std::vector<ParticleSpec> specs;
    const Track k = on_incline(0.8 * critical, c, specs);
    const double r = specs[0].radius_m;
    // Elastic rolling only: the rolling spring's angle M / k_r is of order 1e-5 rad here.
    EXPECT_LT(std::abs(k.x_m.back() - specs[0].position.x()), 1e-3 * r) << "rolled away";
    const std::size_t half = k.t_s.size() / 2;
    EXPECT_LT(std::abs(k.x_m.back() - k.x_m[half]), 1e-4 * r) << "creeps";
    const TrackDifference lig =
        difference(k, liggghts_track("incline_0.8_liggghts.txt"), c.time_step_s);
    EXPECT_LT(lig.x_m, 1e-3 * r) << "against LIGGGHTS";
    std::printf(
        "incline at 0.8 atan(mu_r): moved %.3g m in %.2f s; against LIGGGHTS max |dx| = "
        "%.3g m, max |dv| = %.3g m/s\n",
        k.x_m.back() - specs[0].position.x(), k.t_s.back(), lig.x_m, lig.v_m_s);
  }
  for (const double factor : {1.25, 2.0}) {
    CaseConfig c;
    std::vector<ParticleSpec> specs;
    const double theta = factor * critical;
    const Track k = on_incline(theta, c, specs);
    const double g = c.gravity.norm();
    const double a = 5.0 / 7.0 * g * (std::sin(theta) - mu_r * std::cos(theta));
    const double t_end = k.t_s.back();
    EXPECT_NEAR(slope(k, 0.2 * t_end, t_end), a, 0.01 * a) << factor << " atan(mu_r)";
    EXPECT_NEAR(k.x_m.back() - specs[0].position.x(), 0.5 * a * t_end * t_end,
                0.02 * 0.5 * a * t_end * t_end)
        << factor << " atan(mu_r)";
    const TrackDifference lig = difference(
        k,
        liggghts_track("incline_" + std::string(factor == 2.0 ? "2.0" : "1.25") + "_liggghts.txt"),
        c.time_step_s);
    const double distance = 0.5 * a * t_end * t_end;
    EXPECT_LT(lig.x_m, 5e-3 * distance) << factor << " atan(mu_r) against LIGGGHTS";
    EXPECT_LT(lig.v_m_s, 5e-3 * a * t_end) << factor << " atan(mu_r) against LIGGGHTS";
    std::printf(
        "incline at %.2f atan(mu_r): acceleration %.6f m/s^2 (theory %.6f); against "
        "LIGGGHTS max |dx| = %.3g m, max |dv| = %.3g m/s\n",
        factor, slope(k, 0.2 * t_end, t_end), a, lig.x_m, lig.v_m_s);
  }
}

// Two of the case's spheres, 0.1 mm apart on the x axis, approaching at v_rel; the first spins
// about y. No walls, no gravity; a tenth of the case's step, for about 370 steps per contact.
struct PairRun {
  Vec3 w_a, w_b, angular_momentum_before, angular_momentum_after;
};
PairRun pair_impact(bool rolling, double v_rel, double spin) {
  CaseConfig c = rolling_case();
  c.walls.clear();
  c.gravity = Vec3::Zero();
  c.time_step_s /= 10;
  c.end_time_s = 2e-3;
  if (!rolling) {
    c.contacts.rolling = RollingModel::kNone;
    c.contacts.rolling_friction = 0;
    c.contacts.wall_rolling_friction.reset();
  }
  std::vector<ParticleSpec> specs(2, generate_particles(c)[0]);
  const double r = specs[0].radius_m;
  specs[1].id = 2;
  specs[0].position = Vec3(0.01, 0, 0.02);
  specs[1].position = Vec3(0.01 + 2 * r + 1e-4, 0, 0.02);
  specs[0].velocity = Vec3(0.5 * v_rel, 0, 0);
  specs[1].velocity = Vec3(-0.5 * v_rel, 0, 0);
  specs[0].angular_velocity = Vec3(0, spin, 0);
  specs[1].angular_velocity.setZero();
  Simulation sim(c, specs, MPI_COMM_WORLD);
  const auto angular_momentum = [&] {
    const ParticleStore& p = sim.particles();
    Vec3 l = Vec3::Zero();
    for (std::size_t i = 0; i < p.n_local(); ++i)
      l += p.mass_kg(i) * p.x[i].cross(p.v[i]) + p.inertia_kg_m2(i) * p.w[i];
    return l;
  };
  PairRun run;
  run.angular_momentum_before = angular_momentum();
  while (sim.time_s() < c.end_time_s) sim.step();
  const ParticleStore& p = sim.particles();
  EXPECT_GT((p.x[1] - p.x[0]).norm(), p.radius[0] + p.radius[1]) << "still touching";
  const std::size_t a = p.id[0] == 1 ? 0 : 1;
  run.w_a = p.w[a];
  run.w_b = p.w[1 - a];
  run.angular_momentum_after = angular_momentum();
  return run;
}

TEST(RollingResistance, PairImpactTransfersTheRollingImpulseAndConservesAngularMomentum) {
  const double v_rel = 0.2, spin = 200;  // contact-point slip R w = 1 m/s: slides throughout
  const PairRun on = pair_impact(true, v_rel, spin), off = pair_impact(false, v_rel, spin);
  const CaseConfig c = rolling_case();
  const std::vector<ParticleSpec> one = generate_particles(c);
  const double r = one[0].radius_m;
  const double m = one[0].density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
  const double inertia = 0.4 * m * r * r;
  const double e = c.particle_material.restitution;
  // int max(F_n, 0) dt exceeds m* (1 + e) v_rel by the pulling tail: 3.4 % at e = 0.5
  // (docs/theory.md, "Contact law"); the rolling impulse lies between the two.
  const double impulse = c.contacts.rolling_friction * (0.5 * r) * (0.5 * m) * (1 + e) * v_rel;
  const double dw_a = on.w_a.y() - off.w_a.y(), dw_b = on.w_b.y() - off.w_b.y();
  EXPECT_GT(-inertia * dw_a, 0.99 * impulse) << "rolling impulse on the spinning sphere";
  EXPECT_LT(-inertia * dw_a, 1.04 * impulse) << "rolling impulse on the spinning sphere";
  EXPECT_NEAR(inertia * dw_b, -inertia * dw_a, 1e-3 * impulse) << "equal and opposite";
  for (const PairRun* run : {&on, &off})
    EXPECT_LT((run->angular_momentum_after - run->angular_momentum_before).norm(),
              1e-6 * run->angular_momentum_before.norm());
  std::printf(
      "pair impact: rolling impulse %.6g N m s on the spinning sphere, %.6g on the other "
      "(mu_r R* m* (1 + e) v_rel = %.6g); angular momentum change %.3g of %.3g kg m^2/s\n",
      -inertia * dw_a, inertia * dw_b, impulse,
      (on.angular_momentum_after - on.angular_momentum_before).norm(),
      on.angular_momentum_before.norm());
}

}  // namespace
}  // namespace grainflow
