// Plane decomposition: ownership against the boxes, neighbours, plane validation, the rank grid
// and its input errors, and balanced planes against a brute-force weighted quantile (one rank).
#include "engine/decomposition.hpp"

#include <gtest/gtest.h>
#include <mpi.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "engine/errors.hpp"
#include "support/test_case.hpp"

namespace grainflow {
namespace {

using testing::test_case;
using testing::test_material;

// ---------------------------------------------------------------- brute-force references

struct Points {
  std::vector<double> x;
  std::vector<double> w;
  void add(double xi, double wi) {
    x.push_back(xi);
    w.push_back(wi);
  }
  double total() const {
    double s = 0;
    for (double wi : w) s += wi;
    return s;
  }
};

/// Weight of the points strictly below `plane`, points outside [lo, hi] taken at the nearer end.
double weight_below(const Points& p, double lo, double hi, double plane) {
  double s = 0;
  for (std::size_t i = 0; i < p.x.size(); ++i)
    if (std::clamp(p.x[i], lo, hi) < plane) s += p.w[i];
  return s;
}

/// The smallest |weight below a cut - target| any cut can reach: sort, walk the cumulative
/// weight, and only cut between distinct coordinates.
double best_deviation(const Points& p, double lo, double hi, double target) {
  std::vector<std::pair<double, double>> s;
  for (std::size_t i = 0; i < p.x.size(); ++i) s.emplace_back(std::clamp(p.x[i], lo, hi), p.w[i]);
  std::sort(s.begin(), s.end());
  double cum = 0, best = std::abs(target);
  for (std::size_t i = 0; i < s.size(); ++i) {
    cum += s[i].second;
    if (i + 1 == s.size() || s[i + 1].first != s[i].first)
      best = std::min(best, std::abs(cum - target));
  }
  return best;
}

std::vector<double> planes_of(const Points& p, double lo, double hi, int parts, double min_width) {
  return balanced_planes(p.x, p.w, lo, hi, parts, min_width, MPI_COMM_WORLD);
}

/// Ends exact, ascending, and every interior cut leaves below it a weight as near its target
/// k W / parts as any cut between the points could.
void expect_balanced(const Points& p, double lo, double hi, int parts,
                     const std::vector<double>& planes) {
  ASSERT_EQ(planes.size(), static_cast<std::size_t>(parts) + 1);
  EXPECT_EQ(planes.front(), lo);
  EXPECT_EQ(planes.back(), hi);
  const double total = p.total();
  for (int k = 1; k <= parts; ++k) {
    EXPECT_LT(planes[k - 1], planes[k]) << "k = " << k;
  }
  for (int k = 1; k < parts; ++k) {
    const double target = total * k / parts;
    EXPECT_LE(std::abs(weight_below(p, lo, hi, planes[k]) - target),
              best_deviation(p, lo, hi, target) + 1e-9 * total)
        << "cut " << k << " of " << parts << " at " << planes[k];
  }
}

// ---------------------------------------------------------------- balanced_planes

TEST(BalancedPlanes, UniformPointsGiveEvenlySpacedCuts) {
  constexpr int kN = 1000;
  Points p;
  for (int i = 0; i < kN; ++i) p.add((i + 0.5) / kN, 1.0);
  // Input order must not matter.
  std::mt19937_64 rng(7);
  std::vector<int> order(kN);
  for (int i = 0; i < kN; ++i) order[i] = i;
  std::shuffle(order.begin(), order.end(), rng);
  Points shuffled;
  for (int i : order) shuffled.add(p.x[i], p.w[i]);
  for (int parts : {1, 2, 3, 4, 7, 16}) {
    const std::vector<double> planes = planes_of(shuffled, 0, 1, parts, 1e-3);
    expect_balanced(p, 0, 1, parts, planes);
    for (int k = 0; k <= parts; ++k)
      EXPECT_NEAR(planes[k], static_cast<double>(k) / parts, 1.0 / kN) << parts << " parts";
  }
}

TEST(BalancedPlanes, WeightInTheBottomHalfPutsEveryCutThere) {
  constexpr int kN = 2000;
  Points p;
  for (int i = 0; i < kN; ++i) {
    const double x = -1 + 2 * (i + 0.5) / kN;  // uniform in [-1, 1]
    p.add(x, x < 0 ? 1.0 : 0.0);
  }
  for (int parts : {2, 3, 5, 8}) {
    const std::vector<double> planes = planes_of(p, -1, 1, parts, 1e-3);
    expect_balanced(p, -1, 1, parts, planes);
    // The k-th quantile of weight uniform on [-1, 0].
    for (int k = 1; k < parts; ++k)
      EXPECT_NEAR(planes[k], -1 + static_cast<double>(k) / parts, 2.0 / kN) << parts << " parts";
  }
}

TEST(BalancedPlanes, TwoClustersOfDifferentWeight) {
  // 300 points of weight 1 in [0.1, 0.2], 100 of weight 2 in [0.7, 0.8]: W = 500.
  Points p;
  for (int i = 0; i < 300; ++i) p.add(0.1 + 0.1 * (i + 0.5) / 300, 1.0);
  for (int i = 0; i < 100; ++i) p.add(0.7 + 0.1 * (i + 0.5) / 100, 2.0);
  const std::vector<double> planes = planes_of(p, 0, 1, 5, 1e-3);
  expect_balanced(p, 0, 1, 5, planes);
  // Targets 100, 200 in the first cluster (its thirds), 300 between the clusters, 400 in the
  // middle of the second.
  EXPECT_NEAR(planes[1], 0.1 + 0.1 / 3, 0.1 / 300);
  EXPECT_NEAR(planes[2], 0.1 + 0.2 / 3, 0.1 / 300);
  EXPECT_GT(planes[3], 0.2 - 0.1 / 300);
  EXPECT_LE(planes[3], 0.7);
  EXPECT_NEAR(planes[4], 0.75, 0.1 / 100);
  EXPECT_DOUBLE_EQ(weight_below(p, 0, 1, planes[3]), 300);
}

TEST(BalancedPlanes, RandomPointsMatchTheBruteForceQuantiles) {
  for (std::uint64_t seed = 1; seed <= 6; ++seed) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> x(-0.3, 0.7), w(0, 5);
    Points p;
    const int n = 50 + static_cast<int>(seed) * 200;
    for (int i = 0; i < n; ++i) p.add(x(rng), seed % 2 ? w(rng) : std::floor(w(rng)));
    for (int parts : {2, 3, 6, 11}) {
      const std::vector<double> planes = planes_of(p, -0.3, 0.7, parts, 1e-9);
      expect_balanced(p, -0.3, 0.7, parts, planes);
    }
  }
}

TEST(BalancedPlanes, PointsOnTheCutGoToTheSideThatBalancesBetter) {
  constexpr double kTol = 1e-6;  // 1e-3 of the minimum width: how near a point a cut may end
  // W = 5, target 2.5: the weight below is 1 with the middle point above the cut, 3 with it
  // below, so it belongs below; the owner of each point confirms it through the Decomposition.
  Points heavy_middle;
  heavy_middle.add(0.2, 1);
  heavy_middle.add(0.5, 2);
  heavy_middle.add(0.8, 2);
  std::vector<double> planes = planes_of(heavy_middle, 0, 1, 2, 1e-3);
  expect_balanced(heavy_middle, 0, 1, 2, planes);
  EXPECT_GT(planes[1], 0.5);
  EXPECT_LE(planes[1], 0.5 + kTol);
  Decomposition d({0, 0, 0}, {1, 1, 1}, {2, 1, 1}, 1e-3, 0);
  d.set_planes(0, planes);
  EXPECT_EQ(d.owner_of({0.5, 0.5, 0.5}), 0);

  // Mirror image: weight below 2 with the middle point above the cut, 4 with it below.
  Points light_middle;
  light_middle.add(0.2, 2);
  light_middle.add(0.5, 2);
  light_middle.add(0.8, 1);
  planes = planes_of(light_middle, 0, 1, 2, 1e-3);
  expect_balanced(light_middle, 0, 1, 2, planes);
  EXPECT_LE(planes[1], 0.5);
  EXPECT_GT(planes[1], 0.5 - kTol);
  d.set_planes(0, planes);
  EXPECT_EQ(d.owner_of({0.5, 0.5, 0.5}), 1);

  // Many points exactly on one coordinate move together.
  Points stack;
  for (int i = 0; i < 10; ++i) stack.add(0.25, 1);
  for (int i = 0; i < 10; ++i) stack.add(0.75, 1);
  planes = planes_of(stack, 0, 1, 4, 1e-3);
  expect_balanced(stack, 0, 1, 4, planes);
}

TEST(BalancedPlanes, ADeltaClusterGetsPlanesMinimumWidthApart) {
  constexpr double kW = 0.1, kTol = 1e-3 * kW;
  Points middle;
  for (int i = 0; i < 100; ++i) middle.add(0.5, 1);
  std::vector<double> planes = planes_of(middle, 0, 1, 4, kW);
  ASSERT_EQ(planes.size(), 5u);
  // The first cut (target 25 of 100) is best just below the cluster; the next two cannot come
  // closer than the minimum width, so they are pushed up above it, exactly kW apart.
  EXPECT_NEAR(planes[1], 0.5, kTol);
  EXPECT_NEAR(planes[2] - planes[1], kW, 1e-12);
  EXPECT_NEAR(planes[3] - planes[2], kW, 1e-12);
  for (int k = 1; k <= 4; ++k) EXPECT_GE(planes[k] - planes[k - 1], kW * (1 - 1e-9)) << k;
  EXPECT_EQ(planes.front(), 0);
  EXPECT_EQ(planes.back(), 1);

  // Near the top the cuts are pushed back down from hi: the top three boxes are kW wide.
  Points top;
  for (int i = 0; i < 100; ++i) top.add(0.97, 1);
  planes = planes_of(top, 0, 1, 4, kW);
  ASSERT_EQ(planes.size(), 5u);
  for (int k = 1; k <= 3; ++k) EXPECT_NEAR(planes[k], 1 - (4 - k) * kW, 1e-12) << k;
  for (int k = 1; k <= 4; ++k) EXPECT_GE(planes[k] - planes[k - 1], kW * (1 - 1e-9)) << k;

  // Exactly as many minimum-width boxes as fit: the planes are forced to the even spacing.
  planes = planes_of(top, 0, 1, 10, kW);
  for (int k = 0; k <= 10; ++k) EXPECT_NEAR(planes[k], k * kW, 1e-12) << k;

  // The Decomposition accepts all of these.
  Decomposition d({0, 0, 0}, {1, 1, 1}, {1, 1, 10}, kW, 0);
  EXPECT_NO_THROW(d.set_planes(2, planes));
}

TEST(BalancedPlanes, PointsOutsideCountAtTheNearerEnd) {
  constexpr double kW = 1e-3;
  Points p;
  for (int i = 0; i < 10; ++i) p.add(-0.5, 1);            // counts at lo = 0
  for (int i = 0; i < 10; ++i) p.add((i + 0.5) / 10, 1);  // inside
  for (int i = 0; i < 10; ++i) p.add(2.0, 1);             // counts at hi = 1
  const std::vector<double> planes = planes_of(p, 0, 1, 3, kW);
  expect_balanced(p, 0, 1, 3, planes);
  // The first box holds only the points at lo: its cut sits just above lo, widened to kW.
  EXPECT_NEAR(planes[1], kW, 1e-3 * kW);
  // The second holds the ten inside points; the third those at hi.
  EXPECT_GT(planes[2], 0.95);
  EXPECT_LE(planes[2], 0.95 + 1e-3 * kW);
}

TEST(BalancedPlanes, NoWeightGivesEvenPlanes) {
  Points zero;
  for (int i = 0; i < 100; ++i) zero.add(0.01 * i, 0.0);
  for (const Points& p : {zero, Points{}}) {
    const std::vector<double> planes = planes_of(p, -0.2, 0.4, 6, 0.01);
    ASSERT_EQ(planes.size(), 7u);
    for (int k = 0; k <= 6; ++k) EXPECT_NEAR(planes[k], -0.2 + 0.1 * k, 1e-15) << k;
    EXPECT_EQ(planes.front(), -0.2);
    EXPECT_EQ(planes.back(), 0.4);
  }
}

TEST(BalancedPlanes, RefusesImpossibleRequests) {
  Points p;
  p.add(0.5, 1);
  EXPECT_THROW(planes_of(p, 0, 1, 0, 0.1), std::invalid_argument);
  EXPECT_THROW(planes_of(p, 1, 1, 2, 0.1), std::invalid_argument);
  EXPECT_THROW(planes_of(p, 0, 1, 11, 0.1), std::invalid_argument);
  EXPECT_NO_THROW(planes_of(p, 0, 1, 10, 0.1));
  const std::vector<double> x{0.5, 0.6}, w{1};
  EXPECT_THROW(balanced_planes(x, w, 0, 1, 2, 0.1, MPI_COMM_WORLD), std::invalid_argument);
  Points negative;
  negative.add(0.5, -1);
  EXPECT_THROW(planes_of(negative, 0, 1, 2, 0.1), std::invalid_argument);
}

// ---------------------------------------------------------------- Decomposition

/// Distance from x to the closed box b (0 inside).
double distance_to(const Box& b, const Vec3& x) {
  return (x.cwiseMax(b.lo).cwiseMin(b.hi) - x).norm();
}

/// Uneven planes from lo to hi: random positive gaps, scaled.
std::vector<double> random_planes(std::mt19937_64& rng, double lo, double hi, int n) {
  std::uniform_real_distribution<double> gap(0.5, 1.5);
  std::vector<double> g(n);
  double sum = 0;
  for (double& gi : g) sum += gi = gap(rng);
  std::vector<double> p{lo};
  double at = 0;
  for (int k = 0; k < n - 1; ++k) p.push_back(lo + (hi - lo) * ((at += g[k]) / sum));
  p.push_back(hi);
  return p;
}

class DecompositionGrid : public ::testing::TestWithParam<std::array<int, 3>> {};

TEST_P(DecompositionGrid, OwnerIsTheOneBoxThatContainsThePoint) {
  const std::array<int, 3> grid = GetParam();
  const Vec3 lo(-0.1, 0.0, 0.05), hi(0.1, 0.3, 0.25);
  std::mt19937_64 rng(11);
  Decomposition d(lo, hi, grid, 1e-3, 0);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1)  // the same with uneven planes
      for (int a = 0; a < 3; ++a) d.set_planes(a, random_planes(rng, lo[a], hi[a], grid[a]));
    std::uniform_real_distribution<double> u(0, 1);
    for (int i = 0; i < 5000; ++i) {
      const Vec3 x = lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
      const int owner = d.owner_of(x);
      ASSERT_GE(owner, 0);
      ASSERT_LT(owner, d.rank_count());
      for (int r = 0; r < d.rank_count(); ++r)
        ASSERT_EQ(d.box(r).contains(x), r == owner) << "rank " << r << " owner " << owner;
    }
  }
}

