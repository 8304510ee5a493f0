// Linked cells against brute force: for every packing, the touching pairs found among the
// CellGrid's candidate pairs are exactly the touching pairs of the O(N^2) search, and no
// candidate pair is reported twice (in either order) or pairs a point with itself. And where a
// rank's grid lies (grid_region): over its particles, made anew only when they outgrow it.
#include "engine/cell_grid.hpp"
#include "engine/grid_region.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iterator>
#include <optional>
#include <random>
#include <string>
#include <utility>
#include <vector>

namespace grainflow {
namespace {

// The paper's size distribution: diameters uniform in [1.95, 2.35] mm.
constexpr double kDiameterMin = 1.95e-3, kDiameterMax = 2.35e-3;

struct Packing {
  std::vector<Vec3> x;
  std::vector<double> r;
};

std::uint64_t key(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

bool touching(const Packing& p, std::uint32_t a, std::uint32_t b) {
  const double r_sum = p.r[a] + p.r[b];
  return (p.x[a] - p.x[b]).squaredNorm() < r_sum * r_sum;
}

std::vector<std::uint64_t> brute_force_pairs(const Packing& p) {
  std::vector<std::uint64_t> pairs;
  const auto n = static_cast<std::uint32_t>(p.x.size());
  for (std::uint32_t a = 0; a < n; ++a)
    for (std::uint32_t b = a + 1; b < n; ++b)
      if (touching(p, a, b)) pairs.push_back(key(a, b));
  std::sort(pairs.begin(), pairs.end());
  return pairs;
}

struct GridResult {
  std::vector<std::uint64_t> touching;  // sorted
  std::size_t candidates = 0;
  std::size_t duplicates = 0;
  std::size_t self_pairs = 0;
  std::size_t out_of_range = 0;
};

GridResult grid_pairs(const CellGrid& grid, const Packing& p) {
  GridResult g;
  std::vector<std::uint64_t> candidates;
  const auto n = static_cast<std::uint32_t>(p.x.size());
  grid.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    if (a >= n || b >= n) {
      ++g.out_of_range;
      return;
    }
    if (a == b) {
      ++g.self_pairs;
      return;
    }
    candidates.push_back(key(a, b));
    if (touching(p, a, b)) g.touching.push_back(key(a, b));
  });
  g.candidates = candidates.size();
  std::sort(candidates.begin(), candidates.end());
  for (std::size_t k = 1; k < candidates.size(); ++k)
    if (candidates[k] == candidates[k - 1]) ++g.duplicates;
  std::sort(g.touching.begin(), g.touching.end());
  g.touching.erase(std::unique(g.touching.begin(), g.touching.end()), g.touching.end());
  return g;
}

std::string describe(std::uint64_t k, const Packing& p) {
  const auto a = static_cast<std::uint32_t>(k >> 32), b = static_cast<std::uint32_t>(k);
  char buf[256];
  std::snprintf(buf, sizeof buf, "(%u at %.9g %.9g %.9g r %.6g, %u at %.9g %.9g %.9g r %.6g)", a,
                p.x[a].x(), p.x[a].y(), p.x[a].z(), p.r[a], b, p.x[b].x(), p.x[b].y(), p.x[b].z(),
                p.r[b]);
  return buf;
}

// The pairs for_each_pair_in_reach gives (extra reach extra_m) are the candidate pairs the exact
// test in double precision keeps, in the candidate loop's order: its single-precision filter
// rejects none of them.
void expect_pairs_in_reach_are_the_exact_ones(const CellGrid& grid, const Packing& p,
                                              double extra_m) {
  SCOPED_TRACE("extra reach " + std::to_string(extra_m) + " m");
  std::vector<std::uint64_t> exact, filtered;  // (a, b) in the order met
  const auto ordered = [](std::uint32_t a, std::uint32_t b) {
    return (static_cast<std::uint64_t>(a) << 32) | b;
  };
  grid.for_each_candidate_pair([&](std::uint32_t a, std::uint32_t b) {
    const double reach = p.r[a] + p.r[b] + extra_m;
    if ((p.x[a] - p.x[b]).squaredNorm() < reach * reach) exact.push_back(ordered(a, b));
  });
  ReachFilter filter(grid.origin(), extra_m);
  grid.for_each_pair_in_reach(p.x, p.r, filter, [&](std::uint32_t a, std::uint32_t b, double) {
    filtered.push_back(ordered(a, b));
  });
  EXPECT_EQ(filtered.size(), exact.size());
  EXPECT_TRUE(filtered == exact)
      << "the pairs in reach differ from the exact test's, or their order";
}

// Bins the packing and checks the grid against brute force. Returns the number of candidate
// pairs, so that callers can check the grid actually prunes.
std::size_t expect_grid_matches_brute_force(CellGrid& grid, const Packing& p,
                                            const std::string& what) {
  SCOPED_TRACE(what);
  grid.bin(p.x);

  // sorted() is a permutation of the points, and each point sits in the cell of its position.
  const auto sorted = grid.sorted();
  std::vector<std::uint32_t> seen(sorted.begin(), sorted.end());
  std::sort(seen.begin(), seen.end());
  bool permutation = seen.size() == p.x.size();
  for (std::size_t k = 0; permutation && k < seen.size(); ++k) permutation = seen[k] == k;
  EXPECT_TRUE(permutation) << "sorted() is not a permutation of the " << p.x.size() << " points";
  std::size_t misplaced = 0;
  for (std::uint32_t i = 0; i < p.x.size(); ++i) {
    const auto cell = grid.in_cell(grid.cell_index(p.x[i]));
    if (std::find(cell.begin(), cell.end(), i) == cell.end()) ++misplaced;
  }
  EXPECT_EQ(misplaced, 0u) << "points not listed in the cell of their position";

  const std::vector<std::uint64_t> expected = brute_force_pairs(p);
  const GridResult g = grid_pairs(grid, p);
  EXPECT_EQ(g.out_of_range, 0u);
  EXPECT_EQ(g.self_pairs, 0u);
  EXPECT_EQ(g.duplicates, 0u) << "candidate pairs reported more than once";
  std::vector<std::uint64_t> missing, extra;
  std::set_difference(expected.begin(), expected.end(), g.touching.begin(), g.touching.end(),
                      std::back_inserter(missing));
  std::set_difference(g.touching.begin(), g.touching.end(), expected.begin(), expected.end(),
                      std::back_inserter(extra));
  EXPECT_TRUE(missing.empty()) << missing.size() << " of " << expected.size()
                               << " touching pairs missed, first "
                               << (missing.empty() ? "" : describe(missing[0], p));
  EXPECT_TRUE(extra.empty()) << extra.size() << " pairs reported that brute force does not have";
  EXPECT_EQ(g.touching.size(), expected.size());
  for (const double extra_m : {0.0, 1.06e-3})
    expect_pairs_in_reach_are_the_exact_ones(grid, p, extra_m);
  std::printf("%-45s %6zu points %7zu candidates %6zu touching\n", what.c_str(), p.x.size(),
              g.candidates, expected.size());
  return g.candidates;
}

double random_radius(std::mt19937_64& rng) {
  return 0.5 * std::uniform_real_distribution<double>(kDiameterMin, kDiameterMax)(rng);
}

// n points uniform in [lo, hi] (overlaps allowed: this is a test of geometry, not of physics).
Packing random_packing(std::uint64_t seed, std::size_t n, const Vec3& lo, const Vec3& hi) {
  std::mt19937_64 rng(seed);
  Packing p;
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 x;
    for (int k = 0; k < 3; ++k) x[k] = std::uniform_real_distribution<double>(lo[k], hi[k])(rng);
    p.x.push_back(x);
    p.r.push_back(random_radius(rng));
  }
  return p;
}

