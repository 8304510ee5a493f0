#pragma once
// Packs of kLanes doubles, so that the contact law can evaluate several contacts at once (SIMD
// across contacts), and the few operations the law needs, for a pack and for one double alike.
#include <cmath>
#include <cstdint>

#include "engine/vec3.hpp"

namespace grainflow {

/// Contacts evaluated together: eight doubles fill one AVX-512 register, four an AVX one (two
/// SSE2 ones without AVX). Eight took 9 % off the pair loop on a core that splits each 512-bit
/// operation into two 256-bit halves (docs/performance_history_15_16.md, fifteenth round).
#if defined(__AVX512F__)
inline constexpr int kLanes = 8;
#else
inline constexpr int kLanes = 4;
#endif

/// kLanes doubles (GCC/Clang vector extension: arithmetic and comparisons act lane by lane).
using Lanes = double __attribute__((vector_size(kLanes * sizeof(double))));
/// The result of comparing two Lanes: all bits set in a lane where it holds.
using LaneMask = std::int64_t __attribute__((vector_size(kLanes * sizeof(double))));

/// A pack holding s in every lane.
inline Lanes broadcast(double s) {
  return Lanes{} + s;
}

/// A 3-vector of packs: lane l is one contact's vector. Its members follow Eigen's names, so the
/// contact law reads the same for Vec3 and for Lanes3. Not zeroed unless asked (Lanes3{}): the
/// pair kernel fills six of them for every pack.
struct Lanes3 {
  Lanes x, y, z;

  Lanes dot(const Lanes3& b) const { return x * b.x + y * b.y + z * b.z; }
  Lanes squaredNorm() const { return dot(*this); }
  Lanes3 cross(const Lanes3& b) const {
    return {y * b.z - z * b.y, z * b.x - x * b.z, x * b.y - y * b.x};
  }
  Lanes3& operator+=(const Lanes3& b) { return *this = {x + b.x, y + b.y, z + b.z}; }
  Lanes3& operator-=(const Lanes3& b) { return *this = {x - b.x, y - b.y, z - b.z}; }
  Lanes3& operator*=(Lanes s) { return *this = {x * s, y * s, z * s}; }
  /// Lane l as an Eigen vector.
  Vec3 lane(int l) const { return {x[l], y[l], z[l]}; }
  /// Sets lane l from an Eigen vector.
  void set_lane(int l, const Vec3& v) {
    x[l] = v.x();
    y[l] = v.y();
    z[l] = v.z();
  }
};

inline Lanes3 operator+(const Lanes3& a, const Lanes3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
inline Lanes3 operator-(const Lanes3& a, const Lanes3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
inline Lanes3 operator-(const Lanes3& a) {
  return {-a.x, -a.y, -a.z};
}
inline Lanes3 operator*(Lanes s, const Lanes3& a) {
  return {s * a.x, s * a.y, s * a.z};
}
inline Lanes3 operator*(const Lanes3& a, Lanes s) {
  return s * a;
}
inline Lanes3 operator*(double s, const Lanes3& a) {
  return broadcast(s) * a;
}
inline Lanes3 operator*(const Lanes3& a, double s) {
  return broadcast(s) * a;
}
inline Lanes3 operator/(const Lanes3& a, Lanes s) {
  return {a.x / s, a.y / s, a.z / s};
}

// The law's operations, overloaded for one contact (double, Vec3) and for a pack.

inline double root(double a) {
  return std::sqrt(a);
}
inline Lanes root(Lanes a) {
  Lanes r;
  for (int l = 0; l < kLanes; ++l) r[l] = std::sqrt(a[l]);  // vsqrtpd, one per pack
  return r;
}

/// a where the mask holds, else b. Both are evaluated: a discarded lane may be NaN.
inline double where(bool mask, double a, double b) {
  return mask ? a : b;
}
inline Vec3 where(bool mask, const Vec3& a, const Vec3& b) {
  return mask ? a : b;
}
inline Lanes where(LaneMask mask, Lanes a, Lanes b) {
  return mask ? a : b;
}
inline Lanes3 where(LaneMask mask, const Lanes3& a, const Lanes3& b) {
  return {mask ? a.x : b.x, mask ? a.y : b.y, mask ? a.z : b.z};
}

/// max(a, 0) as std::max(a, 0.0) gives it (a NaN stays NaN).
inline double positive_part(double a) {
  return a < 0 ? 0.0 : a;
}
inline Lanes positive_part(Lanes a) {
  return a < Lanes{} ? Lanes{} : a;
}

}  // namespace grainflow
