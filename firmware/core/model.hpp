// The N-joint revolute chain of seed section 2.1: base {0}, links {1..N} at their
// centres of mass along principal axes, tool {t}.
#pragma once

#include "lie.hpp"

#include <array>
#include <limits>

namespace gimbal {

/// Non-deduced parameter type: algorithms deduce S and N from the Model alone, so any
/// Eigen expression (Identity(), a + b, a block) can be passed where a vector is expected.
template <typename T> struct NonDeduced { using type = T; };
template <typename T> using In = typename NonDeduced<T>::type;

template <typename S, int N> using VecN = Eigen::Matrix<S, N, 1>;
template <typename S, int N> using MatN = Eigen::Matrix<S, N, N>;
template <typename S, int N> using Mat6N = Eigen::Matrix<S, 6, N>;
template <typename S, int N> using Mat3N = Eigen::Matrix<S, 3, N>;

/// Constants of a chain (Pinocchio's Model). Built once (on the host from URDF,
/// firmware/host/urdf_model.hpp; on the MCU from generated constants), never
/// modified by the algorithms.
///
/// Frames: {0} is the base link's own frame (the URDF root link frame, the frame the
/// vehicle's pose and twist are given in). {i}, i = 1..N, sits at link i's centre of
/// mass with axes along its principal axes (eq 9-11, det P = +1), so its spatial
/// inertia is diag(inertia_i, mass_i I). The base keeps a general spatial inertia
/// about its own origin because only the base reaction wrench (eq 41) uses it.
template <typename S, int N> struct Model {
  static_assert(N >= 1, "a chain has at least one joint");
  using Scalar = S;
  static constexpr int joints = N;

  /// The members' initialisers below, out of line and optimised for size: inlined at -O3 they
  /// were 1 KB of stores each time a model was made on the Cortex-M4F (a controller's own copy,
  /// the one it is configured with).
  [[gnu::cold, gnu::noinline]] Model() {}

  /// Spatial inertia of the base body about the origin of {0}, in {0} [kg, kg m, kg m^2].
  Mat6<S> base_inertia = Mat6<S>::Zero();
  /// g_{i-1,i}(0): frame {i} seen from {i-1} at zero joint angles (eq 18).
  std::array<SE3<S>, std::size_t(N)> home{};
  /// A_{b_i} = [xi; u]: screw axis of joint i expressed in {i} (eq 13), |xi| = 1.
  Mat6N<S, N> screw = Mat6N<S, N>::Zero();
  /// Principal moments of inertia of link i about its COM [kg m^2] (Lambda, eq 10).
  Mat3N<S, N> inertia = Mat3N<S, N>::Zero();
  /// Mass of link i [kg].
  VecN<S, N> mass = VecN<S, N>::Zero();
  /// g_{N,t}: tool frame {t} seen from {N}.
  SE3<S> tool{};
  /// Gravity in the world frame [m/s^2].
  Vec3<S> gravity = Vec3<S>(S(0), S(0), S(-9.81));

  /// Joint friction: tau_friction = viscous qd + coulomb sign(qd) [N m s/rad], [N m].
  VecN<S, N> viscous = VecN<S, N>::Zero();
  VecN<S, N> coulomb = VecN<S, N>::Zero();
  /// Joint limits [rad], [rad/s], [N m]; +-infinity where the URDF gives none.
  VecN<S, N> lower = VecN<S, N>::Constant(-std::numeric_limits<S>::infinity());
  VecN<S, N> upper = VecN<S, N>::Constant(std::numeric_limits<S>::infinity());
  VecN<S, N> velocity_limit = VecN<S, N>::Constant(std::numeric_limits<S>::infinity());
  VecN<S, N> effort_limit = VecN<S, N>::Constant(std::numeric_limits<S>::infinity());
  /// Whether joint i has limits: a continuous joint's are infinite (limits 1e9 rad apart or more
  /// count as none).
  bool limited(int i) const { return upper(i) - lower(i) < S(1e9); }

  /// \name Derived constants, written by finalize() from the parameters above
  /// (quiet NaN until then, so an unfinalised model poisons every result).
  /// The recursions run in joint-aligned frames {J_i}: origin on joint axis i, z along
  /// xi_i. Eq 20, 28, 37 and 41 hold in any body-fixed frame (a change of frame
  /// V' = Ad^{-1} V commutes with them); in {J_i} the exponential of eq 18 is a rotation
  /// about z (12 flops instead of a Rodrigues formula) and tau_i is one wrench component.
  /// @{
  /// T_i = g_{i,J_i}: joint frame i seen from the COM frame {i}.
  std::array<SE3<S>, std::size_t(N)> joint_frame = nan_transforms();
  /// X_i = g_{J_{i-1},J_i}(0) (with {J_0} = {0}), so g_{J_{i-1},J_i}(q) = X_i exp([e_z; h_i e_z] q_i).
  std::array<SE3<S>, std::size_t(N)> joint_home = nan_transforms();
  /// Pitch h_i = xi_i . u_i of each screw (0 for a revolute joint) [m/rad].
  VecN<S, N> pitch = VecN<S, N>::Constant(std::numeric_limits<S>::quiet_NaN());
  /// Link inertias in {J_i}: mass m_i, first moment m_i c (COM c in {J_i}) [kg m] and
  /// rotational inertia about the origin of {J_i} [kg m^2].
  Mat3N<S, N> joint_first_moment = Mat3N<S, N>::Constant(std::numeric_limits<S>::quiet_NaN());
  std::array<Mat3<S>, std::size_t(N)> joint_inertia = nan_matrices();
  /// g_{J_N,t}: the tool seen from the last joint frame.
  SE3<S> joint_tool = nan_transforms()[0];
  /// base_inertia as mass, first moment [kg m] and rotational inertia about the origin of {0}.
  S base_mass = std::numeric_limits<S>::quiet_NaN();
  Vec3<S> base_first_moment = Vec3<S>::Constant(std::numeric_limits<S>::quiet_NaN());
  Mat3<S> base_rotational_inertia = Mat3<S>::Constant(std::numeric_limits<S>::quiet_NaN());
  /// @}

  /// The number of parameters set_parameters() reads: base_inertia, home[i] (R, p), screw,
  /// inertia, mass, tool (R, p), gravity, viscous, coulomb, lower, upper, velocity_limit,
  /// effort_limit, in this order, each matrix in its storage (column-major) order.
  static constexpr int parameter_count() { return 36 + 12 * N + 6 * N + 3 * N + N + 12 + 3 + 6 * N; }
  /// Sets the parameters from one flat list (parameter_count() of them), then finalize()s: how
  /// `gimbal model header` hands a model to a target that parses no files (on the Cortex-M4F a
  /// table of constants and this loop cost a third of the code that sets each entry).
  [[gnu::cold]] void set_parameters(const S* p) {
    const auto take = [&p](auto& a) {
      for (int i = 0; i < int(a.size()); ++i) a.data()[i] = *p++;
    };
    take(base_inertia);
    for (SE3<S>& h : home) {
      take(h.R);
      take(h.p);
    }
    take(screw);
    take(inertia);
    take(mass);
    take(tool.R);
    take(tool.p);
    take(gravity);
    take(viscous);
    take(coulomb);
    take(lower);
    take(upper);
    take(velocity_limit);
    take(effort_limit);
    finalize();
  }

  /// Computes the derived constants; call after setting or changing any parameter. (Cold: it
  /// runs at start-up, optimised for size.)
  [[gnu::cold]] void finalize() {
    for (int i = 0; i < N; ++i) {
      const auto k = static_cast<std::size_t>(i);
      const Vec3<S> xi = screw.col(i).template head<3>().normalized();
      const Vec3<S> u = screw.col(i).template tail<3>();
      pitch(i) = xi.dot(u);
      // x axis: perpendicular to xi, from the coordinate axis least aligned with it.
      Vec3<S> e = Vec3<S>::Zero();
      int least = 0;
      xi.cwiseAbs().minCoeff(&least);
      e(least) = S(1);
      const Vec3<S> x = e.cross(xi).normalized();
      SE3<S> T;
      T.R.col(0) = x;
      T.R.col(1) = xi.cross(x);
      T.R.col(2) = xi;
      T.p = xi.cross(u);  // the point of the axis closest to the COM
      joint_frame[k] = T;
      const SE3<S> prev = i == 0 ? SE3<S>::Identity() : joint_frame[k - 1];
      joint_home[k] = prev.inverse() * home[k] * T;
      // Link inertia seen from {J_i}: COM at c = -R^T p, rotational inertia shifted to the origin.
      const Vec3<S> c = -(T.R.transpose() * T.p);
      const Mat3<S> Ic = T.R.transpose() * inertia.col(i).asDiagonal() * T.R;
      const Mat3<S> C = so3::hat<S>(c);
      joint_first_moment.col(i) = mass(i) * c;
      joint_inertia[k] = Ic - mass(i) * C * C;
    }
    joint_tool = joint_frame[std::size_t(N - 1)].inverse() * tool;
    // base_inertia = [[I, hat(h)], [hat(h)^T, m]] (spatial_inertia): read the blocks back.
    base_mass = base_inertia(5, 5);
    base_first_moment = so3::vee<S>(base_inertia.template topRightCorner<3, 3>());
    base_rotational_inertia = base_inertia.template topLeftCorner<3, 3>();
  }

  template <typename T> Model<T, N> cast() const {
    Model<T, N> m;
    m.base_inertia = base_inertia.template cast<T>();
    for (size_t i = 0; i < size_t(N); ++i) m.home[i] = home[i].template cast<T>();
    m.screw = screw.template cast<T>();
    m.inertia = inertia.template cast<T>();
    m.mass = mass.template cast<T>();
    m.tool = tool.template cast<T>();
    m.gravity = gravity.template cast<T>();
    m.viscous = viscous.template cast<T>();
    m.coulomb = coulomb.template cast<T>();
    m.lower = lower.template cast<T>();
    m.upper = upper.template cast<T>();
    m.velocity_limit = velocity_limit.template cast<T>();
    m.effort_limit = effort_limit.template cast<T>();
    m.finalize();
    return m;
  }

 private:
  static std::array<SE3<S>, std::size_t(N)> nan_transforms() {
    std::array<SE3<S>, std::size_t(N)> a{};
    for (auto& g : a) {
      g.R.setConstant(std::numeric_limits<S>::quiet_NaN());
      g.p.setConstant(std::numeric_limits<S>::quiet_NaN());
    }
    return a;
  }
  static std::array<Mat3<S>, std::size_t(N)> nan_matrices() {
    std::array<Mat3<S>, std::size_t(N)> a{};
    for (auto& m : a) m.setConstant(std::numeric_limits<S>::quiet_NaN());
    return a;
  }
};

/// Motion of the base {0}: pose in the world, body twist [omega; v] and its time
/// derivative, both in {0} (V_{b_0} and V-dot_{b_0} of eq 7 and 57-58).
template <typename S> struct BaseMotion {
  SE3<S> pose{};
  Vec6<S> twist = Vec6<S>::Zero();
  Vec6<S> twist_dot = Vec6<S>::Zero();
};

/// Spatial inertia about the origin of a frame whose COM sits at c with rotational
/// inertia Ic about the COM (both in that frame): [[Ic - m hat(c)^2, m hat(c)], [-m hat(c), m I]].
template <typename S> inline Mat6<S> spatial_inertia(S m, const Vec3<S>& c, const Mat3<S>& Ic) {
  const Mat3<S> C = so3::hat<S>(c);
  Mat6<S> G;
  G.template topLeftCorner<3, 3>() = Ic - m * C * C;
  G.template topRightCorner<3, 3>() = m * C;
  G.template bottomLeftCorner<3, 3>() = -m * C;
  G.template bottomRightCorner<3, 3>() = m * Mat3<S>::Identity();
  return G;
}

/// Spatial inertia G_i = diag(inertia_i, mass_i I) of link i (eq 38), 0-based i.
template <typename S, int N> inline Mat6<S> link_inertia(const Model<S, N>& model, int i) {
  Mat6<S> G = Mat6<S>::Zero();
  G.template topLeftCorner<3, 3>().diagonal() = model.inertia.col(i);
  G.template bottomRightCorner<3, 3>().diagonal().setConstant(model.mass(i));
  return G;
}

}  // namespace gimbal
