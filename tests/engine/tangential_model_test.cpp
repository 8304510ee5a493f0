// The four tangential models of the contact law against their defining equations, evaluated
// step by step by hand: the total form F = -k_t(a) xi (history), the incremental force
// dF = -k_t(a) v_t dt (Thornton et al. 2013, Powder Technol. 223, eq. 18; LAMMPS mindlin/force),
// and the rescale variants that scale the spring by a/a_old while the contact unloads (LAMMPS
// mindlin_rescale). The default (history) must stay bit-identical to the law before the models
// existed.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/contact_model.hpp"
#include "engine/material.hpp"
#include "support/hertz.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

constexpr double kRadius = 1.075e-3;
constexpr double kDt = 1e-7;

PairMaterial pair(TangentialModel model, double mu = 0.4) {
  PairMaterial p = combine(testing::test_material(0.5, mu), testing::test_material(0.5, mu));
  p.tangential = model;
  return p;
}

ContactKinematics contact(double overlap, const Vec3& v_rel) {
  ContactKinematics c;
  c.normal = Vec3::UnitZ();
  c.overlap_m = overlap;
  c.relative_velocity = v_rel;
  c.effective_radius_m = kRadius;
  c.effective_mass_kg = testing::sphere_mass(kRadius);
  return c;
}

double k_t(const PairMaterial& p, double overlap) {
  return 8 * p.effective_shear_pa * std::sqrt(kRadius * overlap);
}

// The law before issue 13 (total form only), kept verbatim as the bit-identity reference.
ContactForce old_law(const PairMaterial& m, const ContactKinematics& c, Vec3& spring, double dt) {
  const double damping_prefactor = -2 * std::sqrt(5.0 / 6.0) * m.beta;
  const double sqrt_two_e = std::sqrt(2 * m.effective_youngs_pa);
  const double sqrt_eight_g = std::sqrt(8 * m.effective_shear_pa);
  const Vec3& n = c.normal;
  const double sqrt_rd = std::sqrt(c.effective_radius_m * c.overlap_m);
  const double k_n = 4.0 / 3.0 * m.effective_youngs_pa * sqrt_rd;
  const double kt = 8.0 * m.effective_shear_pa * sqrt_rd;
  const double damping_root = damping_prefactor * std::sqrt(c.effective_mass_kg * sqrt_rd);
  const double g_n = damping_root * sqrt_two_e;
  const double g_t = damping_root * sqrt_eight_g;
  const double v_n = c.relative_velocity.dot(n);
  const Vec3 v_t = c.relative_velocity - v_n * n;
  ContactForce f;
  f.normal_n = k_n * c.overlap_m - g_n * v_n;
  const double old_length2 = spring.squaredNorm();
  spring -= spring.dot(n) * n;
  const double new_length2 = spring.squaredNorm();
  if (new_length2 > 0) spring *= std::sqrt(old_length2 / new_length2);
  spring += v_t * dt;
  f.tangential = -kt * spring - g_t * v_t;
  const double limit = m.friction * std::max(f.normal_n, 0.0);
  const double trial2 = f.tangential.squaredNorm();
  if (trial2 > limit * limit) {
    f.tangential *= limit / std::sqrt(trial2);
    spring = -f.tangential / kt;
  }
  return f;
}

TEST(TangentialModel, HistoryIsBitIdenticalToTheLawBeforeTheModels) {
  const PairMaterial m = pair(TangentialModel::kHistory);
  const HertzMindlin law(m);
  Vec3 spring = Vec3::Zero(), reference = Vec3::Zero();
  // Loading, sliding, a tilting normal and unloading: every branch of the law.
  for (int s = 0; s < 400; ++s) {
    ContactKinematics c = contact(1e-6 * (1 + std::sin(0.01 * s)) + 1e-8,
                                  Vec3(0.3 * std::cos(0.02 * s), 0.1, -0.2 * std::cos(0.01 * s)));
    c.normal = Vec3(0.01 * std::sin(0.03 * s), 0.0, 1.0).normalized();
    const ContactForce f = law.evaluate(c, spring, kDt);
    const ContactForce g = old_law(m, c, reference, kDt);
    ASSERT_EQ(f.normal_n, g.normal_n) << "step " << s;
    ASSERT_EQ(f.tangential, g.tangential) << "step " << s;
    ASSERT_EQ(spring, reference) << "step " << s;
  }
}

