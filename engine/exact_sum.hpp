#pragma once
// Reproducible mode's pair sums: each pair's force and torque rounded to a multiple of one
// power of two, so that a particle's sum of them is exact in double, and so the same in any
// order (on any number of ranks, after any build, re-sort or restart).
#include <cmath>
#include <stdexcept>

#include "engine/lanes.hpp"

namespace grainflow {

/// Multiples of a power of two q below a limit, whose sums are exact in double: adding and
/// subtracting 1.5 * 2^52 q rounds a term to the nearest multiple of q (exactly, for |t| < 2^51 q:
/// the extraction of Demmel & Nguyen, ARITH 2013, "Fast reproducible floating-point
/// summation"), and a sum of at most
/// kMaxTerms of them below limit() = 2^46 q has every partial sum a multiple of q below 2^53 q,
/// so no addition rounds.
class ExactSumGrid {
 public:
  /// The finest grid whose limit is above largest_term (> 0, finite).
  explicit ExactSumGrid(double largest_term) {
    if (!(largest_term > 0) || !std::isfinite(largest_term))
      throw std::invalid_argument("ExactSumGrid: the largest term must be positive and finite");
    int exponent = 0;
    std::frexp(largest_term, &exponent);  // largest_term < 2^exponent
    limit_ = std::ldexp(1.0, exponent);
    quantum_ = std::ldexp(1.0, exponent - kLimitBits);
    shift_ = 1.5 * std::ldexp(quantum_, 52);
  }

  /// Terms one sum may hold.
  static constexpr int kMaxTerms = 128;

  /// t on the grid (|t| < limit()).
  double round(double t) const { return (t + shift_) - shift_; }
  Lanes round(Lanes t) const { return (t + shift_) - shift_; }
  Lanes3 round(const Lanes3& t) const { return {round(t.x), round(t.y), round(t.z)}; }
  Vec3 round(const Vec3& t) const { return {round(t.x()), round(t.y()), round(t.z())}; }
  /// Lanes (or whether a vector has a component) at or beyond the limit; a NaN is not: it
  /// propagates to the state check, as in default mode.
  LaneMask beyond(const Lanes3& t) const { return out(t.x) | out(t.y) | out(t.z); }
  bool beyond(const Vec3& t) const { return out(t.x()) || out(t.y()) || out(t.z()); }
  double quantum() const { return quantum_; }
  double limit() const { return limit_; }

 private:
  LaneMask out(Lanes c) const { return (c >= limit_) | (c <= -limit_); }
  bool out(double c) const { return c >= limit_ || c <= -limit_; }
  static constexpr int kLimitBits = 46;  // limit = 2^46 q: 128 terms stay below 2^53 q
  double limit_ = 0;
  double quantum_ = 0;
  double shift_ = 0;
};

}  // namespace grainflow
