// Chung & Ooi (2011, Granular Matter 13:643-656) Tests 1, 2, 3, 4, 7 and 8 against their analytic
// results. Each reads its case file under tests/data/validation_cases (the engine's reader and
// particle sources: a data file with a Velocities section, or a lattice with initial_velocity)
// and steps the engine's Simulation, measuring the contact step by step. The expected values are
// computed here from the materials, not by the engine:
//   Tests 1, 2 (elastic normal impact, sphere-sphere and sphere-rigid plane): Hertz's maximum
//     overlap and force, contact time, and the overlap-time curve from the energy integral
//     t(d) = int_0^d dx / sqrt(v^2 - 16/15 E* sqrt(R*) x^(5/2) / m*) (Johnson 1985, ch. 11);
//   Test 3 (normal restitution): v_n' / v_n = e for each e;
//   Test 4 (oblique impact on a plane at constant normal velocity): rigid-body sliding,
//     v_t' = v_t - mu (1 + e) v_n, w' = 5 mu (1 + e) v_n / (2 R), when v_t >= 7/2 mu (1 + e) v_n,
//     for every tangential model; the Coulomb bound on the tangential impulse below that;
//   Test 7 (normal impact with spin): rigid-body sliding, v_t' = mu (1 + e) v_n, w' = w0 -
//     5 mu (1 + e) v_n / (2 R) (signs with w0), when |R w0| >= 7/2 mu (1 + e) v_n, for every
//     tangential model; the Coulomb bound on the tangential impulse below that;
//   Test 8 (impact at constant v_n and v_t with spin): rigid-body sliding with the initial slip
//     c0 = v_t - R w0 of either sign, v_t' = v_t - mu (1 + e) v_n sgn c0, w' = w0 + 5 mu (1 + e)
//     v_n / (2 R) sgn c0, when |c0| >= 7/2 mu (1 + e) v_n; for every spin the angular momentum
//     balance I dw = -m int (R - d) f dt with m dv = int f dt, so |dw + 5 dv / (2 R)| <=
//     5/2 d_max mu (1 + e) v_n / R^2 (d_max: Hertz's elastic maximum overlap); the Coulomb bound
//     and the sign of the tangential impulse below the sliding limit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include "engine/case_reader.hpp"
#include "engine/particle_generator.hpp"
#include "engine/simulation.hpp"

