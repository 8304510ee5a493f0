// The vectorised state check against a particle-by-particle one: every count of particles
// from none to a few packs and a remainder, one bad value (NaN, an infinity, a position just
// outside a face) at every particle, axis and array in turn; positions on the faces are inside.
#include "engine/state_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace grainflow {
namespace {

const Vec3 kLo(-0.08, -0.08, -0.005), kHi(0.08, 0.08, 0.34);

bool reference(const std::vector<Vec3>& x, const std::vector<Vec3>& v, const std::vector<Vec3>& w) {
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!x[i].allFinite() || !v[i].allFinite() || !w[i].allFinite()) return false;
    for (int a = 0; a < 3; ++a)
      if (x[i][a] < kLo[a] || x[i][a] > kHi[a]) return false;
  }
  return true;
}

struct State {
  std::vector<Vec3> x, v, w;
  bool checked() const { return all_finite_and_inside(x, v, w, kLo, kHi); }
};

State random_state(std::size_t n, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0), s(-3.0, 3.0);
  State st;
  for (std::size_t i = 0; i < n; ++i) {
    st.x.push_back(kLo + (kHi - kLo).cwiseProduct(Vec3(u(rng), u(rng), u(rng))));
    st.v.push_back(Vec3(s(rng), s(rng), s(rng)));
    st.w.push_back(Vec3(s(rng), s(rng), s(rng)) * 100);
  }
  return st;
}

TEST(StateCheck, FindsEveryBadValueWhereverItIs) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  std::mt19937_64 rng(5);
  int bad_cases = 0;
  for (std::size_t n = 0; n <= 27; ++n) {
    const State good = random_state(n, rng);
    EXPECT_TRUE(good.checked()) << n << " particles";
    for (std::size_t i = 0; i < n; ++i)
      for (int a = 0; a < 3; ++a) {
        const double outside_lo = std::nextafter(kLo[a], -inf);
        const double outside_hi = std::nextafter(kHi[a], inf);
        for (const double bad : {nan, inf, -inf, outside_lo, outside_hi})
          for (int array = 0; array < 3; ++array) {
            State st = good;
            (array == 0 ? st.x : array == 1 ? st.v : st.w)[i][a] = bad;
            EXPECT_EQ(st.checked(), reference(st.x, st.v, st.w))
                << n << " particles, particle " << i << ", axis " << a << ", array " << array
                << ", value " << bad;
            bad_cases += !reference(st.x, st.v, st.w);
          }
        // On a face is inside.
        for (const double face : {kLo[a], kHi[a]}) {
          State st = good;
          st.x[i][a] = face;
          EXPECT_TRUE(st.checked()) << n << " particles, particle " << i << " on a face";
        }
      }
  }
  EXPECT_GT(bad_cases, 1000) << "the test proves nothing";
}

}  // namespace
}  // namespace grainflow
