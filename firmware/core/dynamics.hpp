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

// Newton-Euler of one body in body coordinates about a body-fixed origin o, for twist
// [w; v] and acceleration [wd; b] (gravity folded in): with the classical acceleration of
// o, a_o = b + w x v, and the body's mass m, first moment hc = m c and rotational inertia I
// about o, F = G V-dot - ad_V^T G V is
//   force  f = m a_o + wd x hc + w x (w x hc),
//   moment n = I wd + w x (I w) + hc x a_o.
template <typename S> struct BodyWrench {
  Xyz<S> n, f;  // [moment; force]
};
template <typename S>
inline BodyWrench<S> newton_euler(S m, const Xyz<S>& hc, const Cols<S>& I, const Xyz<S>& w, const Xyz<S>& v,
                                  const Xyz<S>& wd, const Xyz<S>& b) {
  const Xyz<S> ao = b + cross(w, v);
  return {I * wd + cross(w, I * w) + cross(hc, ao), m * ao + cross(wd, hc) + cross(w, cross(w, hc))};
}

// One recursive Newton-Euler pass (eq 20, 28, corrected 37 and 41) in the joint frames
// {J_i}, where A_i = [e_z; h_i e_z]: fills data.joint (eq 18, as joint_transforms does),
// data.twist, data.accel, data.wrench, data.tau (no friction) and data.base_wrench. accel0
// carries gravity as a fictitious upward acceleration of the base. kJointsGiven: data.joint
// already holds the transforms for q (forward_kinematics ran), q is not read. kBaseWrench
// false: data.base_wrench is left as it was (the rate loop does not need it). kBuffers false:
// data.twist, data.accel and data.wrench are left as they were too (only data.tau is written).
template <typename S, int N, bool kJointsGiven = false, bool kBaseWrench = true, bool kBuffers = true>
inline void rnea_pass(const Model<S, N>& model, Data<S, N>& data, const In<Vec6<S>>& twist0,
                      const In<Vec6<S>>& accel0, const In<VecN<S, N>>& q, const In<VecN<S, N>>& qd,
                      const In<VecN<S, N>>& qdd, const In<Vec6<S>>& tip_wrench) {
  const Xyz<S> w0 = xyz<S>(twist0, 0), v0 = xyz<S>(twist0, 3);
  const Xyz<S> a0 = xyz<S>(accel0, 0), b0 = xyz<S>(accel0, 3);
  // The base's own term of eq 41 first, G_0 V-dot_0 - ad_{V_0}^T G_0 V_0 (G_0 in its 10-number
  // form: model.base_mass, base_first_moment, base_rotational_inertia), so that the base
  // motion need not stay live through the recursion.
  BodyWrench<S> F0{};
  if constexpr (kBaseWrench)
    F0 = newton_euler<S>(model.base_mass, xyz<S>(model.base_first_moment), cols<S>(model.base_rotational_inertia), w0,
                         v0, a0, b0);
  // Per-link values stay in locals (no aliasing with the Data stores).
  std::array<BodyWrench<S>, std::size_t(N)> Fb{};
  Xyz<S> w = w0, v = v0, a = a0, b = b0;
  // All sines and cosines first: a library call (float) in the middle of the recursion
  // would make the compiler spill every live value around it.
  std::array<S, std::size_t(N)> sq{}, cq{};
  if constexpr (!kJointsGiven)
    for (int i = 0; i < N; ++i) sincos<S>(q(i), sq[std::size_t(i)], cq[std::size_t(i)]);
  // Forward: V_i = Ad^{-1} V_{i-1} + A_i qd_i (eq 20);
  // V-dot_i = Ad^{-1} V-dot_{i-1} + ad_{V_i} A_i qd_i + A_i qdd_i (eq 28), with
  // Ad^{-1} [w; v] = [R^T w; R^T (v - p x w)] for g_{J_{i-1},J_i}(q) = (R, p).
#pragma GCC unroll 8
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const S h = model.pitch(i), qdi = qd(i), qddi = qdd(i);
    Cols<S> Rk;
    Xyz<S> pk;
    SE3<S>& g = data.joint[k];
    if constexpr (kJointsGiven) {
      Rk = cols<S>(g.R);
      pk = xyz<S>(g.p);
    } else {
      // g_{J_{i-1},J_i}(q) = X_i exp([e_z; h e_z] q) (eq 18): R = X.R Rz(q), p = X.p + h q X.R e_z.
      const SE3<S>& X = model.joint_home[k];
      const Cols<S> XR = cols<S>(X.R);
      const S s = sq[k], c = cq[k];
      Rk = Cols<S>{c * XR.c0 + s * XR.c1, c * XR.c1 - s * XR.c0, XR.c2};
      pk = xyz<S>(X.p) + (h * q(i)) * XR.c2;
      store<S>(g.R, Rk);
      g.p = Vec3<S>(pk.x, pk.y, pk.z);
    }
    Xyz<S> wi = mul_transpose(Rk, w), vi = mul_transpose(Rk, v - cross(pk, w));
    Xyz<S> ai = mul_transpose(Rk, a), bi = mul_transpose(Rk, b - cross(pk, a));
    wi.z += qdi;
    vi.z += h * qdi;
    // ad_{V_i} A_i = [w x e_z; v x e_z + h w x e_z], with x x e_z = (x_y, -x_x, 0).
    ai.x += wi.y * qdi;
    ai.y -= wi.x * qdi;
    ai.z += qddi;
    bi.x += (vi.y + h * wi.y) * qdi;
    bi.y -= (vi.x + h * wi.x) * qdi;
    bi.z += h * qddi;
    w = wi;
    v = vi;
    a = ai;
    b = bi;
    if constexpr (kBuffers) {
      store<S>(data.twist[k], wi, vi);
      store<S>(data.accel[k], ai, bi);
    }
    // The link's own G_i V-dot_i - ad_{V_i}^T G_i V_i, now: the backward pass only sums and carries.
    Fb[k] = newton_euler<S>(model.mass(i), xyz<S>(Vec3<S>(model.joint_first_moment.col(i))),
                            cols<S>(model.joint_inertia[k]), wi, vi, ai, bi);
  }
  // Backward (corrected eq 37): F_i = G_i V-dot_i - ad_{V_i}^T G_i V_i + Ad_{g_{i,i+1}}^{-T} F_{i+1},
  // G_i V-dot_i - ad_{V_i}^T G_i V_i by newton_euler; the tool passes on -F_tip, the wrench
  // link N applies to the environment (eq 59).
  Xyz<S> fm{S(0), S(0), S(0)}, ff{S(0), S(0), S(0)};
  if (!tip_wrench.isZero(S(0))) {
    const Vec6<S> Ft = se3::Ad_inverse_transpose_apply<S>(model.joint_tool, Vec6<S>(-tip_wrench));
    fm = xyz<S>(Ft, 0);
    ff = xyz<S>(Ft, 3);
  }
