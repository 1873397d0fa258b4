// Seeded, reproducible pseudo-random numbers for the plant simulator: xoshiro256** seeded by
// splitmix64, uniform by the top 53 bits, normal by Box-Muller. Freestanding (no <random>: its
// distributions differ between standard libraries, so its streams are not reproducible).
#pragma once

#include <cmath>
#include <cstdint>

namespace gimbal::sim {

/// splitmix64 (Steele, Lea, Flood 2014): one step on state x, returns the mixed output.
inline std::uint64_t splitmix64(std::uint64_t& x) {
  std::uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

/// xoshiro256** 1.0 (Blackman, Vigna 2018), state filled from the seed by splitmix64.
/// Same seed -> the same stream on every platform (uniform() is exact integer arithmetic;
/// normal() goes through std::log, std::sqrt, std::cos, std::sin, which glibc rounds the same
/// way on every x86-64 and aarch64 machine, but another libm may differ in the last ulp).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : seed_(seed) {
    std::uint64_t x = seed;
    for (auto& w : s_) w = splitmix64(x);
  }

  /// The next 64 random bits.
  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  /// Uniform in [0, 1), a multiple of 2^-53.
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }
  /// Uniform in [a, b).
  double uniform(double a, double b) { return a + (b - a) * uniform(); }

  /// Standard normal N(0, 1) (Box-Muller; the second value of each pair is kept for the next call).
  double normal() {
    if (has_spare_) {
      has_spare_ = false;
      return spare_;
    }
    const double u1 = 1.0 - uniform();  // (0, 1]: log is finite
    const double u2 = uniform();
    const double r = std::sqrt(-2.0 * std::log(u1));
    const double a = 6.283185307179586476925 * u2;
    spare_ = r * std::sin(a);
    has_spare_ = true;
    return r * std::cos(a);
  }

  /// An independent stream derived from this generator's seed and a stream number, not from
  /// its current state: fork(k) is the same whatever was drawn before, so adding a noise
  /// source (a new stream number) never shifts the others.
  Rng fork(std::uint64_t stream) const {
    std::uint64_t x = seed_ ^ 0x6a09e667f3bcc909ULL;
    const std::uint64_t a = splitmix64(x);
    std::uint64_t y = stream ^ 0xbb67ae8584caa73bULL;
    const std::uint64_t b = splitmix64(y);
    return Rng(a ^ rotl(b, 31) ^ 0x3c6ef372fe94f82bULL);
  }

  /// The seed this generator was built from.
  std::uint64_t seed() const { return seed_; }

 private:
  static std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

  std::uint64_t seed_;
  std::uint64_t s_[4]{};
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace gimbal::sim