// A box whose extents are not multiples of the cell size (9 x 7 x 12 cells of 2.57, 2.53,
// 2.44 mm), offset from the origin.
const Vec3 kLo(-0.0113, 0.0021, -0.0070);
const Vec3 kHi(kLo + Vec3(0.0231, 0.0177, 0.0293));

TEST(LinkedCellsVsBruteForce, RandomPolydispersePackings) {
  CellGrid grid(kLo, kHi, kDiameterMax);
  ASSERT_EQ(grid.dims(), (std::array<int, 3>{9, 7, 12}));
  const double volume = (kHi - kLo).prod();
  for (const std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    // Dense: 2000 points, ~7 touching neighbours each. Sparse: 150 points, ~0.5 each.
    for (const std::size_t n : {std::size_t{2000}, std::size_t{150}}) {
      const Packing p = random_packing(seed, n, kLo, kHi);
      const std::size_t candidates = expect_grid_matches_brute_force(
          grid, p, "seed " + std::to_string(seed) + ", " + std::to_string(n) + " points");
      // The grid prunes: candidates ~ N^2 (27 / cells) / 2, far below the N^2 / 2 of brute
      // force (bound at 4x the expected count; 756 cells).
      const double cells = static_cast<double>(grid.cell_count());
      EXPECT_LT(static_cast<double>(candidates),
                4.0 * 27.0 / cells * static_cast<double>(n * n) / 2 + 100)
          << "volume " << volume;
    }
  }
}

