#pragma once
// The step's fast test of the locals' predicted state: finite, and inside the domain.
#include <array>
#include <cstddef>
#include <cstring>
#include <span>
#include <stdexcept>

#include "engine/vec3.hpp"

namespace grainflow {

/// Whether x lies within the closed box [lo_m, hi_m] (false for a NaN coordinate).
inline bool inside_closed_box(const Vec3& x, const Vec3& lo_m, const Vec3& hi_m) {
  return (x.array() >= lo_m.array()).all() && (x.array() <= hi_m.array()).all();
}

/// Whether every x, v, w is finite and every x within the closed box [lo_m, hi_m] (the
/// caller then looks no closer). Eight particles at a time: their 24 coordinates are three
/// packs of eight, whose lanes cycle through the axes, tested against bounds that cycle alike;
/// a value is finite where value - value is 0 (NaN otherwise). As a loop over particles the
/// test cost about as much as the predictor's pass (docs/performance.md).
inline bool all_finite_and_inside(std::span<const Vec3> x, std::span<const Vec3> v,
                                  std::span<const Vec3> w, const Vec3& lo_m, const Vec3& hi_m) {
  static_assert(sizeof(Vec3) == 3 * sizeof(double), "the packs read Vec3s as plain doubles");
  if (v.size() != x.size() || w.size() != x.size())
    throw std::logic_error("all_finite_and_inside: arrays of different lengths");
  using Pack = double __attribute__((vector_size(8 * sizeof(double))));
  using Mask = long long __attribute__((vector_size(8 * sizeof(double))));
  constexpr std::size_t kPer = 8, kDoubles = 3 * kPer;
  std::array<Pack, 3> lo{}, hi{};
  for (std::size_t k = 0; k < kDoubles; ++k) {
    lo[k / kPer][k % kPer] = lo_m[static_cast<Eigen::Index>(k % 3)];
    hi[k / kPer][k % kPer] = hi_m[static_cast<Eigen::Index>(k % 3)];
  }
  const auto load = [](const Vec3* p, std::size_t offset) {
    Pack pack;
    std::memcpy(&pack, p->data() + offset, sizeof pack);
    return pack;
  };
  const std::size_t n = x.size(), packed = n - n % kPer;
  Mask good = Mask{} - 1;  // all lanes true
  for (std::size_t i = 0; i < packed; i += kPer)
    for (std::size_t r = 0; r < 3; ++r) {
      const Pack xs = load(x.data() + i, kPer * r), vs = load(v.data() + i, kPer * r),
                 ws = load(w.data() + i, kPer * r);
      good &= (xs >= lo[r]) & (xs <= hi[r]) & (vs - vs == 0) & (ws - ws == 0);
    }
  bool all = true;
  for (std::size_t l = 0; l < kPer; ++l) all &= good[l] != 0;
  for (std::size_t i = packed; i < n; ++i)
    all &= inside_closed_box(x[i], lo_m, hi_m) & v[i].allFinite() & w[i].allFinite();
  return all;
}

}  // namespace grainflow