TEST_P(DecompositionGrid, PointOnAPlaneGoesToTheUpperBox) {
  const std::array<int, 3> grid = GetParam();
  const Vec3 lo(0, 0, 0), hi(1, 2, 3);
  std::mt19937_64 rng(5);
  Decomposition d(lo, hi, grid, 1e-3, 0);
  for (int a = 0; a < 3; ++a) d.set_planes(a, random_planes(rng, lo[a], hi[a], grid[a]));
  const Vec3 centre = 0.5 * (lo + hi);
  for (int a = 0; a < 3; ++a) {
    for (int k = 1; k < grid[a]; ++k) {
      Vec3 x = centre;
      x[a] = d.planes(a)[k];
      const int owner = d.owner_of(x);
      EXPECT_EQ(d.coords(owner)[a], k) << "axis " << a << " plane " << k;
      EXPECT_TRUE(d.box(owner).contains(x));
      EXPECT_EQ(d.box(owner).lo[a], x[a]);
    }
  }
}

TEST_P(DecompositionGrid, PointsOutsideGoToTheNearestBox) {
  const std::array<int, 3> grid = GetParam();
  const Vec3 lo(-1, -1, 0), hi(1, 1, 4);
  std::mt19937_64 rng(3);
  Decomposition d(lo, hi, grid, 1e-3, 0);
  for (int a = 0; a < 3; ++a) d.set_planes(a, random_planes(rng, lo[a], hi[a], grid[a]));
  std::uniform_real_distribution<double> u(-1, 2);
  int outside = 0;
  for (int i = 0; i < 3000; ++i) {
    const Vec3 x = lo + (hi - lo).cwiseProduct(Vec3(u(rng), u(rng), u(rng)));
    if (((x.array() >= lo.array()) && (x.array() < hi.array())).all()) continue;
    ++outside;
    double nearest = std::numeric_limits<double>::infinity();
    for (int r = 0; r < d.rank_count(); ++r) nearest = std::min(nearest, distance_to(d.box(r), x));
    EXPECT_EQ(distance_to(d.box(d.owner_of(x)), x), nearest);
  }
  EXPECT_GT(outside, 1000);
  // Exactly on the domain's upper face: the last box along that axis.
  const Vec3 top(0, 0, hi[2]);
  EXPECT_EQ(d.coords(d.owner_of(top))[2], grid[2] - 1);
}

