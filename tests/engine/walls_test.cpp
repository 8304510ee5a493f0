// Polygon walls: nearest points, inclined faces with friction, shared edges, gates.
#include "engine/walls.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "engine/material.hpp"
#include "engine/simulation.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

using testing::sphere;
using testing::test_case;
using testing::test_material;

PolygonWall unit_square() {
  return PolygonWall("sq", {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, {});
}

TEST(PolygonWall, NearestPointInsideTheFaceIsTheProjection) {
  const WallPoint w = unit_square().closest_point({0.3, 0.6, 0.25});
  EXPECT_TRUE(w.on_face_interior);
  EXPECT_NEAR((w.point - Vec3(0.3, 0.6, 0)).norm(), 0, 1e-15);
}

TEST(PolygonWall, NearestPointBeyondAnEdgeOrCornerIsOnTheBoundary) {
  const WallPoint edge = unit_square().closest_point({1.5, 0.5, -0.2});
  EXPECT_FALSE(edge.on_face_interior);
  EXPECT_NEAR((edge.point - Vec3(1, 0.5, 0)).norm(), 0, 1e-15);
  const WallPoint corner = unit_square().closest_point({-1, -2, 3});
  EXPECT_FALSE(corner.on_face_interior);
  EXPECT_NEAR((corner.point - Vec3(0, 0, 0)).norm(), 0, 1e-15);
}

TEST(PolygonWall, WindingDoesNotMatter) {
  const PolygonWall reversed("r", {{0, 1, 0}, {1, 1, 0}, {1, 0, 0}, {0, 0, 0}}, {});
  const WallPoint w = reversed.closest_point({0.5, 0.5, -1});
  EXPECT_TRUE(w.on_face_interior);
  EXPECT_NEAR(reversed.distance({0.5, 0.5, -1}), 1.0, 1e-15);
}

TEST(PolygonWall, GateIsPresentOnlyBeforeItsRemovalTime) {
  const PolygonWall gate("gate", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, 0.25);
  EXPECT_TRUE(gate.present_at(0.2499));
  EXPECT_FALSE(gate.present_at(0.25));
}

// A sphere released on an incline of angle theta: it rolls without slipping, accelerating at
// (5/7) g sin(theta), when mu >= (2/7) tan(theta); otherwise it slides at g (sin - mu cos)
// (rigid-body mechanics of a solid sphere). Returns the measured acceleration along the slope.
double incline_acceleration(double theta_deg, double mu, double* spin_ratio) {
  const double theta = theta_deg * std::numbers::pi / 180;
  const double r = 1e-3, g = 9.81;
  // A stiff material keeps the overlap, and so the lever-arm error, below 1e-3 R.
  CaseConfig c = test_case(test_material(0.5, mu, 1e9), 2e-7, IntegratorKind::kVelocityVerlet);
  c.gravity = Vec3(0, 0, -g);
  // Incline through the origin, rising along +x; downhill is -x.
  const Vec3 down(-std::cos(theta), 0, -std::sin(theta));
  const Vec3 normal(-std::sin(theta), 0, std::cos(theta));
  const double h = 0.09;
  const auto on_plane = [&](double s, double y) {
    return Vec3(s * std::cos(theta), y, s * std::sin(theta));
  };
  c.walls.push_back(
      {"incline", {on_plane(-h, -h), on_plane(h, -h), on_plane(h, h), on_plane(-h, h)}, {}});
  // Start resting on the plane at its Hertz overlap, roughly: the first steps settle it.
  Simulation sim(c, {sphere(1, r, on_plane(0.03, 0) + 0.9999 * r * normal)}, MPI_COMM_WORLD);
  sim.run_until(0.01);  // settle the normal overlap and start moving
  const double t0 = sim.time_s();
  const double s0 = sim.particles().v[0].dot(down);
  sim.run_until(0.03);
  const double a = (sim.particles().v[0].dot(down) - s0) / (sim.time_s() - t0);
  // Rolling: omega R equals the speed; sliding: less.
  const Vec3 axis = normal.cross(down);
  *spin_ratio = sim.particles().w[0].dot(axis) * r / sim.particles().v[0].dot(down);
  return a;
}

TEST(InclinedWall, SphereRollsWithoutSlippingWhenFrictionSuffices) {
  double spin = 0;
  const double a = incline_acceleration(20, 0.5, &spin);  // (2/7) tan 20 = 0.104 < 0.5
  const double expected = 5.0 / 7.0 * 9.81 * std::sin(20 * std::numbers::pi / 180);
  EXPECT_NEAR(a / expected, 1.0, 0.01);  // 1 %: a spring-held contact creeps very little
  EXPECT_NEAR(spin, 1.0, 0.02);          // omega R = v: pure rolling
}

TEST(InclinedWall, SphereSlidesWhenFrictionIsTooLow) {
  double spin = 0;
  const double theta = 40 * std::numbers::pi / 180;
  const double a = incline_acceleration(40, 0.1, &spin);  // (2/7) tan 40 = 0.24 > 0.1
  const double expected = 9.81 * (std::sin(theta) - 0.1 * std::cos(theta));
  EXPECT_NEAR(a / expected, 1.0, 0.01);
  // Friction spins it up at 5/2 mu g cos / R while it slides: omega R / v is constant.
  const double spin_expected =
      2.5 * 0.1 * std::cos(theta) / (std::sin(theta) - 0.1 * std::cos(theta));
  EXPECT_NEAR(spin, spin_expected, 0.02);
}

// A sphere at rest on the shared edge of two coplanar squares must feel one floor, not two:
// its equilibrium overlap is Hertz's for a single contact.
TEST(SharedEdge, SphereOnTheSeamOfTwoFacesFeelsOneFloor) {
  const double r = 1e-3, g = 9.81;
  const MaterialConfig m = test_material(0.3, 0.4);
  CaseConfig c = test_case(m, 2e-6, IntegratorKind::kVelocityVerlet);
  c.gravity = Vec3(0, 0, -g);
  c.walls.push_back(
      {"left", {{-0.05, -0.05, 0}, {0, -0.05, 0}, {0, 0.05, 0}, {-0.05, 0.05, 0}}, {}});
  c.walls.push_back(
      {"right", {{0, -0.05, 0}, {0.05, -0.05, 0}, {0.05, 0.05, 0}, {0, 0.05, 0}}, {}});
  Simulation sim(c, {sphere(1, r, {0, 0, r})}, MPI_COMM_WORLD);
  sim.run_until(0.05);
  const double mass = sim.particles().mass_kg(0);
  const double e_star = combine(m, m).effective_youngs_pa;
  // F = 4/3 E* sqrt(R) d^(3/2) = m g (Hertz).
  const double expected = std::pow(3 * mass * g / (4 * e_star * std::sqrt(r)), 2.0 / 3.0);
  const double overlap = r - sim.particles().x[0].z();
  EXPECT_NEAR(overlap / expected, 1.0, 0.01);
  EXPECT_EQ(sim.particles().contacts[0], 1);
}

// The faces of a closed box [-10, 0]^3 mm meeting at the outer corner (0, 0, 0).
CaseConfig corner_case() {
  CaseConfig c = test_case(test_material(0.5, 0.4), 1e-6, IntegratorKind::kVelocityVerlet);
  WallConfig box_faces[] = {
      {"+x", {{0, -0.01, -0.01}, {0, 0, -0.01}, {0, 0, 0}, {0, -0.01, 0}}, {}},
      {"+y", {{-0.01, 0, -0.01}, {0, 0, -0.01}, {0, 0, 0}, {-0.01, 0, 0}}, {}},
      {"+z", {{-0.01, -0.01, 0}, {0, -0.01, 0}, {0, 0, 0}, {-0.01, 0, 0}}, {}},
  };
  for (const WallConfig& w : box_faces) c.walls.push_back(w);
  return c;
}

// Outside a box, near its outer edges and corner, a sphere touches the box at one point, which
// up to three faces see (their edge or corner); it must count, and push, once. Whatever the
// order of the walls.
TEST(SharedEdge, SphereAtTheOuterCornerOrEdgeOfABoxTouchesItOnce) {
  const double r = 1e-3;
  const Vec3 centres[] = {{0.4e-3, 0.4e-3, 0.4e-3},  {-0.2e-3, 0.4e-3, 0.4e-3},
                          {0.4e-3, -0.2e-3, 0.4e-3}, {0.4e-3, 0.4e-3, -0.2e-3},
                          {-3e-3, 0.5e-3, 0.5e-3},   {0.6e-3, -4e-3, 0.3e-3}};
  for (bool reversed : {false, true}) {
    CaseConfig c = corner_case();
    if (reversed) std::reverse(c.walls.begin(), c.walls.end());
    for (const Vec3& x : centres) {
      SCOPED_TRACE(::testing::Message() << x.transpose() << (reversed ? " reversed" : ""));
      Simulation sim(c, {sphere(1, r, x)}, MPI_COMM_WORLD);
      sim.step();
      EXPECT_EQ(sim.particles().contacts[0], 1);
      // The single contact pushes straight away from the box's nearest point.
      const Vec3 nearest = x.cwiseMin(Vec3::Zero()).cwiseMax(Vec3::Constant(-0.01));
      const Vec3 away = (x - nearest).normalized();
      EXPECT_GT(sim.particles().force_n(0).normalized().dot(away), 1 - 1e-9);
    }
  }
}

// Inside a box, in its inner corner, a sphere touches all three faces.
TEST(SharedEdge, SphereInAnInnerCornerTouchesEveryFace) {
  CaseConfig c = corner_case();
  Simulation sim(c, {sphere(1, 1e-3, {-0.9e-3, -0.9e-3, -0.9e-3})}, MPI_COMM_WORLD);
  sim.step();
  EXPECT_EQ(sim.particles().contacts[0], 3);
}

TEST(Gate, ParticleFallsOnceTheGateIsRemoved) {
  const double r = 1e-3;
  CaseConfig c = test_case(test_material(0.3, 0.4), 2e-6, IntegratorKind::kVelocityVerlet);
  c.gravity = Vec3(0, 0, -9.81);
  c.walls.push_back(
      {"gate", {{-0.05, -0.05, 0}, {0.05, -0.05, 0}, {0.05, 0.05, 0}, {-0.05, 0.05, 0}}, 0.02});
  Simulation sim(c, {sphere(1, r, {0, 0, r})}, MPI_COMM_WORLD);
  sim.run_until(0.019);
  EXPECT_GT(sim.particles().x[0].z(), 0.9 * r);  // held
  sim.run_until(0.04);
  EXPECT_LT(sim.particles().x[0].z(), 0.0);  // fell through where the gate was
}

}  // namespace
}  // namespace grainflow
