// Forward kinematics, body Jacobian and the rate kinematics of the rate loop.
#pragma once

#include "data.hpp"
#include "sincos.hpp"
#include "xyz.hpp"

namespace gimbal {

/// Joint transforms g_{J_{i-1},J_i}(q) = X_i exp([e_z; h_i e_z] q_i) (eq 18 in the joint-aligned
/// frames of Model::finalize: a rotation about z and a shift h_i q_i along it) into data.joint.
template <typename S, int N>
inline void joint_transforms(const Model<S, N>& model, Data<S, N>& data, const In<VecN<S, N>>& q) {
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const SE3<S>& X = model.joint_home[k];
    S s, c;
    sincos<S>(q(i), s, c);
    SE3<S>& g = data.joint[k];
    g.R.col(0) = c * X.R.col(0) + s * X.R.col(1);
    g.R.col(1) = c * X.R.col(1) - s * X.R.col(0);
    g.R.col(2) = X.R.col(2);
    g.p = X.p + X.R.col(2) * (model.pitch(i) * q(i));
  }
}

/// Forward kinematics (eq 3, as the product of eq 18 over the chain): fills data.joint,
/// data.link (g_{0,J_i}) and data.tool (g_{0,t}); returns g_{0,t}.
/// The world pose of the tool is base.pose * data.tool.
/// \param[in] q joint angles (dim N) [rad].
template <typename S, int N>
inline const SE3<S>& forward_kinematics(const Model<S, N>& model, Data<S, N>& data,
                                        const In<VecN<S, N>>& q) {
  joint_transforms<S, N>(model, data, q);
  data.link[0] = data.joint[0];
  for (std::size_t k = 1; k < std::size_t(N); ++k) data.link[k] = data.link[k - 1] * data.joint[k];
  data.tool = data.link[std::size_t(N - 1)] * model.joint_tool;
  return data.tool;
}

/// Body Jacobian of the tool (eq 7-8): column i = Ad_{g_{i,t}}^{-1} A_{b_i}, 6 x N, so that
/// V_{b_t} = Ad_{g_{0,t}}^{-1} V_{b_0} + J^b qd. Needs data.joint (forward_kinematics).
template <typename S, int N>
inline const Mat6N<S, N>& body_jacobian(const Model<S, N>& model, Data<S, N>& data) {
  SE3<S> g = model.joint_tool;  // g_{J_i,t}, starting at i = N
  for (int i = N - 1; i >= 0; --i) {
    // Ad_g^{-1} A for the screw A = [e_z; h e_z] of joint i in {J_i}, g = (R, p):
    // [R^T e_z; R^T (h e_z - p x e_z)], with p x e_z = (p_y, -p_x, 0).
    const Vec3<S> u(-g.p.y(), g.p.x(), model.pitch(i));
    data.body_jacobian.col(i) << g.R(2, 0), g.R(2, 1), g.R(2, 2), mul_transpose<S>(g.R, u);
    if (i > 0) g = data.joint[static_cast<std::size_t>(i)] * g;
  }
  return data.body_jacobian;
}

/// Forward kinematics and the body Jacobian (eq 3 and eq 7-8) in one backward pass over the
/// chain: g_{J_i,t} = g_{J_i,J_{i+1}} g_{J_{i+1},t} gives column i, and at the base g_{0,t}.
/// N transform products instead of the 2N - 1 of forward_kinematics then body_jacobian. Fills
/// data.joint, data.tool and data.body_jacobian (not data.link); returns data.tool.
template <typename S, int N>
inline const SE3<S>& tool_kinematics(const Model<S, N>& model, Data<S, N>& data, const In<VecN<S, N>>& q) {
  using detail::Cols;
  using detail::Xyz;
  joint_transforms<S, N>(model, data, q);
  Cols<S> R = detail::cols<S>(model.joint_tool.R);  // g_{J_i,t} = (R, p), starting at i = N - 1
  Xyz<S> p = detail::xyz<S>(model.joint_tool.p);
#pragma GCC unroll 8
  for (int i = N - 1; i >= 0; --i) {
    // Column i, Ad_g^{-1} [e_z; h e_z] = [R^T e_z; R^T (h e_z - p x e_z)] (as body_jacobian).
    const Xyz<S> u{-p.y, p.x, model.pitch(i)};
    const Xyz<S> lin = mul_transpose(R, u);
    auto col = data.body_jacobian.col(i);
    col(0) = R.c0.z, col(1) = R.c1.z, col(2) = R.c2.z, col(3) = lin.x, col(4) = lin.y, col(5) = lin.z;
    const SE3<S>& gj = data.joint[static_cast<std::size_t>(i)];
    const Cols<S> Rj = detail::cols<S>(gj.R);
    p = Rj * p + detail::xyz<S>(gj.p);
    R = Cols<S>{Rj * R.c0, Rj * R.c1, Rj * R.c2};
  }
  detail::store<S>(data.tool.R, R);
  data.tool.p = Vec3<S>(p.x, p.y, p.z);
  return data.tool;
}

