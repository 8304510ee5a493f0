#include "engine/reference_lattice.hpp"

#include <array>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <numbers>
#include <string>

#include "engine/errors.hpp"

namespace grainflow {

namespace {
// MT19937 as CPython's random module drives it (Modules/_randommodule.c, after Matsumoto and
// Nishimura's reference code): seeded through init_by_array with the seed's 32-bit words.
class PythonRandom {
 public:
  explicit PythonRandom(std::uint32_t seed) { init_by_array(seed); }

  /// random.random(): 53 bits from two draws.
  double random() {
    const std::uint32_t a = next() >> 5, b = next() >> 6;
    return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0);
  }
  /// random.uniform(a, b).
  double uniform(double a, double b) { return a + (b - a) * random(); }
  /// random.shuffle(x) of Python 3.11: Fisher-Yates from the end with _randbelow.
  template <class T>
  void shuffle(std::vector<T>& x) {
    for (std::size_t i = x.size(); i-- > 1;) std::swap(x[i], x[below(i + 1)]);
  }

 private:
  static constexpr int kN = 624, kM = 397;

  void init_genrand(std::uint32_t s) {
    mt_[0] = s;
    for (int i = 1; i < kN; ++i)
      mt_[i] = 1812433253U * (mt_[i - 1] ^ (mt_[i - 1] >> 30)) + static_cast<std::uint32_t>(i);
    index_ = kN;
  }
  void init_by_array(std::uint32_t key) {
    init_genrand(19650218U);
    int i = 1;
    for (int k = kN; k > 0; --k) {  // key length 1: j is always 0
      mt_[i] = (mt_[i] ^ ((mt_[i - 1] ^ (mt_[i - 1] >> 30)) * 1664525U)) + key;
      if (++i >= kN) {
        mt_[0] = mt_[kN - 1];
        i = 1;
      }
    }
    for (int k = kN - 1; k > 0; --k) {
      mt_[i] = (mt_[i] ^ ((mt_[i - 1] ^ (mt_[i - 1] >> 30)) * 1566083941U)) -
               static_cast<std::uint32_t>(i);
      if (++i >= kN) {
        mt_[0] = mt_[kN - 1];
        i = 1;
      }
    }
    mt_[0] = 0x80000000U;
  }
  std::uint32_t next() {
    if (index_ >= kN) twist();
    std::uint32_t y = mt_[index_++];
    y ^= y >> 11;
    y ^= (y << 7) & 0x9d2c5680U;
    y ^= (y << 15) & 0xefc60000U;
    return y ^ (y >> 18);
  }
  void twist() {
    for (int k = 0; k < kN; ++k) {
      const std::uint32_t y = (mt_[k] & 0x80000000U) | (mt_[(k + 1) % kN] & 0x7fffffffU);
      mt_[k] = mt_[(k + kM) % kN] ^ (y >> 1) ^ ((y & 1U) ? 0x9908b0dfU : 0U);
    }
    index_ = 0;
  }
  // _randbelow_with_getrandbits: k = n.bit_length() bits, redrawn until below n.
  std::size_t below(std::size_t n) {
    const int k = std::bit_width(n);
    for (;;) {
      const std::size_t r = next() >> (32 - k);
      if (r < n) return r;
    }
  }

  std::array<std::uint32_t, kN> mt_{};
  int index_ = kN;
};

// The value a data file line holds for x printed with this format.
double as_printed(const char* format, double x) {
  char text[64];
  std::snprintf(text, sizeof text, format, x);
  return std::strtod(text, nullptr);
}

// gen_init.py's geometry, in its order of operations (the same doubles).
constexpr double kOrificeZ = 0.10, kOrificeHalf = 0.02, kSectionHalf = 0.05, kTopZ = 0.33;
constexpr double kSpacing = 2.5e-3, kJitter = 0.07e-3;
constexpr double kClearance = kReferenceDiameterMax / 2 + 0.15e-3;

bool inside_hopper(double x, double y, double z) {
  static const double s60 = std::sin(60 * (std::numbers::pi / 180));
  static const double c60 = std::cos(60 * (std::numbers::pi / 180));
  if (std::abs(x) > kSectionHalf - kClearance || std::abs(y) > kSectionHalf - kClearance)
    return false;
  if (z < kOrificeZ + kClearance || z > kTopZ - kClearance) return false;
  for (const double u : {x, -x, y, -y})
    if (-s60 * (u - kOrificeHalf) + c60 * (z - kOrificeZ) < kClearance) return false;
  return true;
}
}  // namespace

std::vector<ParticleSpec> reference_hopper_lattice(std::int64_t count, double density_kg_m3) {
  PythonRandom rng(12345);
  const int n1 = static_cast<int>(2 * kSectionHalf / kSpacing) + 2;
  std::vector<Vec3> sites;
  for (int k = 0; std::ssize(sites) < count; ++k) {
    const double z = kOrificeZ + kClearance + k * kSpacing;
    if (z > kTopZ - kClearance)
      throw InputError("particles.count = " + std::to_string(count) +
                       ": the reference hopper holds only " + std::to_string(sites.size()) +
                       " sites of gen_init.py's lattice");
    std::vector<Vec3> layer;
    for (int i = -n1; i <= n1; ++i)
      for (int j = -n1; j <= n1; ++j) {
        const double x = (i + 0.5) * kSpacing, y = (j + 0.5) * kSpacing;
        if (inside_hopper(x, y, z)) layer.emplace_back(x, y, z);
      }
    rng.shuffle(layer);
    sites.insert(sites.end(), layer.begin(), layer.end());
  }
  sites.resize(static_cast<std::size_t>(count));

  std::vector<ParticleSpec> out;
  out.reserve(sites.size());
  for (const Vec3& site : sites) {
    ParticleSpec p;
    p.id = out.size() + 1;
    const double d = rng.uniform(kReferenceDiameterMin, kReferenceDiameterMax);
    const double x = site.x() + rng.uniform(-kJitter, kJitter);
    const double y = site.y() + rng.uniform(-kJitter, kJitter);
    const double z = site.z() + rng.uniform(-kJitter, kJitter);
    p.radius_m = 0.5 * as_printed("%.6e", d);
    p.density_kg_m3 = density_kg_m3;
    p.position = Vec3(as_printed("%.7e", x), as_printed("%.7e", y), as_printed("%.7e", z));
    out.push_back(p);
  }
  return out;
}

}  // namespace grainflow
