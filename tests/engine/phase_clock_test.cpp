// The phase clock charges each interval to the phase stamped at its end; the by-rank table holds
// every rank's seconds, and the spreads over ranks are their least, mean and most.
#include "engine/phase_clock.hpp"

#include <gtest/gtest.h>
#include <mpi.h>

#include <chrono>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace grainflow {
namespace {

TEST(PhaseClock, ChargesEachIntervalToThePhaseStampedAtItsEnd) {
  PhaseClock clock;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  clock.mark();  // the 200 ms before go nowhere
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  clock.stamp(Phase::kListBuild);
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  clock.stamp(Phase::kForces);
  const auto& s = clock.seconds();
  EXPECT_GE(s[static_cast<std::size_t>(Phase::kListBuild)], 0.0199);
  EXPECT_GE(s[static_cast<std::size_t>(Phase::kForces)], 0.0099);
  double total = 0;
  for (double t : s) total += t;
  EXPECT_EQ(total, s[static_cast<std::size_t>(Phase::kListBuild)] +
                       s[static_cast<std::size_t>(Phase::kForces)]);
  EXPECT_LT(total, 0.15) << "the time before the mark was charged";
}

TEST(PhaseClock, EveryPhaseHasItsOwnName) {
  std::set<std::string> names;
  for (std::size_t k = 0; k < kPhaseCount; ++k) {
    const std::string name(phase_name(static_cast<Phase>(k)));
    EXPECT_FALSE(name.empty());
    EXPECT_TRUE(names.insert(name).second) << name << " twice";
  }
}

TEST(PhaseClock, TheTableGivesEachPhaseAndItsShare) {
  PhaseClock clock;
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  clock.stamp(Phase::kCorrect);
  const auto spreads = phase_spreads(phase_seconds_by_rank(clock, MPI_COMM_WORLD));
  const PhaseSpread& c = spreads[static_cast<std::size_t>(Phase::kCorrect)];
  EXPECT_LE(c.min_s, c.mean_s);
  EXPECT_LE(c.mean_s, c.max_s);
  EXPECT_GE(c.min_s, 0.009);
  std::ostringstream out;
  print_phase_table(spreads, out);
  const std::string text = out.str();
  for (std::size_t k = 0; k < kPhaseCount; ++k)
    EXPECT_NE(text.find(std::string(phase_name(static_cast<Phase>(k)))), std::string::npos);
  EXPECT_NE(text.find("100.00"), std::string::npos) << "the one phase is all of the loop:\n"
                                                    << text;
}

// The table has a row per rank, this rank's its own clock's; the spreads come from it.
TEST(PhaseClock, TheByRankTableHoldsEveryRanksSeconds) {
  PhaseClock clock;
  std::this_thread::sleep_for(std::chrono::milliseconds(5));
  clock.stamp(Phase::kReduce);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(MPI_COMM_WORLD, &rank);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks);
  const std::vector<PhaseSeconds> table = phase_seconds_by_rank(clock, MPI_COMM_WORLD);
  ASSERT_EQ(table.size(), static_cast<std::size_t>(ranks));
  EXPECT_EQ(table[static_cast<std::size_t>(rank)], clock.seconds());
  for (const PhaseSeconds& row : table)
    EXPECT_GE(row[static_cast<std::size_t>(Phase::kReduce)], 0.0049);
}

TEST(PhaseClock, TheSpreadsOfATableAreItsLeastMeanAndMost) {
  std::vector<PhaseSeconds> table(3, PhaseSeconds{});
  const auto k = static_cast<std::size_t>(Phase::kGhostWait);
  table[0][k] = 2.0, table[1][k] = 6.0, table[2][k] = 1.0;
  const PhaseSpread s = phase_spreads(table)[k];
  EXPECT_EQ(s.min_s, 1.0);
  EXPECT_EQ(s.mean_s, 3.0);
  EXPECT_EQ(s.max_s, 6.0);
  EXPECT_EQ(phase_spreads(table)[static_cast<std::size_t>(Phase::kPredict)].max_s, 0.0);
}

}  // namespace
}  // namespace grainflow