/// J_omega-dot qd (eq 105 applied to the joint rates) and J_omega qd, from the body Jacobian
/// alone: column i of J-dot is -ad_{V_{>i}} J_i (body_jacobian_derivative), whose angular rows
/// are j_i x w_{>i} with w_{>i} = sum_{k>i} j_k qd_k; the sum over i ends at J_omega qd.
/// Needs data.body_jacobian.
template <typename S, int N>
inline void angular_jacobian_derivative_apply(const Data<S, N>& data, const In<VecN<S, N>>& qd, Vec3<S>& jdot_qd,
                                              Vec3<S>& j_qd) {
  using detail::Xyz;
  Xyz<S> w{S(0), S(0), S(0)}, r{S(0), S(0), S(0)};
#pragma GCC unroll 8
  for (int i = N - 1; i >= 0; --i) {
    const Xyz<S> j{data.body_jacobian(0, i), data.body_jacobian(1, i), data.body_jacobian(2, i)};
    r = r + qd(i) * cross(j, w);
    w = w + qd(i) * j;
  }
  jdot_qd = Vec3<S>(r.x, r.y, r.z);
  j_qd = Vec3<S>(w.x, w.y, w.z);
}

/// Time derivative of the body Jacobian for joint rates qd: column i is
/// -ad_{V_{>i}} J_i with V_{>i} = sum_{j>i} J_j qd_j (the twist of {t} relative to {i}).
/// Needs data.body_jacobian. Its top three rows are J_omega-dot (eq 105).
template <typename S, int N>
inline const Mat6N<S, N>& body_jacobian_derivative(Data<S, N>& data, const In<VecN<S, N>>& qd) {
  Vec6<S> V = Vec6<S>::Zero();
  for (int i = N - 1; i >= 0; --i) {
    const Vec6<S> Ji = data.body_jacobian.col(i);
    data.body_jacobian_dot.col(i) = -se3::ad_apply<S>(V, Ji);
    V += Ji * qd(i);
  }
  return data.body_jacobian_dot;
}

/// J_omega (eq 103): the angular rows of the body Jacobian, 3 x N.
template <typename S, int N> inline Mat3N<S, N> angular_jacobian(const Data<S, N>& data) {
  return data.body_jacobian.template topRows<3>();
}
/// J_omega-dot (eq 105): the angular rows of the body Jacobian derivative, 3 x N.
template <typename S, int N> inline Mat3N<S, N> angular_jacobian_derivative(const Data<S, N>& data) {
  return data.body_jacobian_dot.template topRows<3>();
}

/// Body twist of the tool (eq 7): Ad_{g_{0,t}}^{-1} V_{b_0} + J^b qd.
/// Needs data.tool and data.body_jacobian.
template <typename S, int N>
inline Vec6<S> tool_twist(const Data<S, N>& data, const In<Vec6<S>>& base_twist, const In<VecN<S, N>>& qd) {
  return se3::Ad_inverse_apply<S>(data.tool, base_twist) + data.body_jacobian * qd;
}

/// Base-motion term of eq 102: the base angular rate seen in the tool frame,
/// Ad_{R_{0t}}^{-1} omega_{b_0} = R_{0t}^T omega_{b_0}.
template <typename S, int N>
inline Vec3<S> base_rate_in_tool(const Data<S, N>& data, const In<Vec3<S>>& base_rate) {
  return mul_transpose<S>(data.tool.R, base_rate);
}

/// Its time derivative (eq 106): d/dt(R_{0t}^T omega_0) = -(J_omega qd) x (R_{0t}^T omega_0) +
/// R_{0t}^T omega_0-dot. Needs data.tool and data.body_jacobian.
template <typename S, int N>
inline Vec3<S> base_rate_in_tool_derivative(const Data<S, N>& data, const In<VecN<S, N>>& qd,
                                            const In<Vec3<S>>& base_rate, const In<Vec3<S>>& base_rate_dot) {
  const Vec3<S> w_rel = data.body_jacobian.template topRows<3>() * qd;
  const Mat3<S> Rt = data.tool.R.transpose();
  return -w_rel.cross(Rt * base_rate) + Rt * base_rate_dot;
}

}  // namespace gimbal