TEST_P(DecompositionGrid, NeighboursAreSymmetricAndMinusOneAtTheEdges) {
  const std::array<int, 3> grid = GetParam();
  const Vec3 lo(0, 0, 0), hi(1, 1, 1);
  const int n = grid[0] * grid[1] * grid[2];
  std::vector<Decomposition> all;
  for (int r = 0; r < n; ++r) all.emplace_back(lo, hi, grid, 0.01, r);
  for (int r = 0; r < n; ++r) {
    const Decomposition& d = all[r];
    // The documented numbering, computed independently.
    const std::array<int, 3> c = d.coords(r);
    EXPECT_EQ(r, c[0] + grid[0] * (c[1] + grid[1] * c[2]));
    EXPECT_EQ(d.rank_at(c), r);
    EXPECT_EQ(d.rank(), r);
    for (int a = 0; a < 3; ++a) {
      for (int side = 0; side < 2; ++side) {
        const int nb = d.neighbour(a, side);
        const bool edge = side == 0 ? c[a] == 0 : c[a] == grid[a] - 1;
        if (edge) {
          EXPECT_EQ(nb, -1) << "rank " << r << " axis " << a << " side " << side;
          continue;
        }
        ASSERT_GE(nb, 0);
        ASSERT_LT(nb, n);
        EXPECT_EQ(all[nb].neighbour(a, 1 - side), r);
        std::array<int, 3> cn = c;
        cn[a] += side == 0 ? -1 : 1;
        EXPECT_EQ(d.coords(nb), cn);
        // They share the face between them.
        if (side == 1) {
          EXPECT_EQ(d.my_box().hi[a], all[nb].my_box().lo[a]);
        }
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Grids, DecompositionGrid,
                         ::testing::Values(std::array<int, 3>{1, 1, 1}, std::array<int, 3>{1, 1, 5},
                                           std::array<int, 3>{4, 1, 1},
                                           std::array<int, 3>{2, 3, 2}));

TEST(Decomposition, EvenPlanesAndBoxes) {
  const Vec3 lo(-0.1, -0.2, 0), hi(0.1, 0.2, 0.3);
  Decomposition d(lo, hi, {2, 1, 3}, 0.01, 5);
  EXPECT_EQ(d.rank_count(), 6);
  for (int a = 0; a < 3; ++a) {
    ASSERT_EQ(d.planes(a).size(), static_cast<std::size_t>(d.grid()[a]) + 1);
    EXPECT_EQ(d.planes(a).front(), lo[a]);
    EXPECT_EQ(d.planes(a).back(), hi[a]);
    for (int k = 0; k <= d.grid()[a]; ++k)
      EXPECT_NEAR(d.planes(a)[k], lo[a] + (hi[a] - lo[a]) * k / d.grid()[a], 1e-15);
  }
  // Rank 5 = 1 + 2 (0 + 1 * 2): the upper x half, the top third in z.
  EXPECT_NEAR((d.my_box().lo - Vec3(0, -0.2, 0.2)).norm(), 0, 1e-15);
  EXPECT_NEAR((d.my_box().hi - hi).norm(), 0, 1e-15);
}

TEST(Decomposition, SetPlanesMovesTheBoxAndRefusesBadPlanes) {
  const Vec3 lo(0, 0, 0), hi(1, 1, 1);
  Decomposition d(lo, hi, {1, 1, 4}, 0.1, 2);
  d.set_planes(2, {0, 0.1, 0.3, 0.9, 1});
  EXPECT_EQ(d.my_box().lo[2], 0.3);
  EXPECT_EQ(d.my_box().hi[2], 0.9);
  EXPECT_EQ(d.box(0).hi[2], 0.1);
  const std::vector<double> good{0, 0.25, 0.5, 0.75, 1};
  const auto refuses = [&](int axis, std::vector<double> p) {
    EXPECT_THROW(d.set_planes(axis, std::move(p)), std::invalid_argument);
  };
  refuses(2, {0, 0.5, 1});                       // wrong count
  refuses(2, {0, 0.2, 0.4, 0.6, 0.8, 1});        // wrong count
  refuses(2, {0.01, 0.25, 0.5, 0.75, 1});        // moved lower bound
  refuses(2, {0, 0.25, 0.5, 0.75, 0.99});        // moved upper bound
  refuses(2, {0, 0.5, 0.25, 0.75, 1});           // descending
  refuses(2, {0, 0.25, 0.34, 0.75, 1});          // closer than 0.1
  refuses(2, {0, 0.05, 0.5, 0.75, 1});           // too near lo
  refuses(2, {0, 0.25, 0.5, 0.95, 1});           // too near hi
  refuses(2, {0, 0.25, std::nan(""), 0.75, 1});  // not a number
  refuses(0, good);                              // x has one box, two planes
  refuses(3, good);                              // no such axis
  // Refused planes leave the old ones in place.
  EXPECT_EQ(d.my_box().lo[2], 0.3);
  EXPECT_NO_THROW(d.set_planes(2, {0, 0.1, 0.2, 0.3, 1}));  // exactly the minimum width apart
  EXPECT_NO_THROW(d.set_planes(2, good));
  EXPECT_EQ(d.my_box().lo[2], 0.5);
}

TEST(Decomposition, ExactFitsSurviveRoundingFarFromTheOrigin) {
  // Boxes exactly the minimum width wide, where plane positions carry rounding errors larger
  // than the width's own last bits.
  const Vec3 lo(1000, -3.3, 7.1), hi(1000.3, -3.0, 7.4);
  constexpr double kW = 0.03;
  Decomposition d(lo, hi, {10, 10, 10}, kW, 0);
  for (int a = 0; a < 3; ++a) {
    Points cluster;
    for (int i = 0; i < 20; ++i) cluster.add(lo[a] + 0.5 * (hi[a] - lo[a]), 1);
    const std::vector<double> planes =
        balanced_planes(cluster.x, cluster.w, lo[a], hi[a], 10, kW, MPI_COMM_WORLD);
    EXPECT_NO_THROW(d.set_planes(a, planes)) << "axis " << a;
  }
}

TEST(Decomposition, ConstructorRefusesBadArguments) {
  const Vec3 lo(0, 0, 0), hi(1, 1, 1);
  EXPECT_THROW(Decomposition(lo, hi, {1, 0, 1}, 0, 0), std::invalid_argument);
  EXPECT_THROW(Decomposition(lo, hi, {1, 1, 2}, 0, 2), std::invalid_argument);
  EXPECT_THROW(Decomposition(lo, hi, {1, 1, 2}, 0, -1), std::invalid_argument);
  EXPECT_THROW(Decomposition(hi, lo, {1, 1, 1}, 0, 0), std::invalid_argument);
  EXPECT_THROW(Decomposition(lo, hi, {1, 1, 11}, 0.1, 0), std::invalid_argument);
  EXPECT_NO_THROW(Decomposition(lo, hi, {1, 1, 10}, 0.1, 0));
}

// ---------------------------------------------------------------- rank_grid

/// The InputError message `f` produces, or a description of what happened instead.
std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  } catch (const std::exception& e) {
    return std::string("not an InputError: ") + e.what();
  }
  return "no error";
}

bool has(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

CaseConfig grid_case() {
  CaseConfig c = test_case(test_material(0.5, 0.4), 1e-5);  // domain 0.2 m on every axis
  c.source_path = "CASE.toml";
  return c;
}

TEST(RankGrid, SlabsAlongTheAxisWithoutAGrid) {
  CaseConfig c = grid_case();
  EXPECT_EQ(rank_grid(c, 1, 2.3e-3), (std::array<int, 3>{1, 1, 1}));
  EXPECT_EQ(rank_grid(c, 7, 2.3e-3), (std::array<int, 3>{1, 1, 7}));  // z by default
  c.decomposition.slab_axis = 0;
  EXPECT_EQ(rank_grid(c, 5, 2.3e-3), (std::array<int, 3>{5, 1, 1}));
  c.decomposition.slab_axis = 1;
  EXPECT_EQ(rank_grid(c, 3, 2.3e-3), (std::array<int, 3>{1, 3, 1}));
}

TEST(RankGrid, TheGridWhenItsProductIsTheRankCount) {
  CaseConfig c = grid_case();
  c.decomposition.grid = std::array<int, 3>{2, 3, 2};
  EXPECT_EQ(rank_grid(c, 12, 2.3e-3), (std::array<int, 3>{2, 3, 2}));
  c.decomposition.grid = std::array<int, 3>{2, 1, 2};
  EXPECT_EQ(error_of([&] { rank_grid(c, 3, 2.3e-3); }),
            "CASE.toml: decomposition.grid: [2, 1, 2] asks for 4 ranks, but the run has 3");
  c.decomposition.grid = std::array<int, 3>{4, 0, 1};
  const std::string zero4 = error_of([&] { rank_grid(c, 4, 2.3e-3); });
  EXPECT_TRUE(has(zero4, "CASE.toml: decomposition.grid: [4, 0, 1]")) << zero4;
  c.decomposition.grid = std::array<int, 3>{-1, -2, 1};
  const std::string negative = error_of([&] { rank_grid(c, 2, 2.3e-3); });
  EXPECT_TRUE(has(negative, "CASE.toml: decomposition.grid: ")) << negative;
}

TEST(RankGrid, RefusesMoreBoxesThanTheDomainHoldsAtMinimumWidth) {
  CaseConfig c = grid_case();
  constexpr double kWidth = 2.3e-3;
  const int fit = static_cast<int>(std::floor(0.2 / kWidth));  // 86
  EXPECT_EQ(rank_grid(c, fit, kWidth)[2], fit);
  const std::string slabs = error_of([&] { rank_grid(c, fit + 1, kWidth); });
  EXPECT_TRUE(has(slabs, "CASE.toml: decomposition.axis: ")) << slabs;
  EXPECT_TRUE(has(slabs, std::to_string(fit + 1) + " slabs along z")) << slabs;
  EXPECT_TRUE(has(slabs, "0.2 m")) << slabs;

  c.decomposition.grid = std::array<int, 3>{fit + 1, 1, 1};
  const std::string grid = error_of([&] { rank_grid(c, fit + 1, kWidth); });
  EXPECT_TRUE(has(grid, "CASE.toml: decomposition.grid: ")) << grid;
  EXPECT_TRUE(has(grid, "along x")) << grid;

  // A domain a whole number of boxes long fits exactly, and so does the Decomposition.
  c.decomposition.grid.reset();
  EXPECT_EQ(rank_grid(c, 4, 0.05)[2], 4);
  EXPECT_NO_THROW(Decomposition(c.domain_min, c.domain_max, {1, 1, 4}, 0.05, 3));
  const std::string five = error_of([&] { rank_grid(c, 5, 0.05); });
  EXPECT_TRUE(has(five, "decomposition.axis")) << five;
}

TEST(RankGrid, OneBoxMayBeThinnerThanACell) {
  // A thin (quasi-2D) domain: one box along the thin axis has no planes inside, no ghosts.
  CaseConfig c = grid_case();
  c.domain_min.y() = -1e-3;
  c.domain_max.y() = 1e-3;
  EXPECT_EQ(rank_grid(c, 3, 2.3e-3), (std::array<int, 3>{1, 1, 3}));
  EXPECT_NO_THROW(Decomposition(c.domain_min, c.domain_max, {1, 1, 3}, 2.3e-3, 0));
  c.decomposition.grid = std::array<int, 3>{1, 2, 1};
  EXPECT_TRUE(has(error_of([&] { rank_grid(c, 2, 2.3e-3); }), "decomposition.grid"));
}

TEST(RankGrid, RefusesFewerThanOneRank) {
  const CaseConfig c = grid_case();
  EXPECT_TRUE(has(error_of([&] { rank_grid(c, 0, 1e-3); }), "CASE.toml: ")) << "0 ranks";
}

}  // namespace
}  // namespace grainflow
