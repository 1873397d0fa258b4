// Seeded random models and states for the core suites.
//
// Everything is drawn in double from a fixed seed with a portable generator (mt19937_64
// and our own uniform/normal transforms, so the numbers are the same on every standard
// library). Tests of the float code cast the model (Model::cast) and build their double
// reference from the float model cast back, so both see the very same numbers.
#pragma once

#include "core/dynamics.hpp"
#include "test_support.hpp"

#include <cmath>
#include <cstdint>
#include <random>

namespace gimbal::test {

class Rng {
 public:
  explicit Rng(std::uint64_t seed) : engine_(seed) {}

  /// Uniform in [lo, hi).
  double uniform(double lo = 0.0, double hi = 1.0) {
    const double u = static_cast<double>(engine_() >> 11) * 0x1.0p-53;
    return lo + (hi - lo) * u;
  }
  /// Standard normal (Box-Muller).
  double normal() {
    double u1 = uniform();
    while (u1 <= 0.0) u1 = uniform();
    const double u2 = uniform();
    return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * kPi * u2);
  }
  Vec3<double> vec3(double lo, double hi) { return Vec3<double>(uniform(lo, hi), uniform(lo, hi), uniform(lo, hi)); }
  Vec6<double> vec6(double lo, double hi) {
    Vec6<double> v;
    for (int i = 0; i < 6; ++i) v(i) = uniform(lo, hi);
    return v;
  }
  template <int N> VecN<double, N> vec(double lo, double hi) {
    VecN<double, N> v;
    for (int i = 0; i < N; ++i) v(i) = uniform(lo, hi);
    return v;
  }
  /// Uniformly distributed unit vector.
  Vec3<double> unit3() {
    Vec3<double> v;
    do {
      v = Vec3<double>(normal(), normal(), normal());
    } while (v.norm() < 1e-6);
    return v.normalized();
  }
  /// Haar-uniform rotation (normalised Gaussian quaternion).
  Mat3<double> rotation() {
    Eigen::Quaterniond q;
    do {
      q = Eigen::Quaterniond(normal(), normal(), normal(), normal());
    } while (q.norm() < 1e-6);
    return q.normalized().toRotationMatrix();
  }
  /// Rotation vector with angle uniform in [lo, hi] about a uniform axis.
  Vec3<double> rotation_vector(double lo, double hi) { return unit3() * uniform(lo, hi); }
  /// Random rigid transform with each translation component in [-offset, offset].
  SE3<double> transform(double offset) { return SE3<double>{rotation(), vec3(-offset, offset)}; }
  /// Random symmetric positive-definite 3x3 with eigenvalues in [lo, hi].
  Mat3<double> spd3(double lo, double hi) {
    const Mat3<double> R = rotation();
    return R * vec3(lo, hi).asDiagonal() * R.transpose();
  }

 private:
  std::mt19937_64 engine_;
};

struct ModelOptions {
  double mass_lo = 0.2, mass_hi = 1.5;   ///< link masses [kg]
  double size_lo = 0.02, size_hi = 0.1;  ///< radius of gyration per axis [m]
  double link_offset = 0.15;             ///< home translation per component [m]
  double axis_offset = 0.06;             ///< joint-axis point relative to the COM, per component [m]
  double pitch = 0.0;                    ///< max |pitch| of the screws [m/rad] (0: revolute joints)
  bool friction = false;                 ///< viscous and Coulomb joint friction
};

/// Random valid chain (finalised): unit screw axes through random points (A = [xi; r x xi + h xi], r the
/// joint's position relative to the COM, correction 4, h the pitch, 0 unless asked for),
/// random home transforms and tool,
/// principal inertias that satisfy the triangle inequality (from random second moments),
/// positive masses, a base spatial inertia from gimbal::spatial_inertia.
template <int N> Model<double, N> random_model(Rng& rng, const ModelOptions& opt = {}) {
  Model<double, N> m;
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const Vec3<double> xi = rng.unit3();
    const Vec3<double> r = rng.vec3(-opt.axis_offset, opt.axis_offset);
    const double h = opt.pitch > 0 ? rng.uniform(-opt.pitch, opt.pitch) : 0.0;
    m.screw.col(i) << xi, r.cross(xi) + h * xi;
    m.home[k] = rng.transform(opt.link_offset);
    m.mass(i) = rng.uniform(opt.mass_lo, opt.mass_hi);
    // second moments s = m * k^2 per axis; principal moments (sy + sz, sx + sz, sx + sy)
    const double sx = m.mass(i) * std::pow(rng.uniform(opt.size_lo, opt.size_hi), 2);
    const double sy = m.mass(i) * std::pow(rng.uniform(opt.size_lo, opt.size_hi), 2);
    const double sz = m.mass(i) * std::pow(rng.uniform(opt.size_lo, opt.size_hi), 2);
    m.inertia.col(i) << sy + sz, sx + sz, sx + sy;
    if (opt.friction) {
      m.viscous(i) = rng.uniform(0.01, 0.1);
      m.coulomb(i) = rng.uniform(0.01, 0.2);
    }
  }
  m.tool = rng.transform(opt.link_offset);
  const double m0 = rng.uniform(0.5, 3.0);
  m.base_inertia = spatial_inertia<double>(m0, rng.vec3(-0.1, 0.1), rng.spd3(0.005, 0.05));
  m.finalize();
  return m;
}

/// A state of the chain and its surroundings.
template <typename S, int N> struct State {
  VecN<S, N> q = VecN<S, N>::Zero(), qd = VecN<S, N>::Zero(), qdd = VecN<S, N>::Zero(),
             tau = VecN<S, N>::Zero();
  BaseMotion<S> base{};
  Vec6<S> tip = Vec6<S>::Zero();  ///< wrench the environment applies to the tool, in {t}

  template <typename T> State<T, N> cast() const {
    State<T, N> s;
    s.q = q.template cast<T>();
    s.qd = qd.template cast<T>();
    s.qdd = qdd.template cast<T>();
    s.tau = tau.template cast<T>();
    s.base.pose = base.pose.template cast<T>();
    s.base.twist = base.twist.template cast<T>();
    s.base.twist_dot = base.twist_dot.template cast<T>();
    s.tip = tip.template cast<T>();
    return s;
  }
};

struct StateOptions {
  bool moving_base = true;  ///< random base twist and its derivative (else a resting base)
  bool tip = false;         ///< random tip wrench
};

template <int N> State<double, N> random_state(Rng& rng, const StateOptions& opt = {}) {
  State<double, N> s;
  s.q = rng.vec<N>(-kPi, kPi);
  s.qd = rng.vec<N>(-2.0, 2.0);
  s.qdd = rng.vec<N>(-5.0, 5.0);
  s.tau = rng.vec<N>(-2.0, 2.0);
  s.base.pose = rng.transform(2.0);
  if (opt.moving_base) {
    s.base.twist = rng.vec6(-1.5, 1.5);
    s.base.twist_dot = rng.vec6(-4.0, 4.0);
  }
  if (opt.tip) s.tip = rng.vec6(-1.0, 1.0);
  return s;
}

/// A model cast to S and back: the double twin of what the S-typed code sees.
template <typename S, int N> Model<double, N> through(const Model<double, N>& m) {
  return m.template cast<S>().template cast<double>();
}
template <typename S, int N> State<double, N> through(const State<double, N>& s) {
  return s.template cast<S>().template cast<double>();
}

}  // namespace gimbal::test