TEST(LinkedCellsVsBruteForce, PointsOnCellFacesEdgesCornersAndDomainFaces) {
  CellGrid grid(kLo, kHi, kDiameterMax);
  const Vec3 h = grid.cell_size();
  const auto& dims = grid.dims();
  std::mt19937_64 rng(42);
  Packing p;
  // Every point of the half-cell lattice: cell corners, edge midpoints, face centres, cell
  // centres, including the six faces of the domain (the hi faces lie outside the last cell's
  // half-open interval and are clamped into it). Spacing h / 2 ~ 1.25 mm: face, edge and corner
  // diagonal neighbours (1.25, 1.77, 2.17 mm) touch for some radii and not others.
  for (int k = 0; k <= 2 * dims[2]; ++k)
    for (int j = 0; j <= 2 * dims[1]; ++j)
      for (int i = 0; i <= 2 * dims[0]; ++i) {
        p.x.push_back(kLo + Vec3(0.5 * i * h.x(), 0.5 * j * h.y(), 0.5 * k * h.z()));
        p.r.push_back(random_radius(rng));
      }
  expect_grid_matches_brute_force(grid, p, "half-cell lattice");

  // Eight points around each interior cell corner, 1 um into each of the eight cells: all
  // touch, and every pair straddles faces, edges or the corner (the 13-offset half stencil must
  // cover all of them, each once).
  Packing q;
  for (int k = 1; k < dims[2]; ++k)
    for (int j = 1; j < dims[1]; ++j)
      for (int i = 1; i < dims[0]; ++i) {
        const Vec3 corner = kLo + Vec3(i * h.x(), j * h.y(), k * h.z());
        for (int o = 0; o < 8; ++o) {
          const Vec3 s((o & 1) ? 1 : -1, (o & 2) ? 1 : -1, (o & 4) ? 1 : -1);
          q.x.push_back(corner + 1e-6 * s);
          q.r.push_back(random_radius(rng));
        }
      }
  expect_grid_matches_brute_force(grid, q, "octets around interior corners");

  // Pairs across a cell face at a centre distance 1e-12 below and above r_i + r_j; the base
  // point lies exactly on a cell edge (an x face and a z face).
  Packing f;
  for (int i = 1; i < dims[0]; ++i) {
    for (const double factor : {1 - 1e-12, 1 + 1e-12}) {
      const double y = kLo.y() + (factor < 1 ? 0.3 : 0.7) * (kHi.y() - kLo.y());
      const Vec3 base(kLo.x() + i * h.x(), y, kLo.z() + (1 + i % (dims[2] - 1)) * h.z());
      const double ra = random_radius(rng), rb = random_radius(rng), rc = random_radius(rng);
      f.x.push_back(base);
      f.r.push_back(ra);
      f.x.push_back(base + Vec3(factor * (ra + rb), 0, 0));  // across the x face at base
      f.r.push_back(rb);
      f.x.push_back(base - Vec3(0, 0, factor * (ra + rc)));  // across the z face at base
      f.r.push_back(rc);
    }
  }
  expect_grid_matches_brute_force(grid, f, "pairs at contact distance across faces");
}

