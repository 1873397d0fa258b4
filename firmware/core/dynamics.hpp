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

// One recursive Newton-Euler pass (eq 20, 28, corrected 37 and 41) in the joint frames
// {J_i}, where A_i = [e_z; h_i e_z]: fills data.joint, data.twist, data.accel, data.wrench,
// data.tau (no friction) and data.base_wrench. accel0 carries gravity as a fictitious
// upward acceleration of the base. Twists and wrenches are handled as (angular, linear)
// 3-vector pairs to keep the per-tick path free of 6-vector shuffles.
template <typename S, int N>
inline void rnea_pass(const Model<S, N>& model, Data<S, N>& data, const In<Vec6<S>>& twist0,
                      const In<Vec6<S>>& accel0, const In<VecN<S, N>>& q, const In<VecN<S, N>>& qd,
                      const In<VecN<S, N>>& qdd, const In<Vec6<S>>& tip_wrench) {
  joint_transforms<S, N>(model, data, q);
  // Forward: V_i = Ad^{-1} V_{i-1} + A_i qd_i (eq 20);
  // V-dot_i = Ad^{-1} V-dot_{i-1} + ad_{V_i} A_i qd_i + A_i qdd_i (eq 28).
  Vec3<S> w = twist0.template head<3>(), v = twist0.template tail<3>();
  Vec3<S> a = accel0.template head<3>(), b = accel0.template tail<3>();
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const SE3<S>& g = data.joint[k];
    const S h = model.pitch(i), qdi = qd(i);
    const Vec3<S> vn = mul_transpose<S>(g.R, v - cross<S>(g.p, w));
    const Vec3<S> bn = mul_transpose<S>(g.R, b - cross<S>(g.p, a));
    w = mul_transpose<S>(g.R, w);
    a = mul_transpose<S>(g.R, a);
    v = vn;
    b = bn;
    w.z() += qdi;
    v.z() += h * qdi;
    // ad_{V_i} A_i = [w x e_z; v x e_z + h w x e_z], with x x e_z = (x_y, -x_x, 0).
    a.x() += w.y() * qdi;
    a.y() -= w.x() * qdi;
    a.z() += qdd(i);
    b.x() += (v.y() + h * w.y()) * qdi;
    b.y() -= (v.x() + h * w.x()) * qdi;
    b.z() += h * qdd(i);
    data.twist[k] << w, v;
    data.accel[k] << a, b;
  }
  // Backward (corrected eq 37): F_i = G_i V-dot_i - ad_{V_i}^T G_i V_i + Ad_{g_{i,i+1}}^{-T} F_{i+1};
  // the tool passes on -F_tip, the wrench link N applies to the environment (eq 59).
  Vec3<S> fm = Vec3<S>::Zero(), ff = Vec3<S>::Zero();
  if (!tip_wrench.isZero(S(0))) {
    const Vec6<S> Ft = se3::Ad_inverse_transpose_apply<S>(model.joint_tool, Vec6<S>(-tip_wrench));
    fm = Ft.template head<3>();
    ff = Ft.template tail<3>();
  }
  for (int i = N - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    const S m = model.mass(i);
    const Vec3<S> hc = model.joint_first_moment.col(i);
    const Mat3<S>& I = model.joint_inertia[k];
    const Vec3<S> wi = data.twist[k].template head<3>(), vi = data.twist[k].template tail<3>();
    const Vec3<S> ai = data.accel[k].template head<3>(), bi = data.accel[k].template tail<3>();
    // G V = [I w + h x v; m v - h x w] for the spatial inertia about the origin of {J_i}.
    const Vec3<S> pm = mul<S>(I, wi) + cross<S>(hc, vi), pf = m * vi - cross<S>(hc, wi);
    // ad_V^T P = [P_m x w + P_f x v; P_f x w]
    fm += mul<S>(I, ai) + cross<S>(hc, bi) - cross<S>(pm, wi) - cross<S>(pf, vi);
    ff += m * bi - cross<S>(hc, ai) - cross<S>(pf, wi);
    data.wrench[k] << fm, ff;
    data.tau(i) = fm.z() + model.pitch(i) * ff.z();  // tau_i = A_{b_i}^T F_{i-1,i} (eq 39, correction 4)
    // Carry into the parent frame: Ad^{-T} F = [R m + p x R f; R f].
    const SE3<S>& g = data.joint[k];
    ff = mul<S>(g.R, ff);
    fm = mul<S>(g.R, fm) + cross<S>(g.p, ff);
  }
  // Base (corrected eq 41): F_{f,0} = G_0 V-dot_0 - ad_{V_0}^T G_0 V_0 + Ad_{g_{0,1}}^{-T} F_{0,1}.
  // G_0 in its 10-number form (model.base_mass, base_first_moment, base_rotational_inertia).
  {
    const S m = model.base_mass;
    const Vec3<S>& hc = model.base_first_moment;
    const Mat3<S>& I = model.base_rotational_inertia;
    const Vec3<S> w0 = twist0.template head<3>(), v0 = twist0.template tail<3>();
    const Vec3<S> a0 = accel0.template head<3>(), b0 = accel0.template tail<3>();
    const Vec3<S> pm = mul<S>(I, w0) + cross<S>(hc, v0), pf = m * v0 - cross<S>(hc, w0);
    fm += mul<S>(I, a0) + cross<S>(hc, b0) - cross<S>(pm, w0) - cross<S>(pf, v0);
    ff += m * b0 - cross<S>(hc, a0) - cross<S>(pf, w0);
    data.base_wrench << fm, ff;
  }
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
/// Like bias_torque, it runs the RNEA recursion and so overwrites data.tau, data.base_wrench
/// and the per-link buffers of a previous rnea call.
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
  /// The same body seen from the parent frame a, for g = g_{a,b}: Ad_g^{-T} G Ad_g^{-1}.
  /// I_a = R I_b R^T - m (hat(c_a)^2 - hat(R c_b)^2) with c_a = R c_b + p: shift the
  /// rotated inertia from the (rotated) child origin to the parent origin.
  CompositeInertia in_parent(const SE3<S>& g) const {
    const Vec3<S> hr = g.R * h;
    const Vec3<S> ha = hr + m * g.p;
    // m hat(c_a)^2 - m hat(R c_b)^2 = hat(p) hat(hr) + hat(hr) hat(p) + m hat(p)^2 in closed form:
    // for y x (z x .) terms, X Y + Y X = y z^T + z y^T - 2 (y . z) I.
    Mat3<S> shift = g.p * hr.transpose();
    shift += shift.transpose().eval();
    shift.diagonal().array() -= S(2) * g.p.dot(hr);
    Mat3<S> pp = m * g.p * g.p.transpose();
    pp.diagonal().array() -= m * g.p.squaredNorm();
    return CompositeInertia{m, ha, g.R * I * g.R.transpose() - shift - pp};
  }
};