#pragma GCC unroll 8
  for (int i = N - 1; i >= 0; --i) {
    const auto k = static_cast<std::size_t>(i);
    fm = fm + Fb[k].n;
    ff = ff + Fb[k].f;
    if constexpr (kBuffers) store<S>(data.wrench[k], fm, ff);
    data.tau(i) = fm.z + model.pitch(i) * ff.z;  // tau_i = A_{b_i}^T F_{i-1,i} (eq 39, correction 4)
    if (!kBaseWrench && i == 0) break;
    // Carry into the parent frame: Ad^{-T} F = [R m + p x R f; R f], g = (R, p) as just stored.
    const SE3<S>& g = data.joint[k];
    const Cols<S> Rk = cols<S>(g.R);
    ff = Rk * ff;
    fm = Rk * fm + cross(xyz<S>(g.p), ff);
  }
  // Base (corrected eq 41): F_{f,0} = G_0 V-dot_0 - ad_{V_0}^T G_0 V_0 + Ad_{g_{0,1}}^{-T} F_{0,1}.
  if constexpr (kBaseWrench) store<S>(data.base_wrench, fm + F0.n, ff + F0.f);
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

/// The rigid-body torques M qdd + c + g (eq 72 without friction and tip wrench; eq 107-109's
/// h~ + M~ w_t-dot for the rate loop's qdd) on the joint transforms already in data.joint: the
/// tick's forward_kinematics for this q computed them, and the recursion does not again.
/// Writes data.tau only (not the per-link buffers, not data.base_wrench); returns data.tau.
template <typename S, int N>
inline const VecN<S, N>& rigid_body_torque(const Model<S, N>& model, Data<S, N>& data, const BaseMotion<S>& base,
                                           const In<VecN<S, N>>& qd, const In<VecN<S, N>>& qdd) {
  detail::rnea_pass<S, N, true, false, false>(model, data, base.twist,
                                detail::accel_with_gravity<S>(base.pose.R, base.twist_dot, model.gravity),
                                VecN<S, N>::Zero(), qd, qdd, Vec6<S>::Zero());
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
    const Vec3<S> hr = mul<S>(g.R, h);
    const Vec3<S> ha = hr + m * g.p;
    // m hat(c_a)^2 - m hat(R c_b)^2 = hat(p) hat(hr) + hat(hr) hat(p) + m hat(p)^2 in closed form:
    // for y x (z x .) terms, X Y + Y X = y z^T + z y^T - 2 (y . z) I; hat(p)^2 = p p^T - |p|^2 I.
    // Written out over the six entries of the symmetric result (Eigen's generic 3 x 3 products
    // are the plant's hot spot, docs/performance.md).
    const Mat3<S> RI = mul<S>(g.R, I);
    const Vec3<S>& p = g.p;
    const S pd = S(2) * p.dot(hr), pp = m * p.squaredNorm();
    CompositeInertia out{m, ha, Mat3<S>()};
    for (int j = 0; j < 3; ++j)
      for (int i = j; i < 3; ++i) {
        S v = RI(i, 0) * g.R(j, 0) + RI(i, 1) * g.R(j, 1) + RI(i, 2) * g.R(j, 2);  // (R I R^T)_ij
        v -= p(i) * hr(j) + hr(i) * p(j) + m * p(i) * p(j);
        if (i == j) v += pd + pp;
        out.I(i, j) = v;
        out.I(j, i) = v;
      }
    return out;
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
/// factorisation of M. Writes data.joint, data.tau (the bias c + g - J^T tip_wrench, without
/// friction), data.M, data.llt and data.qdd, not the per-link buffers nor data.base_wrench (the
/// plant calls it at every RK4 stage); returns data.qdd. data.llt.info() != Eigen::Success means
/// M was not positive definite (a broken model): qdd is then meaningless.
template <typename S, int N>
inline const VecN<S, N>& forward_dynamics(const Model<S, N>& model, Data<S, N>& data,
                                          const BaseMotion<S>& base, const In<VecN<S, N>>& q,
                                          const In<VecN<S, N>>& qd, const In<VecN<S, N>>& tau,
                                          const In<Vec6<S>>& tip_wrench = Vec6<S>::Zero()) {
  detail::rnea_pass<S, N, false, false, false>(model, data, base.twist,
                                               detail::accel_with_gravity<S>(base.pose.R, base.twist_dot, model.gravity),
                                               q, qd, VecN<S, N>::Zero(), tip_wrench);
  detail::mass_matrix_from_joints<S, N>(model, data);  // the pass left g_{i-1,i}(q) in data.joint
  data.llt.compute(data.M);
  data.qdd = data.llt.solve(VecN<S, N>(tau - friction_torque<S, N>(model, qd) - data.tau));
  return data.qdd;
}

}  // namespace gimbal
