// Balanced planes across ranks: with the points split among the ranks in any way, the planes are
// those one rank finds for all the points, and the same on every rank. Weights are small integers,
// so every partial sum is exact whatever the order of the reduction, and the comparison can be
// exact too.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cstdint>
#include <random>
#include <stdexcept>
#include <vector>

#include "engine/decomposition.hpp"

namespace grainflow {
namespace {

int world_rank() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}

int world_size() {
  int n = 0;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

struct Points {
  std::vector<double> x, w;
};

/// The same points on every rank: a dense cluster, a sparse background, some outside [lo, hi].
Points all_points(std::uint64_t seed, int n, double lo, double hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> background(lo - 0.1 * (hi - lo), hi + 0.1 * (hi - lo));
  std::normal_distribution<double> cluster(lo + 0.3 * (hi - lo), 0.05 * (hi - lo));
  std::uniform_int_distribution<int> weight(0, 9);
  Points p;
  for (int i = 0; i < n; ++i) {
    p.x.push_back(i % 3 == 0 ? background(rng) : cluster(rng));
    p.w.push_back(weight(rng));
  }
  return p;
}

enum class Split { kRoundRobin, kBlocks, kAllOnLastRank, kNone };

/// This rank's share of `all`.
Points my_share(const Points& all, Split split) {
  const int rank = world_rank(), size = world_size();
  const int n = static_cast<int>(all.x.size());
  Points mine;
  for (int i = 0; i < n; ++i) {
    bool take = false;
    switch (split) {
      case Split::kRoundRobin:
        take = i % size == rank;
        break;
      case Split::kBlocks:
        take = static_cast<long long>(i) * size / n == rank;
        break;
      case Split::kAllOnLastRank:
        take = rank == size - 1;
        break;
      case Split::kNone:
        take = false;
        break;
    }
    if (take) {
      mine.x.push_back(all.x[i]);
      mine.w.push_back(all.w[i]);
    }
  }
  return mine;
}

/// Every rank holds the same planes: their minimum and maximum over the ranks agree.
void expect_identical_on_all_ranks(const std::vector<double>& planes) {
  std::vector<double> lo = planes, hi = planes;
  const int n = static_cast<int>(planes.size());
  MPI_Allreduce(MPI_IN_PLACE, lo.data(), n, MPI_DOUBLE, MPI_MIN, MPI_COMM_WORLD);
  MPI_Allreduce(MPI_IN_PLACE, hi.data(), n, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  EXPECT_EQ(lo, hi);
}

TEST(BalancedPlanesMpi, SplitPointsGiveTheSingleRankPlanes) {
  const double lo = 0.1, hi = 0.4;
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const Points all = all_points(seed, 3000, lo, hi);
    for (int parts : {1, 2, 3, 5, 8}) {
      for (double min_width : {1e-4, 0.02}) {
        const std::vector<double> reference =
            balanced_planes(all.x, all.w, lo, hi, parts, min_width, MPI_COMM_SELF);
        for (Split split : {Split::kRoundRobin, Split::kBlocks, Split::kAllOnLastRank}) {
          const Points mine = my_share(all, split);
          const std::vector<double> planes =
              balanced_planes(mine.x, mine.w, lo, hi, parts, min_width, MPI_COMM_WORLD);
          EXPECT_EQ(planes, reference) << "seed " << seed << ", " << parts << " parts, split "
                                       << static_cast<int>(split) << ", width " << min_width;
          expect_identical_on_all_ranks(planes);
        }
      }
    }
  }
}

TEST(BalancedPlanesMpi, NoPointsAnywhereGiveEvenPlanes) {
  const Points mine = my_share(all_points(1, 100, 0, 1), Split::kNone);
  const std::vector<double> planes = balanced_planes(mine.x, mine.w, -1, 2, 6, 0.1, MPI_COMM_WORLD);
  ASSERT_EQ(planes.size(), 7u);
  for (int k = 0; k <= 6; ++k) EXPECT_NEAR(planes[k], -1 + 0.5 * k, 1e-15);
  expect_identical_on_all_ranks(planes);
}

TEST(BalancedPlanesMpi, ABadWeightOnOneRankStopsEveryRank) {
  // Only the last rank holds the bad point; every rank must throw rather than wait for it.
  Points mine;
  mine.x = {0.5};
  mine.w = {world_rank() == world_size() - 1 ? -1.0 : 1.0};
  EXPECT_THROW(balanced_planes(mine.x, mine.w, 0, 1, 2, 0.1, MPI_COMM_WORLD),
               std::invalid_argument);
  // And the ranks are still in step afterwards.
  const std::vector<double> planes = balanced_planes(
      std::vector<double>{0.5}, std::vector<double>{1.0}, 0, 1, 2, 0.1, MPI_COMM_WORLD);
  expect_identical_on_all_ranks(planes);
}

}  // namespace
}  // namespace grainflow