namespace detail {
// The composite-rigid-body recursion on the joint transforms already in data.joint.
template <typename S, int N> inline void mass_matrix_from_joints(const Model<S, N>& model, Data<S, N>& data) {
  CompositeInertia<S> Ic{model.mass(N - 1), model.joint_first_moment.col(N - 1),
                         model.joint_inertia[std::size_t(N - 1)]};
  for (int i = N - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    if (i < N - 1) {
      Ic = Ic.in_parent(data.joint[k + 1]);
      Ic.m += model.mass(i);
      Ic.h += model.joint_first_moment.col(i);
      Ic.I += model.joint_inertia[k];
    }
    // F = Ic_i A_i with A_i = [e_z; h_i e_z], carried up the chain: M_ji = A_j^T Ad^{-T}...F.
    const S hp = model.pitch(i);
    const Vec3<S> h_x_ez(Ic.h.y(), -Ic.h.x(), S(0));  // h x e_z
    Vec3<S> fm = Ic.I.col(2) + hp * h_x_ez;
    Vec3<S> ff = -h_x_ez;
    ff.z() += hp * Ic.m;
    data.M(i, i) = fm.z() + hp * ff.z();
    for (int j = i - 1; j >= 0; --j) {
      const SE3<S>& g = data.joint[static_cast<std::size_t>(j + 1)];
      const Vec3<S> rf = mul<S>(g.R, ff);
      fm = mul<S>(g.R, fm) + cross<S>(g.p, rf);
      ff = rf;
      data.M(j, i) = data.M(i, j) = fm.z() + model.pitch(j) * ff.z();
    }
  }
}
}  // namespace detail

/// Joint-space inertia M(q) (eq 73a, M = (L A)^T G (L A)), computed directly by the composite
/// rigid-body recursion rather than by N calls of RNEA. Writes and returns data.M (N x N).
template <typename S, int N>
inline const MatN<S, N>& mass_matrix(const Model<S, N>& model, Data<S, N>& data, const In<VecN<S, N>>& q) {
  joint_transforms<S, N>(model, data, q);
  detail::mass_matrix_from_joints<S, N>(model, data);
  return data.M;
}

/// Forward dynamics (eq 75; eq 74 states this problem): joint accelerations for the
/// actuator torques tau (dim N) [N m] on a moving base, friction and tip wrench included,
/// qdd = M^{-1} (tau - friction - c - g + J^T tip_wrench), by a fixed-size Cholesky
/// factorisation of M. Writes data.M, data.llt, data.qdd (and the rnea buffers); returns
/// data.qdd. data.llt.info() != Eigen::Success means M was not positive definite (a broken
/// model): qdd is then meaningless.
template <typename S, int N>
inline const VecN<S, N>& forward_dynamics(const Model<S, N>& model, Data<S, N>& data,
                                          const BaseMotion<S>& base, const In<VecN<S, N>>& q,
                                          const In<VecN<S, N>>& qd, const In<VecN<S, N>>& tau,
                                          const In<Vec6<S>>& tip_wrench = Vec6<S>::Zero()) {
  const VecN<S, N> b = rnea<S, N>(model, data, base, q, qd, VecN<S, N>::Zero(), tip_wrench);
  detail::mass_matrix_from_joints<S, N>(model, data);  // rnea left g_{i-1,i}(q) in data.joint
  data.llt.compute(data.M);
  data.qdd = data.llt.solve(tau - b);
  return data.qdd;
}

}  // namespace gimbal