TEST(LinkedCellsVsBruteForce, PointsOutsideTheBoxAreClampedIntoEdgeCells) {
  CellGrid grid(kLo, kHi, kDiameterMax);
  const Vec3 extent = kHi - kLo;
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Packing p;
  // 1500 points in a box 0.8 mm larger on every side (a particle that has moved a little past a
  // boundary), plus, for each of the 26 directions out of the box, a point 0.6 mm outside a
  // face, edge or corner with a partner just inside.
  for (int n = 0; n < 1500; ++n) {
    Vec3 x;
    for (int k = 0; k < 3; ++k) x[k] = kLo[k] - 0.8e-3 + unit(rng) * (extent[k] + 1.6e-3);
    p.x.push_back(x);
    p.r.push_back(random_radius(rng));
  }
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (dx == 0 && dy == 0 && dz == 0) continue;
        const Vec3 d(dx, dy, dz);
        Vec3 boundary;
        for (int k = 0; k < 3; ++k)
          boundary[k] = d[k] < 0 ? kLo[k] : d[k] > 0 ? kHi[k] : kLo[k] + 0.43 * extent[k];
        p.x.push_back(boundary + 0.6e-3 * d);
        p.r.push_back(random_radius(rng));
        p.x.push_back(boundary - 0.9e-3 * d);
        p.r.push_back(random_radius(rng));
      }
  // Far outside (several cells), where clamping maps distant points into the same edge cell.
  p.x.push_back(kLo - Vec3(0.01, 0.0, 0.0) + Vec3(0, 0.3 * extent.y(), 0.3 * extent.z()));
  p.r.push_back(1.1e-3);
  p.x.push_back(p.x.back() + Vec3(1.5e-3, 0.5e-3, 0));
  p.r.push_back(1.1e-3);
  expect_grid_matches_brute_force(grid, p, "points outside the box");
}

TEST(LinkedCellsVsBruteForce, ThinGridsAndRebinning) {
  // One and two cells across some axes (the stencil's bounds checks), and an axis shorter than
  // one cell (dims 1 with a cell smaller than the minimum: every pair along it is a candidate).
  const std::vector<std::pair<Vec3, Vec3>> boxes = {
      {Vec3(0, 0, 0), Vec3(0.0049, 0.0031, 0.0200)},     // 2 x 1 x 8 cells
      {Vec3(0, 0, 0), Vec3(0.0015, 0.0300, 0.0015)},     // 1 x 12 x 1, thinner than a cell
      {Vec3(-1, -1, -1), Vec3(-0.9975, -0.998, -0.97)},  // far from the origin
      // 6 x 31 x 5: the rows along y in four of the pair search's loads (8 rows each)
      {Vec3(0, 0, 0), Vec3(0.0150, 0.0750, 0.0120)}};
  for (std::size_t b = 0; b < boxes.size(); ++b) {
    CellGrid grid(boxes[b].first, boxes[b].second, kDiameterMax);
    // Rebinning the same grid with a different number of points must not keep stale cells.
    for (const std::size_t n : {std::size_t{400}, std::size_t{37}, std::size_t{900}}) {
      const Packing p = random_packing(100 * b + n, n, boxes[b].first, boxes[b].second);
      expect_grid_matches_brute_force(
          grid, p, "box " + std::to_string(b) + ", " + std::to_string(n) + " points");
    }
  }
}

