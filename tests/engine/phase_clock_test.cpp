// The phase clock charges each interval to the phase stamped at its end, and the spreads over
// ranks are the least, mean and most of the ranks' seconds.
#include "engine/phase_clock.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <sstream>
#include <string>
#include <thread>

namespace grainflow {
namespace {

TEST(PhaseClock, ChargesEachIntervalToThePhaseStampedAtItsEnd) {
  PhaseClock clock;
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  clock.mark();  // the 200 ms before go nowhere
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  clock.stamp(Phase::kListBuild);
  std::this_thread::sleep_for(std::chrono::milliseconds(10));
  clock.stamp(Phase::kLocalPairs);
  const auto& s = clock.seconds();
  EXPECT_GE(s[static_cast<std::size_t>(Phase::kListBuild)], 0.0199);
  EXPECT_GE(s[static_cast<std::size_t>(Phase::kLocalPairs)], 0.0099);
  double total = 0;
  for (double t : s) total += t;
  EXPECT_EQ(total, s[static_cast<std::size_t>(Phase::kListBuild)] +
                       s[static_cast<std::size_t>(Phase::kLocalPairs)]);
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
  const auto spreads = phase_spreads(clock, MPI_COMM_WORLD);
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

}  // namespace
}  // namespace grainflow
