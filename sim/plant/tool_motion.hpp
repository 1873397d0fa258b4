// Exact motion of the tool frame {t} from the base motion and the joint trajectory: what an
// ideal IMU on the tool measures.
#pragma once

#include "core/kinematics.hpp"

namespace gimbal::sim {

template <typename S> struct ToolMotion {
  SE3<S> pose_world{};                           ///< g_{s,t} = base pose * g_{0,t}(q)
  Vec6<S> twist = Vec6<S>::Zero();               ///< body twist of {t}, in {t}
  Vec6<S> twist_dot = Vec6<S>::Zero();           ///< its time derivative
  Vec3<S> acceleration_world = Vec3<S>::Zero();  ///< classical acceleration of the origin of {t}, world
  Vec3<S> specific_force = Vec3<S>::Zero();      ///< R_t^T (a_world - gravity): the ideal accelerometer
};

/// V_t = Ad_{g_{0,t}}^{-1} V_0 + J qd and
/// V_t-dot = -ad_{J qd} (Ad_{g_{0,t}}^{-1} V_0) + Ad_{g_{0,t}}^{-1} V_0-dot + J-dot qd + J qdd
/// (d/dt Ad_{g}^{-1} = -ad_{J qd} Ad_{g}^{-1} for g-dot = g hat(J qd)); the classical acceleration
/// of the origin in {t} is v-dot + omega x v. Runs tool_kinematics and body_jacobian_derivative
/// into data.
template <typename S, int N>
ToolMotion<S> tool_motion(const Model<S, N>& model, Data<S, N>& data, const BaseMotion<S>& base,
                          const In<VecN<S, N>>& q, const In<VecN<S, N>>& qd, const In<VecN<S, N>>& qdd) {
  tool_kinematics<S, N>(model, data, q);
  body_jacobian_derivative<S, N>(data, qd);
  const SE3<S>& g = data.tool;
  const Vec6<S> V0 = se3::Ad_inverse_apply<S>(g, base.twist);
  const Vec6<S> Vr = data.body_jacobian * qd;
  ToolMotion<S> out;
  out.pose_world = base.pose * g;
  out.twist = V0 + Vr;
  out.twist_dot = -se3::ad_apply<S>(Vr, V0) + se3::Ad_inverse_apply<S>(g, base.twist_dot) +
                  data.body_jacobian_dot * qd + data.body_jacobian * qdd;
  const Vec3<S> w = out.twist.template head<3>();
  const Vec3<S> a_body = out.twist_dot.template tail<3>() + w.cross(out.twist.template tail<3>());
  out.acceleration_world = out.pose_world.R * a_body;
  out.specific_force = a_body - out.pose_world.R.transpose() * model.gravity;
  return out;
}

}  // namespace gimbal::sim
