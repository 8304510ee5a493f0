#pragma once
// Single-precision prefilter of the pair search: a pack of candidates at once tested against a
// point, in a copy of a few rows of cells laid out as plain arrays.
#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <span>
#include <stdexcept>
#include <vector>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "engine/vec3.hpp"

namespace grainflow {

/// Sorted positions [first, last) of a cell grid's points.
struct SortedRange {
  std::uint32_t first = 0, last = 0;
  std::uint32_t size() const { return last - first; }
};

/// The binned points of a run of sorted positions in single precision, relative to an origin,
/// each radius widened by half the extra reach and by a slack that covers the rounding: a
/// candidate that the exact test in double precision keeps is never rejected, and most of the
/// others are, several at a time, with no indirection through the sort.
class ReachFilter {
 public:
  /// Candidates tested at once: one AVX-512 register of floats, or an AVX one (an SSE one
  /// without AVX).
#if defined(__AVX512F__) && defined(__AVX512DQ__)
  static constexpr int kWidth = 16;
#elif defined(__AVX__)
  static constexpr int kWidth = 8;
#else
  static constexpr int kWidth = 4;
#endif

  /// For points relative to `origin` (a grid's) and pairs in reach at r_a + r_b + extra_m.
  ReachFilter(const Vec3& origin, double extra_m) : origin_(origin), extra_m_(extra_m) {}
  const Vec3& origin() const {
    return origin_;
  }
  double extra_m() const {
    return extra_m_;
  }

  /// Makes room for `points` points at once, in one block (loads then never reallocate).
  void reserve(std::size_t points);
  /// Copies the sorted positions of `own` and of `above`, which comes later in the sort (at
  /// most the reserved points in all); point[s] is the index of sorted position s in x and
  /// radius.
  void load(std::span<const Vec3> x, std::span<const double> radius, const std::uint32_t* point,
            SortedRange own, SortedRange above);

  /// Calls f(t) for each sorted position t in [begin, end) that may be within reach of sorted
  /// position s (both loaded, [begin, end) within one of the two ranges), in increasing order.
  template <class F>
  void for_each_candidate(std::uint32_t s, std::uint32_t begin, std::uint32_t end, F&& f) const;

 private:
  using Floats = float __attribute__((vector_size(kWidth * sizeof(float))));
  using FloatMask = std::int32_t __attribute__((vector_size(kWidth * sizeof(float))));

  enum Array { kX, kY, kZ, kReach };
  /// Where sorted position t is in the arrays.
  std::size_t offset(std::uint32_t t) const {
    return t >= above_first_ ? t - above_first_ + own_size_ : t - own_first_;
  }
  float* array(Array which) {
    return storage_.data() + which * stride_;
  }
  Floats at(Array which, std::size_t k) const {
    Floats f;
    std::memcpy(&f, storage_.data() + which * stride_ + k, sizeof f);  // unaligned: a row
    return f;                                                          // starts anywhere
  }
  /// Bit l set where lane l of m holds.
  static std::uint32_t bits(FloatMask m) {
#if defined(__AVX512F__) && defined(__AVX512DQ__)
    return static_cast<std::uint32_t>(_mm512_movepi32_mask(std::bit_cast<__m512i>(m)));
#elif defined(__AVX__)
    return static_cast<std::uint32_t>(__builtin_ia32_movmskps256(std::bit_cast<Floats>(m)));
#else
    std::uint32_t b = 0;
    for (int l = 0; l < kWidth; ++l) b |= static_cast<std::uint32_t>(m[l] != 0) << l;
    return b;
#endif
  }

  Vec3 origin_;
  double extra_m_;
  std::uint32_t own_first_ = 0, own_size_ = 0, above_first_ = 0;
  // Four arrays of stride_ floats (x, y, z, widened radius), each the two loaded ranges one
  // after the other and kWidth - 1 of padding, so that a pack starting at any loaded position
  // stays inside.
  std::size_t stride_ = 0;
  std::vector<float> storage_;
};

inline void ReachFilter::reserve(std::size_t points) {
  stride_ = points + kWidth - 1;
  storage_.assign(4 * stride_, 0.0f);
}

inline void ReachFilter::load(std::span<const Vec3> x, std::span<const double> radius,
                              const std::uint32_t* point, SortedRange own, SortedRange above) {
  own_first_ = own.first, own_size_ = own.size();
  // An empty range above holds no candidate: every position then maps into `own`.
  above_first_ = above.size() > 0 ? above.first : std::numeric_limits<std::uint32_t>::max();
  const std::size_t n = std::size_t{own.size()} + above.size();
  if (n + kWidth - 1 > stride_) throw std::logic_error("ReachFilter: more points than reserved");
  const auto sorted = [&](std::size_t k) {  // the sorted position of the k-th loaded point
    return k < own_size_ ? own.first + k : above.first + (k - own_size_);
  };
  float *const xs = array(kX), *const ys = array(kY), *const zs = array(kZ);
  float* const reach = array(kReach);
  double bound_m = 0;  // the largest coordinate, relative to the origin
  for (std::size_t k = 0; k < n; ++k) {
    const Vec3 d = x[point[sorted(k)]] - origin_;
    bound_m = std::max(bound_m, d.cwiseAbs().maxCoeff());
    xs[k] = static_cast<float>(d.x());
    ys[k] = static_cast<float>(d.y());
    zs[k] = static_cast<float>(d.z());
  }
  // Rounding to float errs by at most 2^-24 of a coordinate and of a radius, and the test's few
  // float operations (differences, squares, sums) by a few 2^-24 of the distance: each widened
  // radius carries 16 times that of the largest coordinate and 64 times that of itself.
  const double slack_m = std::ldexp(bound_m, -20);
  for (std::size_t k = 0; k < n; ++k)
    reach[k] = static_cast<float>(
        (radius[point[sorted(k)]] + 0.5 * extra_m_) * (1 + std::ldexp(1.0, -18)) + slack_m);
}

template <class F>
void ReachFilter::for_each_candidate(std::uint32_t s, std::uint32_t begin, std::uint32_t end,
                                     F&& f) const {
  const std::size_t a = offset(s), begin_offset = offset(begin);
  const float* const v = storage_.data();
  const Floats xa = Floats{} + v[a], ya = Floats{} + v[stride_ + a],
               za = Floats{} + v[2 * stride_ + a], ra = Floats{} + v[3 * stride_ + a];
  for (std::uint32_t t = begin; t < end; t += kWidth) {
    const std::size_t k = begin_offset + (t - begin);
    const Floats dx = at(kX, k) - xa, dy = at(kY, k) - ya, dz = at(kZ, k) - za;
    const Floats reach = at(kReach, k) + ra;
    std::uint32_t hits = bits(dx * dx + dy * dy + dz * dz < reach * reach);
    if (end - t < static_cast<std::uint32_t>(kWidth)) hits &= (1u << (end - t)) - 1;
    for (; hits != 0; hits &= hits - 1) f(t + static_cast<std::uint32_t>(std::countr_zero(hits)));
  }
}

}  // namespace grainflow
