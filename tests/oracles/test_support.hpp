// Helpers shared by the oracle tests: model paths, a deterministic random source, errors.
#pragma once

#include "oracle_types.hpp"

#include <cmath>
#include <cstdint>
#include <random>
#include <string>

namespace gimbal::oracle::test {

struct ModelCase {
  const char* name;
  const char* path;  // relative to the source tree
  int dof;
};

inline const ModelCase kModels[] = {
    {"gimbal_yrp", "sim/models/gimbal_yrp.urdf", 3},
    {"nonorthogonal3", "tests/models/nonorthogonal3.urdf", 3},
    {"arm6", "tests/models/arm6.urdf", 6},
};

inline std::string source_path(const char* relative) { return std::string(GIMBAL_SOURCE_DIR) + "/" + relative; }

/// Seeded, platform-independent random numbers (mt19937_64 is specified bit for bit; the
/// standard distributions are not, so they are not used).
class Random {
 public:
  explicit Random(std::uint64_t seed) : engine_(seed) {}
  double uniform(double lo, double hi) {
    const double u = static_cast<double>(engine_() >> 11) * 0x1.0p-53;  // [0, 1)
    return lo + (hi - lo) * u;
  }
  Eigen::VectorXd uniform(Eigen::Index n, double lo, double hi) {
    Eigen::VectorXd v(n);
    for (Eigen::Index i = 0; i < n; ++i) v(i) = uniform(lo, hi);
    return v;
  }
  Vector6d uniform6(double lo, double hi) {
    Vector6d v;
    for (Eigen::Index i = 0; i < 6; ++i) v(i) = uniform(lo, hi);
    return v;
  }
  /// Uniformly distributed unit quaternion [w, x, y, z] (rejection from the 4-ball).
  Eigen::Vector4d quaternion() {
    for (;;) {
      Eigen::Vector4d q(uniform(-1, 1), uniform(-1, 1), uniform(-1, 1), uniform(-1, 1));
      const double n = q.norm();
      if (n > 0.1 && n < 1.0) return q / n;
    }
  }

 private:
  std::mt19937_64 engine_;
};

/// State for a fixed base (arbitrary orientation, at rest): q in [-pi, pi], qd and qdd in
/// [-3, 3], tip wrench entries in [-2, 2].
inline State random_fixed_base_state(Random& r, Eigen::Index n) {
  State s = State::at_rest(n);
  s.q = r.uniform(n, -M_PI, M_PI);
  s.qd = r.uniform(n, -3, 3);
  s.qdd = r.uniform(n, -3, 3);
  s.base_quaternion_wxyz = r.quaternion();
  s.tip_wrench = r.uniform6(-2, 2);
  return s;
}

/// State for a moving base: as above plus base twist and twist_dot entries in [-2, 2] and a
/// base position in [-1, 1]^3.
inline State random_moving_base_state(Random& r, Eigen::Index n) {
  State s = random_fixed_base_state(r, n);
  s.base_position = Eigen::Vector3d(r.uniform(-1, 1), r.uniform(-1, 1), r.uniform(-1, 1));
  s.base_twist = r.uniform6(-2, 2);
  s.base_twist_dot = r.uniform6(-2, 2);
  return s;
}

/// |a - b| / |b| (Frobenius / Euclidean norms), with |b| floored at `floor` so that a
/// quantity that vanishes is compared absolutely.
template <typename A, typename B> double relative_error(const A& a, const B& b, double floor = 1e-12) {
  return (a - b).norm() / std::max(b.norm(), floor);
}

}  // namespace gimbal::oracle::test