// Twenty metres from the grid's origin a float's step is 2 um: pairs 1e-9 of their reach inside
// and outside it, in every direction, are still told apart exactly (the filter's slack grows
// with the coordinates; the exact test decides).
TEST(PairsInReach, FarFromTheGridsOriginWhereFloatsAreCoarse) {
  const Vec3 lo(0, 0, 0), hi(20.0, 0.012, 0.012);
  const double skin_m = 1.06e-3;
  CellGrid grid(lo, hi, kDiameterMax + skin_m);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Packing p;
  for (int n = 0; n < 300; ++n) {
    const Vec3 base(19.9 + 0.09 * unit(rng), 0.004 + 0.004 * unit(rng), 0.004 + 0.004 * unit(rng));
    const double ra = random_radius(rng), rb = random_radius(rng);
    Vec3 dir(unit(rng) - 0.5, unit(rng) - 0.5, unit(rng) - 0.5);
    dir.normalize();
    const double factor = n % 2 == 0 ? 1 - 1e-9 : 1 + 1e-9;
    p.x.push_back(base);
    p.r.push_back(ra);
    p.x.push_back(base + factor * (ra + rb + skin_m) * dir);
    p.r.push_back(rb);
  }
  grid.bin(p.x);
  expect_pairs_in_reach_are_the_exact_ones(grid, p, skin_m);
  std::size_t in_reach = 0;
  ReachFilter filter(grid.origin(), skin_m);
  grid.for_each_pair_in_reach(p.x, p.r, filter,
                              [&](std::uint32_t, std::uint32_t, double) { ++in_reach; });
  EXPECT_GE(in_reach, 150u) << "the pairs placed just inside their reach";
}

// The grid covers the particles and a margin within the domain, not the whole box, and is kept
// while every particle is inside it and it is at most twice the size they need.
TEST(GridRegion, FollowsTheParticlesNotTheBox) {
  const Box domain{Vec3(-1, -1, -1), Vec3(1, 1, 1)};
  const Box my_box{Vec3(-1, -1, 0), Vec3(1, 1, 1)};
  const double cell = 0.01, margin = kGridMarginCells * cell;
  std::vector<Vec3> x = {Vec3(0.1, 0.2, 0.3), Vec3(-0.1, 0.25, 0.5)};
  const std::optional<Box> first = grid_region(x, std::nullopt, my_box, domain, cell);
  ASSERT_TRUE(first);
  EXPECT_TRUE(first->lo.isApprox(Vec3(-0.1 - margin, 0.2 - margin, 0.3 - margin)));
  EXPECT_TRUE(first->hi.isApprox(Vec3(0.1 + margin, 0.25 + margin, 0.5 + margin)));
  // Within the margin: kept.
  x[0].x() += 0.5 * margin;
  EXPECT_FALSE(grid_region(x, first, my_box, domain, cell));
  // A particle past it: made anew, around the particles as they are now.
  x[0].x() += margin;
  const std::optional<Box> grown = grid_region(x, first, my_box, domain, cell);
  ASSERT_TRUE(grown);
  EXPECT_DOUBLE_EQ(grown->hi.x(), x[0].x() + margin);
  // The particles need far less than the grid: made anew, smaller.
  const std::vector<Vec3> one = {Vec3(0, 0.22, 0.4)};
  const std::optional<Box> shrunk = grid_region(one, grown, my_box, domain, cell);
  ASSERT_TRUE(shrunk);
  EXPECT_LT((shrunk->hi - shrunk->lo).prod(), 0.5 * (grown->hi - grown->lo).prod());
  // Never past the domain.
  const std::vector<Vec3> corner = {Vec3(0.999, 0.999, 0.999)};
  const std::optional<Box> clipped = grid_region(corner, std::nullopt, my_box, domain, cell);
  ASSERT_TRUE(clipped);
  EXPECT_EQ(clipped->hi, domain.hi);
  // No particles: a small region at the box's low corner, holding at least a cell each way.
  const std::optional<Box> empty = grid_region({}, std::nullopt, my_box, domain, cell);
  ASSERT_TRUE(empty);
  EXPECT_TRUE(((empty->hi - empty->lo).array() >= cell).all());
  EXPECT_TRUE(((empty->lo.array() - my_box.lo.array()).abs() <= margin + 1e-12).all());
}

}  // namespace
}  // namespace grainflow
