#include "engine/displacements.hpp"

#include <algorithm>
#include <stdexcept>

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#endif

namespace grainflow {

std::array<double, Displacements::kDoubles> Displacements::as_doubles() const {
  return {spread2_m2, wall_excess_m2, max_m.x(),     max_m.y(),
          max_m.z(),  neg_min_m.x(),  neg_min_m.y(), neg_min_m.z()};
}

Displacements Displacements::from_doubles(const std::array<double, kDoubles>& d) {
  return {d[0], d[1], Vec3(d[2], d[3], d[4]), Vec3(d[5], d[6], d[7])};
}

namespace {
void require_one_length(std::span<const Vec3> x, std::span<const Eigen::Vector3f> x_at_build,
                        std::span<const float> wall_margin_m) {
  if (x_at_build.size() != x.size() || wall_margin_m.size() != x.size())
    throw std::logic_error("measure_displacements: arrays of different lengths");
}
}  // namespace

Displacements measure_displacements_one_by_one(std::span<const Vec3> x,
                                               std::span<const Eigen::Vector3f> x_at_build,
                                               std::span<const float> wall_margin_m,
                                               const Vec3& shift_m) {
  require_one_length(x, x_at_build, wall_margin_m);
  Displacements d;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const Vec3 moved = x[i] - x_at_build[i].cast<double>();
    d.spread2_m2 = std::max(d.spread2_m2, (moved - shift_m).squaredNorm());
    const double m = wall_margin_m[i];
    d.wall_excess_m2 = std::max(d.wall_excess_m2, moved.squaredNorm() - m * m);
    d.max_m = d.max_m.cwiseMax(moved);
    d.neg_min_m = d.neg_min_m.cwiseMax(-moved);
  }
  return d;
}

