// Moving-base inverse dynamics (RNEA), closed-form M, c, g and forward dynamics.
#pragma once

#include "kinematics.hpp"

namespace gimbal {

/// Joint friction torque the actuators must overcome: viscous qd + coulomb sign(qd) [N m].
/// This is -tau_f^xi of eq 72 (the seed's tau_f^xi is the torque friction applies).
template <typename S, int N>
inline VecN<S, N> friction_torque(const Model<S, N>& model, const In<VecN<S, N>>& qd) {
  VecN<S, N> t;
  for (int i = 0; i < N; ++i) {
    const S sgn = qd(i) > S(0) ? S(1) : (qd(i) < S(0) ? S(-1) : S(0));
    t(i) = model.viscous(i) * qd(i) + model.coulomb(i) * sgn;
  }
  return t;
}

namespace detail {

// G_i V for the diagonal link inertia diag(inertia_i, mass_i I) (eq 38).
template <typename S, int N>
inline Vec6<S> link_inertia_apply(const Model<S, N>& model, int i, const In<Vec6<S>>& V) {
  Vec6<S> r;
  r << model.inertia.col(i).cwiseProduct(V.template head<3>()), model.mass(i) * V.template tail<3>();
  return r;
}

// One recursive Newton-Euler pass (eq 20, 28, corrected 37): fills data.twist,
// data.accel, data.wrench, data.tau (no friction) and data.base_wrench.
// accel0 already carries gravity as a fictitious upward acceleration of the base.
template <typename S, int N>
inline void rnea_pass(const Model<S, N>& model, Data<S, N>& data, const In<Vec6<S>>& twist0,
                      const In<Vec6<S>>& accel0, const In<VecN<S, N>>& q, const In<VecN<S, N>>& qd,
                      const In<VecN<S, N>>& qdd, const In<Vec6<S>>& tip_wrench) {
  joint_transforms<S, N>(model, data, q);
  // Forward: V_i = Ad^{-1} V_{i-1} + A_i qd_i (eq 20); V-dot_i = Ad^{-1} V-dot_{i-1} +
  // ad_{V_i} A_i qd_i + A_i qdd_i (eq 28).
  Vec6<S> V = twist0, A = accel0;
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<size_t>(i);
    const Vec6<S> Ai = model.screw.col(i);
    V = se3::Ad_inverse_apply<S>(data.joint[k], V) + Ai * qd(i);
    A = se3::Ad_inverse_apply<S>(data.joint[k], A) + se3::ad_apply<S>(V, Ai) * qd(i) + Ai * qdd(i);
    data.twist[k] = V;
    data.accel[k] = A;
  }
  // Backward (corrected eq 37): F_i = G_i V-dot_i - ad_{V_i}^T G_i V_i + Ad_{g_{i,i+1}}^{-T} F_{i+1};
  // the tool passes on -F_tip, the wrench link N applies to the environment (eq 59).
  Vec6<S> F = se3::Ad_inverse_transpose_apply<S>(model.tool, Vec6<S>(-tip_wrench));
  for (int i = N - 1; i >= 0; --i) {
    const auto k = static_cast<size_t>(i);
    F = detail::link_inertia_apply(model, i, data.accel[k]) -
        se3::ad_transpose_apply<S>(data.twist[k], detail::link_inertia_apply(model, i, data.twist[k])) + F;
    data.wrench[k] = F;
    data.tau(i) = model.screw.col(i).dot(F);  // tau_i = A_{b_i}^T F_{i-1,i} (eq 39, correction 4)
    F = se3::Ad_inverse_transpose_apply<S>(data.joint[k], F);
  }
  // Base (corrected eq 41): F_{f,0} = G_0 V-dot_0 - ad_{V_0}^T G_0 V_0 + Ad_{g_{0,1}}^{-T} F_{0,1}.
  data.base_wrench = model.base_inertia * accel0 -
                     se3::ad_transpose_apply<S>(twist0, Vec6<S>(model.base_inertia * twist0)) + F;
}

// Base acceleration with gravity folded in: V-dot_0 - [0; R_0^T g].
template <typename S>
inline Vec6<S> accel_with_gravity(const In<Mat3<S>>& R0, const In<Vec6<S>>& twist_dot, const In<Vec3<S>>& gravity) {
  Vec6<S> a = twist_dot;
  a.template tail<3>() -= R0.transpose() * gravity;
  return a;
}

}  // namespace detail

/// Recursive Newton-Euler inverse dynamics on a moving base (eq 19-41, corrections 1 and 4).
/// Writes data.tau (the actuator torques, friction included, dim N) [N m] and
/// data.base_wrench (the wrench the vehicle applies to the base, [moment; force] in {0}
/// about its origin) and returns data.tau:
///   tau = M qdd + c + g - J^T tip_wrench + friction(qd)   (eq 72).
/// \param[in] base the base pose, body twist and its derivative.
/// \param[in] q, qd, qdd joint angles, rates, accelerations (dim N).
/// \param[in] tip_wrench wrench the environment applies to the tool, [moment; force] in {t}.
template <typename S, int N>
inline const VecN<S, N>& rnea(const Model<S, N>& model, Data<S, N>& data, const BaseMotion<S>& base,
                              const In<VecN<S, N>>& q, const In<VecN<S, N>>& qd, const In<VecN<S, N>>& qdd,
                              const In<Vec6<S>>& tip_wrench = Vec6<S>::Zero()) {
  detail::rnea_pass<S, N>(model, data, base.twist,
                    detail::accel_with_gravity<S>(base.pose.R, base.twist_dot, model.gravity), q, qd,
                    qdd, tip_wrench);
  data.tau += friction_torque<S, N>(model, qd);
  return data.tau;
}