namespace grainflow {
namespace {

namespace fs = std::filesystem;

fs::path case_file(const std::string& name) {
  const char* dir = std::getenv("GRAINFLOW_VALIDATION_CASES");
  return fs::path(dir != nullptr ? dir : GRAINFLOW_VALIDATION_CASES) / (name + ".toml");
}

std::size_t index_of(const ParticleStore& p, std::uint64_t id) {
  for (std::size_t i = 0; i < p.n_local(); ++i)
    if (p.id[i] == id) return i;
  ADD_FAILURE() << "particle " << id << " not found";
  return 0;
}

/// One contact's history: overlap and normal force at every step, start and end times.
struct Trace {
  std::vector<double> time_s, overlap_m, force_n;
  double t_start_s = 0, t_end_s = 0;
  bool ended = false;
};

/// Steps `sim` until the contact measured by `measure` (overlap, normal force on the particle)
/// has ended plus a few steps, at most `max_steps`.
Trace trace(Simulation& sim, const std::function<std::pair<double, double>()>& measure,
            std::int64_t max_steps) {
  Trace t;
  double previous = measure().first;
  int after = 0;
  const double dt = sim.time_step_s();
  while (sim.step_count() < max_steps && after < 5) {
    sim.step();
    const auto [overlap, force] = measure();
    const double now = sim.time_s();
    if (previous <= 0 && overlap > 0) t.t_start_s = now - dt * overlap / (overlap - previous);
    if (previous > 0 && overlap <= 0 && !t.ended) {
      t.ended = true;
      t.t_end_s = now - dt * overlap / (overlap - previous);
    }
    if (overlap > 0) {
      t.time_s.push_back(now);
      t.overlap_m.push_back(overlap);
      t.force_n.push_back(force);
    }
    if (t.ended) ++after;
    previous = overlap;
  }
  return t;
}

/// The Hertz impact of effective mass m, radius r, modulus E*, approach speed v.
struct Hertz {
  double m, r, e_star, v;
  double max_overlap() const {
    return std::pow(15 * m * v * v / (16 * e_star * std::sqrt(r)), 0.4);
  }
  double force(double d) const { return 4.0 / 3.0 * e_star * std::sqrt(r) * std::pow(d, 1.5); }
  /// Time from first touch to overlap s * max_overlap (s < 1), by the energy integral in
  /// x = s' d_max: t = d_max / v int_0^s ds' / sqrt(1 - s'^(5/2)) (midpoint rule, 20000 cells).
  double time_to(double s) const {
    constexpr int kCells = 20000;
    double sum = 0;
    for (int k = 0; k < kCells; ++k) {
      const double x = s * (k + 0.5) / kCells;
      sum += 1 / std::sqrt(1 - std::pow(x, 2.5));
    }
    return max_overlap() / v * sum * s / kCells;
  }
  double contact_time() const {
    const double integral = std::sqrt(std::numbers::pi) * std::tgamma(1.4) / std::tgamma(0.9);
    return 2 * integral * max_overlap() / v;
  }
};

/// Overlap at time t by linear interpolation of the trace.
double overlap_at(const Trace& t, double time) {
  const auto it = std::lower_bound(t.time_s.begin(), t.time_s.end(), time);
  if (it == t.time_s.begin() || it == t.time_s.end()) return std::nan("");
  const std::size_t k = static_cast<std::size_t>(it - t.time_s.begin());
  const double w = (time - t.time_s[k - 1]) / (t.time_s[k] - t.time_s[k - 1]);
  return (1 - w) * t.overlap_m[k - 1] + w * t.overlap_m[k];
}

void expect_hertz(const Trace& t, const Hertz& h, const std::string& what) {
  ASSERT_TRUE(t.ended) << what << ": the contact did not end";
  const double d_max = *std::max_element(t.overlap_m.begin(), t.overlap_m.end());
  const double f_max = *std::max_element(t.force_n.begin(), t.force_n.end());
  // ~800 steps per contact: the sampled peak is within (pi / 800)^2 / 2 = 8e-6 of the true one,
  // and Verlet's error is O(dt^2); measured deviations are ~1e-6, the bounds 1e-4.
  EXPECT_NEAR(d_max, h.max_overlap(), 1e-4 * h.max_overlap()) << what;
  EXPECT_NEAR(f_max, h.force(h.max_overlap()), 2e-4 * h.force(h.max_overlap())) << what;
  EXPECT_NEAR(t.t_end_s - t.t_start_s, h.contact_time(), 1e-4 * h.contact_time()) << what;
  // The loading half of the overlap-time (hence force-time) curve.
  double worst = 0;
  for (double s = 0.1; s < 0.95; s += 0.1) {
    const double d = overlap_at(t, t.t_start_s + h.time_to(s));
    EXPECT_NEAR(d, s * h.max_overlap(), 1e-4 * h.max_overlap()) << what << " at s = " << s;
    worst = std::max(worst, std::abs(d - s * h.max_overlap()) / h.max_overlap());
  }
  // For docs/validation.md: the relative deviations from Hertz.
  std::printf("%s: d_max %+.2e, F_max %+.2e, t_c %+.2e, overlap-time curve %.2e (relative)\n",
              what.c_str(), d_max / h.max_overlap() - 1, f_max / h.force(h.max_overlap()) - 1,
              (t.t_end_s - t.t_start_s) / h.contact_time() - 1, worst);
}

// ---- Test 1: two identical spheres, each at 10 m/s. ----
TEST(ChungOoiTest1, ElasticImpactOfTwoSpheresIsHertz) {
  for (const std::string material : {"glass", "limestone"}) {
    const CaseConfig c = read_case_file(case_file("chung_ooi_test1_" + material));
    const std::vector<ParticleSpec> specs = generate_particles(c);
    ASSERT_EQ(specs.size(), 2u);
    Simulation sim(c, specs, MPI_COMM_WORLD);
    const auto measure = [&] {
      const ParticleStore& p = sim.particles();
      const std::size_t a = index_of(p, 1), b = index_of(p, 2);
      const double overlap = p.radius[a] + p.radius[b] - (p.x[b] - p.x[a]).norm();
      return std::pair{overlap, -p.force_n(a).x()};  // the push on sphere 1 is along -x
    };
    const Trace t = trace(sim, measure, 4000);
    const MaterialConfig& m = c.particle_material;
    const double r = specs[0].radius_m;
    const double mass = m.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    // Equal spheres: R* = r/2, m* = m/2, 1/E* = 2 (1 - nu^2)/E; approach speed 20 m/s.
    const Hertz h{mass / 2, r / 2,
                  m.youngs_modulus_pa / (2 * (1 - m.poisson_ratio * m.poisson_ratio)), 20.0};
    expect_hertz(t, h, material);
    const ParticleStore& p = sim.particles();
    EXPECT_NEAR(p.v[index_of(p, 1)].x(), -10.0, 1e-3) << material << ": elastic rebound";
  }
}

// ---- Test 2: a sphere on a rigid plane at 0.2 m/s. ----
TEST(ChungOoiTest2, ElasticImpactOnARigidPlaneIsHertz) {
  for (const std::string material : {"aluminium", "magnesium"}) {
    const CaseConfig c = read_case_file(case_file("chung_ooi_test2_" + material));
    const std::vector<ParticleSpec> specs = generate_particles(c);
    ASSERT_EQ(specs.size(), 1u);
    ASSERT_EQ(specs[0].velocity, Vec3(0, 0, -0.2)) << "particles.initial_velocity";
    Simulation sim(c, specs, MPI_COMM_WORLD);
    const auto measure = [&] {
      const ParticleStore& p = sim.particles();
      return std::pair{p.radius[0] - p.x[0].z(), p.force_n(0).z()};
    };
    const Trace t = trace(sim, measure, 4000);
    const MaterialConfig& m = c.particle_material;
    const double r = specs[0].radius_m;
    const double mass = m.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
    const Hertz h{mass, r, m.youngs_modulus_pa / (1 - m.poisson_ratio * m.poisson_ratio), 0.2};
    expect_hertz(t, h, material);
    EXPECT_NEAR(sim.particles().v[0].z(), 0.2, 2e-4) << material << ": elastic rebound";
  }
}

// ---- Test 3: normal restitution for several e. ----
TEST(ChungOoiTest3, NormalReboundIsTheRestitutionCoefficient) {
  for (const double e : {0.1, 0.3, 0.5, 0.7, 0.9, 0.98}) {
    CaseConfig c = read_case_file(case_file("chung_ooi_test3"));
    c.contacts.wall_restitution = e;
    Simulation sim(c, generate_particles(c), MPI_COMM_WORLD);
    while (sim.time_s() < c.end_time_s) sim.step();
    const ParticleStore& p = sim.particles();
    ASSERT_GT(p.x[0].z(), p.radius[0]) << "still touching at e = " << e;
    EXPECT_NEAR(p.v[0].z() / 3.9, e, 1e-3) << "e = " << e;  // ~1300 steps per contact
    std::printf("Test 3: e = %.2f: rebound %.5f\n", e, p.v[0].z() / 3.9);
  }
}

const std::vector<TangentialModel> kModels = {
    TangentialModel::kHistory, TangentialModel::kMindlinForce, TangentialModel::kMindlinRescale,
    TangentialModel::kMindlinRescaleForce};

/// Runs a case to its end with the given tangential model; returns the initial particles.
std::vector<ParticleSpec> run_to_end(const std::string& name, TangentialModel model,
                                     std::unique_ptr<Simulation>& sim, CaseConfig& c) {
  c = read_case_file(case_file(name));
  c.contacts.tangential = model;
  std::vector<ParticleSpec> specs = generate_particles(c);
  sim = std::make_unique<Simulation>(c, specs, MPI_COMM_WORLD);
  while (sim->time_s() < c.end_time_s) sim->step();
  return specs;
}

// ---- Test 4: a sphere on a plane, v_n = 5 m/s, v_t = 0.5-20 m/s. ----
TEST(ChungOoiTest4, ObliqueImpactOnAPlaneSlidesAsARigidBody) {
  for (const TangentialModel model : kModels) {
    std::unique_ptr<Simulation> sim;
    CaseConfig c;
    const std::vector<ParticleSpec> specs = run_to_end("chung_ooi_test4", model, sim, c);
    const double mu = *c.contacts.wall_friction, e = *c.contacts.wall_restitution;
    const ParticleStore& p = sim->particles();
    for (const ParticleSpec& s : specs) {
      const std::size_t i = index_of(p, s.id);
      const double v_t = s.velocity.x(), v_n = -s.velocity.z(), r = s.radius_m;
      const double impulse = mu * (1 + e) * v_n;  // per unit mass
      const std::string what =
          "v_t = " + std::to_string(v_t) + " m/s, model " + std::to_string(static_cast<int>(model));
      ASSERT_GT(p.x[i].z(), r) << what << ": still touching";
      EXPECT_NEAR(p.v[i].z() / v_n, e, 1e-3) << what;
      if (v_t >= 1.2 * 3.5 * impulse) {
        EXPECT_NEAR(p.v[i].x(), v_t - impulse, 0.01 * impulse) << what;
        EXPECT_NEAR(p.w[i].y(), 2.5 * impulse / r, 0.01 * 2.5 * impulse / r) << what;
      } else {
        EXPECT_LE(v_t - p.v[i].x(), impulse * (1 + 1e-9)) << what << ": Coulomb bound";
        EXPECT_GT(v_t - p.v[i].x(), 0) << what << ": friction opposes the slip";
      }
    }
  }
}

// ---- Test 7: normal impact with spin. ----
TEST(ChungOoiTest7, SpinningSphereSlidesAsARigidBodyForEveryTangentialModel) {
  for (const TangentialModel model :
       {TangentialModel::kHistory, TangentialModel::kMindlinForce, TangentialModel::kMindlinRescale,
        TangentialModel::kMindlinRescaleForce}) {
    CaseConfig c = read_case_file(case_file("chung_ooi_test7"));
    c.contacts.tangential = model;
    const std::vector<ParticleSpec> specs = generate_particles(c);
    Simulation sim(c, specs, MPI_COMM_WORLD);
    while (sim.time_s() < c.end_time_s) sim.step();
    const double mu = *c.contacts.wall_friction, e = *c.contacts.wall_restitution, v_n = 3.9;
    const double impulse = mu * (1 + e) * v_n;  // the largest tangential impulse per unit mass
    const ParticleStore& p = sim.particles();
    for (const ParticleSpec& s : specs) {
      const std::size_t i = index_of(p, s.id);
      const double w0 = s.angular_velocity.y(), r = s.radius_m;
      ASSERT_GT(p.x[i].z(), r) << "still touching";
      const std::string what =
          "w0 = " + std::to_string(w0) + " rad/s, model " + std::to_string(static_cast<int>(model));
      if (std::abs(r * w0) >= 1.2 * 3.5 * impulse) {  // slides throughout, with a margin
        const double sign = w0 > 0 ? 1.0 : -1.0;
        EXPECT_NEAR(p.v[i].x(), sign * impulse, 0.01 * impulse) << what;
        const double w_after = w0 - sign * 2.5 * impulse / r;
        EXPECT_NEAR(p.w[i].y(), w_after, 0.01 * 2.5 * impulse / r) << what;
      } else {
        EXPECT_LE(std::abs(p.v[i].x()), impulse * (1 + 1e-9)) << what << ": Coulomb bound";
        EXPECT_GT(p.v[i].x() * w0, 0) << what << ": friction pulls along the spin";
      }
    }
  }
}

// ---- Test 8: v_n = 3.9 m/s, v_t = 2 m/s, spin -4000 to 4000 rad/s. ----
TEST(ChungOoiTest8, SpinAgainstAndAlongTheSlideForEveryTangentialModel) {
  for (const TangentialModel model : kModels) {
    std::unique_ptr<Simulation> sim;
    CaseConfig c;
    const std::vector<ParticleSpec> specs = run_to_end("chung_ooi_test8", model, sim, c);
    const double mu = *c.contacts.wall_friction, e = *c.contacts.wall_restitution;
    const ParticleStore& p = sim->particles();
    const MaterialConfig &mp = c.particle_material, &mw = c.wall_material;
    const double e_star = 1 / ((1 - mp.poisson_ratio * mp.poisson_ratio) / mp.youngs_modulus_pa +
                               (1 - mw.poisson_ratio * mw.poisson_ratio) / mw.youngs_modulus_pa);
    for (const ParticleSpec& s : specs) {
      const std::size_t i = index_of(p, s.id);
      const double v_t = s.velocity.x(), v_n = -s.velocity.z(), r = s.radius_m;
      const double w0 = s.angular_velocity.y();
      const double mass = s.density_kg_m3 * 4.0 / 3.0 * std::numbers::pi * r * r * r;
      const double arm_shortening = Hertz{mass, r, e_star, v_n}.max_overlap() / r;
      const double impulse = mu * (1 + e) * v_n;  // the largest tangential impulse per unit mass
      const double slip = v_t - r * w0;           // of the contact point, before the impact
      const double sliding_spin = 2.5 * impulse / r;
      const std::string what = "w0 = " + std::to_string(w0) +
                               " rad/s (R w0 / v_t = " + std::to_string(r * w0 / v_t) +
                               "), model " + std::to_string(static_cast<int>(model));
      ASSERT_GT(p.x[i].z(), r) << what << ": still touching";
      EXPECT_NEAR(p.v[i].z() / v_n, e, 1e-3) << what;
      const double dv = p.v[i].x() - v_t, dw = p.w[i].y() - w0;
      // I dw = -m int (R - d) f dt (I = 2/5 m R^2): friction f, at the contact point R - d from
      // the centre, is the only torque; m dv = int f dt and int |f| dt <= the sliding impulse
      // (1 % for the pulling tail of the normal force, docs/theory.md).
      EXPECT_NEAR(dw, -2.5 * dv / r, 1.01 * arm_shortening * sliding_spin)
          << what << ": angular momentum, torque arm at most " << arm_shortening << " R shorter";
      const double sign = slip > 0 ? 1.0 : -1.0;
      if (std::abs(slip) >= 1.2 * 3.5 * impulse) {  // slides throughout, with a margin
        EXPECT_NEAR(dv, -sign * impulse, 0.01 * impulse) << what;
        EXPECT_NEAR(dw, sign * sliding_spin, 0.01 * sliding_spin) << what;
      } else {
        EXPECT_LE(std::abs(dv), impulse * (1 + 1e-9)) << what << ": Coulomb bound";
        if (slip != 0) {
          EXPECT_LT(dv * slip, 0) << what << ": friction opposes the slip";
        }
      }
      std::printf(
          "Test 8 (model %d): R w0/v_t = %+.3f: v_t'/v_t = %.4f, w' = %.1f rad/s, "
          "contact point v_t' - R w' = %+.4f m/s (before %+.4f)\n",
          static_cast<int>(model), r * w0 / v_t, p.v[i].x() / v_t, p.w[i].y(),
          p.v[i].x() - r * p.w[i].y(), slip);
    }
  }
}

}  // namespace
}  // namespace grainflow
