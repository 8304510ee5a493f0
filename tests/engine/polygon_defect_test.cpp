// polygon_defect, the check every polygon wall passes (case-file polygons and STL facets):
// convex planar polygons of any size and winding pass; stars, non-finite vertices and polygons
// too large to measure are refused.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "engine/case_reader.hpp"

namespace grainflow {
namespace {

TEST(PolygonDefect, AcceptsConvexPlanarPolygonsOfAnySize) {
  EXPECT_FALSE(polygon_defect({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}).has_value());
  // A tilted hexagon 0.1 mm across, with rounding-level noise.
  std::vector<Vec3> hexagon;
  for (int k = 0; k < 6; ++k) {
    const double a = k * std::numbers::pi / 3;
    hexagon.emplace_back(5e-5 * std::cos(a), 5e-5 * std::sin(a), 1e-17 * k);
  }
  for (Vec3& v : hexagon) v = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()) * v;
  EXPECT_FALSE(polygon_defect(hexagon).has_value());
  std::reverse(hexagon.begin(), hexagon.end());  // either winding
  EXPECT_FALSE(polygon_defect(hexagon).has_value());
}

// NaN compares false, so a vertex at infinity (whose centre is infinite too) would slip through
// every test below it; and a polygon whose size squared overflows cannot be judged.
TEST(PolygonDefect, RefusesVerticesThatAreNotFinitePointsAndPolygonsTooLargeToMeasure) {
  const double inf = std::numeric_limits<double>::infinity();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(polygon_defect({{0, 0, 0}, {inf, 0, 0}, {0, 1, 0}}),
            "has a vertex that is not a finite point: vertices[1]");
  EXPECT_EQ(polygon_defect({{0, 0, 0}, {1, 0, 0}, {0, nan, 0}}),
            "has a vertex that is not a finite point: vertices[2]");
  EXPECT_EQ(polygon_defect({{0, 0, 0}, {1e300, 0, 0}, {0, 1e300, 0}}),
            "is too large to measure in double precision");
}

TEST(PolygonDefect, RefusesAStarThatTurnsTheSameWayEverywhere) {
  std::vector<Vec3> star;
  for (int k = 0; k < 5; ++k) {
    const double a = 2 * k * 2 * std::numbers::pi / 5;  // every second vertex of a pentagon
    star.emplace_back(std::cos(a), std::sin(a), 0);
  }
  const auto defect = polygon_defect(star);
  ASSERT_TRUE(defect.has_value());
  EXPECT_NE(defect->find("edges cross"), std::string::npos) << *defect;
}

}  // namespace
}  // namespace grainflow