/// Gravity torque g(q) (eq 73c) for the base orientation R0; into data.gravity.
template <typename S, int N>
inline const VecN<S, N>& gravity_torque(const Model<S, N>& model, Data<S, N>& data, const In<Mat3<S>>& R0,
                                        const In<VecN<S, N>>& q) {
  const VecN<S, N> z = VecN<S, N>::Zero();
  detail::rnea_pass<S, N>(model, data, Vec6<S>::Zero(), detail::accel_with_gravity<S>(R0, Vec6<S>::Zero(), model.gravity),
                    q, z, z, Vec6<S>::Zero());
  data.gravity = data.tau;
  return data.gravity;
}

/// Bias torque c(q, qd) + g(q) (eq 73b-c, base motion included, no friction, no tip
/// wrench) = rnea(q, qd, 0); into data.bias.
template <typename S, int N>
inline const VecN<S, N>& bias_torque(const Model<S, N>& model, Data<S, N>& data, const BaseMotion<S>& base,
                                     const In<VecN<S, N>>& q, const In<VecN<S, N>>& qd) {
  detail::rnea_pass<S, N>(model, data, base.twist,
                    detail::accel_with_gravity<S>(base.pose.R, base.twist_dot, model.gravity), q, qd,
                    VecN<S, N>::Zero(), Vec6<S>::Zero());
  data.bias = data.tau;
  return data.bias;
}

/// Composite rigid-body inertia (mass, first moment h = m c, rotational inertia about
/// the frame origin), the 10 numbers of a spatial inertia [[I, hat(h)], [hat(h)^T, m]].
template <typename S> struct CompositeInertia {
  S m;
  Vec3<S> h;
  Mat3<S> I;
  /// G A for a twist A: [I w + h x v; m v - h x w].
  Vec6<S> apply(const In<Vec6<S>>& A) const {
    Vec6<S> r;
    const Vec3<S> w = A.template head<3>(), v = A.template tail<3>();
    r << I * w + h.cross(v), m * v - h.cross(w);
    return r;
  }
  /// The same body seen from the parent frame a, for g = g_{a,b}: Ad_g^{-T} G Ad_g^{-1}.
  CompositeInertia in_parent(const SE3<S>& g) const {
    const Vec3<S> hr = g.R * h;
    const Mat3<S> C = so3::hat<S>(h);
    // rotational inertia about the COM, rotated, then shifted to a's origin
    const Mat3<S> Ic = I + (C * C) / m;
    const Vec3<S> ha = hr + m * g.p;
    const Mat3<S> Ca = so3::hat<S>(ha);
    return CompositeInertia{m, ha, g.R * Ic * g.R.transpose() - (Ca * Ca) / m};
  }
};

/// Joint-space inertia M(q) (eq 73a, M = (L A)^T G (L A)), computed directly by the composite
/// rigid-body recursion rather than by N calls of RNEA. Writes and returns data.M (N x N).
template <typename S, int N>
inline const MatN<S, N>& mass_matrix(const Model<S, N>& model, Data<S, N>& data, const In<VecN<S, N>>& q) {
  joint_transforms<S, N>(model, data, q);
  CompositeInertia<S> Ic{model.mass(N - 1), Vec3<S>::Zero(), model.inertia.col(N - 1).asDiagonal()};
  for (int i = N - 1; i >= 0; --i) {
    if (i < N - 1) {
      Ic = Ic.in_parent(data.joint[static_cast<size_t>(i + 1)]);
      Ic.m += model.mass(i);
      Ic.I.diagonal() += model.inertia.col(i);
    }
    // F = Ic_i A_i carried up the chain: M_ji = A_j^T Ad^{-T}...Ad^{-T} F.
    Vec6<S> F = Ic.apply(model.screw.col(i));
    data.M(i, i) = model.screw.col(i).dot(F);
    for (int j = i - 1; j >= 0; --j) {
      F = se3::Ad_inverse_transpose_apply<S>(data.joint[static_cast<size_t>(j + 1)], F);
      data.M(j, i) = data.M(i, j) = model.screw.col(j).dot(F);
    }
  }
  return data.M;
}

/// Forward dynamics (eq 75; eq 74 states this problem): joint accelerations for the
/// actuator torques tau (dim N) [N m] on a moving base, friction and tip wrench included,
/// qdd = M^{-1} (tau - friction - c - g + J^T tip_wrench), by a fixed-size Cholesky
/// factorisation of M. Writes data.M, data.qdd; returns data.qdd.
template <typename S, int N>
inline const VecN<S, N>& forward_dynamics(const Model<S, N>& model, Data<S, N>& data,
                                          const BaseMotion<S>& base, const In<VecN<S, N>>& q,
                                          const In<VecN<S, N>>& qd, const In<VecN<S, N>>& tau,
                                          const In<Vec6<S>>& tip_wrench = Vec6<S>::Zero()) {
  const VecN<S, N> b = rnea<S, N>(model, data, base, q, qd, VecN<S, N>::Zero(), tip_wrench);
  mass_matrix(model, data, q);
  data.llt.compute(data.M);
  data.qdd = data.llt.solve(tau - b);
  return data.qdd;
}

}  // namespace gimbal