// Sticking (mu large), no damping, overlap growing step by step at a constant slip velocity.
struct Loading {
  std::vector<double> overlaps;
  double v_t = 0.05;
};
Loading loading() {
  Loading l;
  for (int s = 1; s <= 50; ++s) l.overlaps.push_back(2e-8 * s);
  return l;
}

double final_tangential_force(TangentialModel model, const Loading& l) {
  PairMaterial m = pair(model, 1e3);
  m.beta = 0;  // e = 1: no dashpot, the spring alone
  const HertzMindlin law(m);
  Vec3 spring = Vec3::Zero();
  double f_x = 0;
  for (double d : l.overlaps)
    f_x = law.evaluate(contact(d, Vec3(l.v_t, 0, -0.2)), spring, kDt).tangential.x();
  return f_x;
}

TEST(TangentialModel, HistoryCarriesTheCurrentStiffnessTimesTheWholeDisplacement) {
  const Loading l = loading();
  const PairMaterial m = pair(TangentialModel::kHistory);
  const double xi = l.v_t * kDt * static_cast<double>(l.overlaps.size());
  const double expected = -k_t(m, l.overlaps.back()) * xi;  // F = -k_t(a_now) xi
  EXPECT_NEAR(final_tangential_force(TangentialModel::kHistory, l), expected,
              1e-12 * std::abs(expected));
}

TEST(TangentialModel, MindlinForceSumsEachStepsStiffness) {
  const Loading l = loading();
  const PairMaterial m = pair(TangentialModel::kMindlinForce);
  double expected = 0;  // F = -sum_k k_t(a_k) v_t dt
  for (double d : l.overlaps) expected -= k_t(m, d) * l.v_t * kDt;
  EXPECT_NEAR(final_tangential_force(TangentialModel::kMindlinForce, l), expected,
              1e-12 * std::abs(expected));
  // While loading, the rescale variants are the plain ones.
  EXPECT_EQ(final_tangential_force(TangentialModel::kMindlinRescaleForce, l),
            final_tangential_force(TangentialModel::kMindlinForce, l));
  EXPECT_EQ(final_tangential_force(TangentialModel::kMindlinRescale, l),
            final_tangential_force(TangentialModel::kHistory, l));
}

// One unloading step with no slip: the stored spring is only rescaled, by a/a_old where a_old
// is the contact radius at the previous overlap d + v_n dt.
TEST(TangentialModel, RescaleShrinksTheSpringByTheContactRadiusRatioOnUnloading) {
  const double d = 4e-7, v_n = 0.3;
  const double ratio = std::sqrt(d / (d + v_n * kDt));  // a / a_old, a = sqrt(R* d)
  ASSERT_LT(ratio, 1.0);
  for (const TangentialModel model :
       {TangentialModel::kMindlinRescale, TangentialModel::kMindlinRescaleForce}) {
    PairMaterial m = pair(model, 1e3);
    m.beta = 0;
    const HertzMindlin law(m);
    const bool force = model == TangentialModel::kMindlinRescaleForce;
    const Vec3 stored(force ? -2e-3 : 1e-7, 0, 0);
    Vec3 spring = stored;
    const ContactForce f = law.evaluate(contact(d, Vec3(0, 0, v_n)), spring, kDt);
    EXPECT_NEAR(spring.x(), stored.x() * ratio, 1e-14 * std::abs(stored.x()));
    const double expected = force ? stored.x() * ratio : -k_t(m, d) * stored.x() * ratio;
    EXPECT_NEAR(f.tangential.x(), expected, 1e-12 * std::abs(expected));
  }
}

TEST(TangentialModel, SlidingForceModelStoresTheCoulombForce) {
  const HertzMindlin law(pair(TangentialModel::kMindlinForce, 0.4));
  Vec3 spring = Vec3::Zero();
  const ContactForce f = law.evaluate(contact(2e-6, Vec3(3.0, 0, -0.2)), spring, 1e-5);
  ASSERT_GT(f.normal_n, 0);
  EXPECT_NEAR(f.tangential.norm(), 0.4 * f.normal_n, 1e-12 * f.normal_n);
  EXPECT_EQ(spring, f.tangential);  // the spring alone carries the sliding force
}

}  // namespace
}  // namespace grainflow
