// Double-precision references built from the model's primary parameters (home, screw,
// principal inertia, mass, tool) only, never from the derived joint-frame constants of
// Model::finalize, so they check the optimised recursions rather than repeat them.
#pragma once

#include "core/dynamics.hpp"
#include "../support/reference_numerics.hpp"
#include "test_support.hpp"

#include <array>

namespace gimbal::test {

template <int N> using Frames = std::array<SE3<double>, std::size_t(N)>;

/// g_{0,i}(q) of the COM frames {i}, by eq 18 with the series matrix exponential.
template <int N> Frames<N> com_frames(const Model<double, N>& m, const VecN<double, N>& q) {
  Frames<N> g;
  Mat4<double> G = Mat4<double>::Identity();
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    G = G * se3::matrix<double>(m.home[k]) * expm<4>(se3::hat<double>(Vec6<double>(m.screw.col(i) * q(i))));
    g[k] = se3::from_matrix<double>(G);
  }
  return g;
}

/// g_{0,t}(q).
template <int N> SE3<double> tool_frame(const Model<double, N>& m, const VecN<double, N>& q) {
  return com_frames<N>(m, q)[std::size_t(N - 1)] * m.tool;
}

/// Body twists V_{b_i} in the COM frames {i} by eq 20 written out with 6x6 matrices.
template <int N>
std::array<Vec6<double>, std::size_t(N)> com_twists(const Model<double, N>& m, const VecN<double, N>& q,
                                                    const VecN<double, N>& qd, const Vec6<double>& V0) {
  std::array<Vec6<double>, std::size_t(N)> V;
  Vec6<double> prev = V0;
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const SE3<double> g = se3::from_matrix<double>(
        Mat4<double>(se3::matrix<double>(m.home[k]) * expm<4>(se3::hat<double>(Vec6<double>(m.screw.col(i) * q(i))))));
    V[k] = test::inverse(se3::Ad<double>(g)) * prev + m.screw.col(i) * qd(i);
    prev = V[k];
  }
  return V;
}

/// Kinetic energy of the links, sum 1/2 V_i^T G_i V_i (eq 38), base excluded.
template <int N>
double kinetic_energy(const Model<double, N>& m, const VecN<double, N>& q, const VecN<double, N>& qd,
                      const Vec6<double>& V0 = Vec6<double>::Zero()) {
  const auto V = com_twists<N>(m, q, qd, V0);
  double T = 0;
  for (int i = 0; i < N; ++i) {
    const Vec6<double>& Vi = V[static_cast<std::size_t>(i)];
    T += 0.5 * Vi.dot(link_inertia<double, N>(m, i) * Vi);
  }
  return T;
}

/// Potential energy of the links in the world, -sum m_i g . c_i, for the base pose g0.
template <int N>
double potential_energy(const Model<double, N>& m, const SE3<double>& g0, const VecN<double, N>& q) {
  const Frames<N> g = com_frames<N>(m, q);
  double U = 0;
  for (int i = 0; i < N; ++i) U -= m.mass(i) * m.gravity.dot((g0 * g[static_cast<std::size_t>(i)]).p);
  return U;
}

/// The base's mass and COM in {0}, read from its spatial inertia [[., m hat(c)], [., m I]].
inline double base_mass(const Mat6<double>& G0) { return G0(3, 3); }
inline Vec3<double> base_com(const Mat6<double>& G0) {
  return so3::vee<double>(Mat3<double>(G0.topRightCorner<3, 3>())) / G0(3, 3);
}

}  // namespace gimbal::test