#if defined(__AVX512F__) && defined(__AVX512VL__)
// Eight points at a time: their positions and build positions loaded as flat arrays (three
// packs of eight doubles, three of eight floats), the displacements' components taken apart by
// permutes. The step's check runs over every local every step; one point at a time it cost
// about as much as the rest of the check (docs/performance_history_17.md).
Displacements measure_displacements(std::span<const Vec3> x,
                                    std::span<const Eigen::Vector3f> x_at_build,
                                    std::span<const float> wall_margin_m, const Vec3& shift_m) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double) && sizeof(Eigen::Vector3f) == 3 * sizeof(float),
                "3-vectors are packed");
  require_one_length(x, x_at_build, wall_margin_m);
  const auto* xs = reinterpret_cast<const double*>(x.data());
  const auto* x0s = reinterpret_cast<const float*>(x_at_build.data());
  // Flat position 3p + c of a pack is component c of its point p. Along x, points 0-5 come
  // from the first two packs (flat 0-15) and 6-7 from the third (flat 18, 21); along y and z,
  // points 0-4 from the first two and 5-7 from the third (flat 16, 19, 22 and 17, 20, 23).
  const __m512i low_x = _mm512_setr_epi64(0, 3, 6, 9, 12, 15, 0, 0),
                low_y = _mm512_setr_epi64(1, 4, 7, 10, 13, 0, 0, 0),
                low_z = _mm512_setr_epi64(2, 5, 8, 11, 14, 0, 0, 0);
  const __m512i high_x = _mm512_setr_epi64(0, 0, 0, 0, 0, 0, 2, 5),
                high_y = _mm512_setr_epi64(0, 0, 0, 0, 0, 0, 3, 6),
                high_z = _mm512_setr_epi64(0, 0, 0, 0, 0, 1, 4, 7);
  const auto component = [](__m512i lo_idx, __m512i hi_idx, __mmask8 from_third, __m512d a,
                            __m512d b, __m512d c) {
    return _mm512_mask_permutexvar_pd(_mm512_permutex2var_pd(a, lo_idx, b), from_third, hi_idx, c);
  };
  const __m512d sx = _mm512_set1_pd(shift_m.x()), sy = _mm512_set1_pd(shift_m.y()),
                sz = _mm512_set1_pd(shift_m.z());
  const __m512d none = _mm512_set1_pd(Displacements::kNone);
  __m512d spread2 = _mm512_setzero_pd(), excess = none;
  __m512d hi_x = none, hi_y = none, hi_z = none, lo_x = none, lo_y = none, lo_z = none;  // lo: -min
  const std::size_t n = x.size();
  for (std::size_t i = 0; i < n; i += 8) {
    const std::size_t used = std::min<std::size_t>(8, n - i), flat = 3 * used;
    const auto part = [&](std::size_t k) {  // the mask of flat pack k (0, 1, 2)
      const std::size_t first = 8 * k;
      const std::size_t count = flat > first ? std::min<std::size_t>(8, flat - first) : 0;
      return static_cast<__mmask8>((1u << count) - 1);
    };
    const auto live = static_cast<__mmask8>((1u << used) - 1);
    const auto moved = [&](std::size_t k) {
      return _mm512_sub_pd(
          _mm512_maskz_loadu_pd(part(k), xs + 3 * i + 8 * k),
          _mm512_maskz_cvtps_pd(0xff, _mm256_maskz_loadu_ps(part(k), x0s + 3 * i + 8 * k)));
    };
    const __m512d a = moved(0), b = moved(1), c = moved(2);
    const __m512d dx = component(low_x, high_x, 0xC0, a, b, c);
    const __m512d dy = component(low_y, high_y, 0xE0, a, b, c);
    const __m512d dz = component(low_z, high_z, 0xE0, a, b, c);
    const __m512d ex = _mm512_sub_pd(dx, sx), ey = _mm512_sub_pd(dy, sy),
                  ez = _mm512_sub_pd(dz, sz);
    const __m512d e2 = _mm512_fmadd_pd(ez, ez, _mm512_fmadd_pd(ey, ey, _mm512_mul_pd(ex, ex)));
    spread2 = _mm512_mask_max_pd(spread2, live, spread2, e2);
    const __m512d m =
        _mm512_maskz_cvtps_pd(0xff, _mm256_maskz_loadu_ps(live, wall_margin_m.data() + i));
    const __m512d d2 = _mm512_fmadd_pd(dz, dz, _mm512_fmadd_pd(dy, dy, _mm512_mul_pd(dx, dx)));
    excess = _mm512_mask_max_pd(excess, live, excess, _mm512_fnmadd_pd(m, m, d2));
    hi_x = _mm512_mask_max_pd(hi_x, live, hi_x, dx);
    hi_y = _mm512_mask_max_pd(hi_y, live, hi_y, dy);
    hi_z = _mm512_mask_max_pd(hi_z, live, hi_z, dz);
    const __m512d zero = _mm512_setzero_pd();
    lo_x = _mm512_mask_max_pd(lo_x, live, lo_x, _mm512_sub_pd(zero, dx));
    lo_y = _mm512_mask_max_pd(lo_y, live, lo_y, _mm512_sub_pd(zero, dy));
    lo_z = _mm512_mask_max_pd(lo_z, live, lo_z, _mm512_sub_pd(zero, dz));
  }
  const auto top = [](__m512d v) {
    std::array<double, 8> lanes;
    _mm512_storeu_pd(lanes.data(), v);
    return *std::max_element(lanes.begin(), lanes.end());
  };
  return {top(spread2), top(excess), Vec3(top(hi_x), top(hi_y), top(hi_z)),
          Vec3(top(lo_x), top(lo_y), top(lo_z))};
}
#else
Displacements measure_displacements(std::span<const Vec3> x,
                                    std::span<const Eigen::Vector3f> x_at_build,
                                    std::span<const float> wall_margin_m, const Vec3& shift_m) {
  return measure_displacements_one_by_one(x, x_at_build, wall_margin_m, shift_m);
}
#endif

}  // namespace grainflow
