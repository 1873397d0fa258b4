// The rate loop of seed 3.2: computed torque, eq 107-112, with the base-motion terms of
// eq 102-106, a singularity-robust J_omega inverse (correction 6), torque limits and integrator
// anti-windup; and the PID-only baseline at the same bandwidth.
#pragma once

#include "config.hpp"
#include "core/dynamics.hpp"
#include "core/smooth_sign.hpp"

#include <Eigen/LU>

namespace gimbal::control {

/// The damping's joint weights near a singularity: 1 + |dH/dq_i| for a joint with limits, H =
/// sum (u - l)^2 / (4 (u - q)(q - l)) (Chan and Dubey's joint-limit gradient: 1 mid-range,
/// growing without bound at a limit), 0.1 for a joint without (a continuous yaw). A yaw-pitch-roll
/// gimbal looking straight down pans with its yaw, not half with a roll that runs into its stop.
template <typename S, int N> inline VecN<S, N> joint_limit_weights(const Model<S, N>& model, const VecN<S, N>& q) {
  VecN<S, N> w;
  for (int i = 0; i < N; ++i) {
    if (!model.limited(i)) {
      w(i) = S(0.1);  // no limits
      continue;
    }
    const S l = model.lower(i), u = model.upper(i);
    const S r = u - l, eps = S(1e-3) * r;
    const S du = u - q(i) > eps ? u - q(i) : eps, dl = q(i) - l > eps ? q(i) - l : eps;
    w(i) = S(1) + r * r * std::abs(S(2) * q(i) - u - l) / (S(4) * du * du * dl * dl);
  }
  return w;
}

/// J_omega without the blocked joints (one bit each, Controller::update_blocked): their columns
/// zeroed, as damped_inverse's blocked argument expects.
template <typename S, int N> inline Mat3N<S, N> free_columns(const Mat3N<S, N>& J, unsigned blocked) {
  Mat3N<S, N> F = J;
  for (int i = 0; i < N; ++i)
    if (blocked & (1u << i)) F.col(i).setZero();
  return F;
}

/// Damped (singularity-robust) inverse of J_omega (3 x N), Nakamura-Hanafusa damping:
/// J# = J^T (J J^T + lambda^2 I)^-1 = (J^T J + lambda^2 I)^-1 J^T, lambda^2 = lambda_max^2 (1 - w / w0)^2
/// when the manipulability w = sqrt(det) falls below w0, else 0 (the exact inverse for N = 3).
/// Given the model and q (N <= 3), damped as (J^T J + lambda^2 W)^-1 J^T with the joint weights W
/// of joint_limit_weights: near the singularity, where two axes turn the camera alike, the
/// lighter joint takes the turn. blocked (N <= 3): the joints, one bit each, whose columns of J
/// the caller has zeroed: J# is then the free joints' (its blocked rows zero), and w theirs.
/// Returns w.
template <typename S, int N>
inline S damped_inverse(const Mat3N<S, N>& J, S lambda_max, S w0, Eigen::Matrix<S, N, 3>& out,
                        const Model<S, N>* limits = nullptr, const VecN<S, N>* q = nullptr, unsigned blocked = 0) {
  if constexpr (N <= 3) {
    S w = S(0);
    if constexpr (N == 3) {
      // Square: w = |det J| (= sqrt det(J^T J)), and away from the singularity the exact
      // inverse, adj J / det J.
      if (blocked == 0) {
        Mat3<S> adj;
        const S det = adjugate<S>(J, adj);
        w = std::abs(det);
        if (w >= w0 && w > S(0)) {
          out = (S(1) / det) * adj;
          return w;
        }
      }
    }
    MatN<S, N> A = J.transpose() * J;
    // A blocked joint's zero row and column get a 1 on the diagonal: det A is then the free
    // joints' Gram determinant, and A^-1 J^T has the blocked rows zero.
    for (int i = 0; i < N; ++i)
      if (blocked & (1u << i)) A(i, i) = S(1);
    if (N < 3 || blocked != 0) {
      S det;
      if constexpr (N == 3) {
        Mat3<S> adj;
        det = adjugate<S>(A, adj);
      } else {
        det = A.determinant();
      }
      w = std::sqrt(det > S(0) ? det : S(0));
    }
    const S l = w < w0 ? lambda_max * (S(1) - w / w0) : S(0);
    if (limits != nullptr && q != nullptr && l > S(0)) {
      A.diagonal() += (l * l) * joint_limit_weights<S, N>(*limits, *q);
    } else {
      A.diagonal().array() += l * l;
    }
    if constexpr (N == 3) {
      Mat3<S> adj;
      const S inv = S(1) / adjugate<S>(A, adj);
      out = mul_by_transpose<S>(Mat3<S>(inv * adj), J);
    } else {
      out = A.inverse() * J.transpose();
    }
    return w;
  } else {
    const Mat3<S> A = J * J.transpose();
    const S det = A.determinant();
    const S w = std::sqrt(det > S(0) ? det : S(0));
    const S l = w < w0 ? lambda_max * (S(1) - w / w0) : S(0);
    Mat3<S> Ad = A;
    Ad.diagonal().array() += l * l;
    out = J.transpose() * Ad.inverse();
    return w;
  }
}

template <typename S, int N> struct RateOutput {
  VecN<S, N> torque = VecN<S, N>::Zero();        ///< commanded joint torques, limited [N m]
  VecN<S, N> unlimited = VecN<S, N>::Zero();     ///< before the torque limit [N m]
  VecN<S, N> qdd = VecN<S, N>::Zero();           ///< joint accelerations the law asked for [rad/s^2]
  Vec3<S> rate_error = Vec3<S>::Zero();          ///< e_w (eq 110) [rad/s]
  /// The tool's angular acceleration this command makes, as the law's model has it (in {t}, the
  /// base's motion compensated): nu of eq 112 for computed torque, scaled down by the worst joint's
  /// limited / asked torque when saturated; zero for the baseline, which has no model (its torque
  /// also fights gravity, friction and the base's motion, in unknown parts) [rad/s^2].
  Vec3<S> tool_accel = Vec3<S>::Zero();
  S manipulability = S(0);                       ///< sqrt(det) of J_omega's Gram matrix
  bool saturated = false;
};

template <typename S, int N> class RateController {
 public:
  /// model: the controller's model (finalized); it must outlive the controller.
  [[gnu::cold]] void configure(const ControllerConfig<S, N>& c, const Model<S, N>& model, Data<S, N>& data) {
    law_ = c.rate_law;
    gains_ = gains_from_bandwidth<S>(c.tuning);
    for (int i = 0; i < N; ++i) limit_(i) = std::min(c.torque_limit(i), model.effort_limit(i));
    lambda_ = c.jacobian_damping;
    w0_ = c.jacobian_threshold;
    null_damping_ = c.null_space_damping;
    max_integral_ = c.max_integral_accel;
    feedforward_ = c.angular_accel_feedforward;
    friction_ = c.friction_feedforward;
    inv_friction_velocity_ = S(1) / c.friction_velocity;
    dt_ = S(1) / c.rate_hz;
    // The baseline's constant axis inertias: diag M at the zero pose (what a tuner identifies),
    // M e_i from the rate loop's own RNEA on a still base whose acceleration cancels gravity
    // (the MCU image then carries no composite-rigid-body pass).
    const VecN<S, N> z = VecN<S, N>::Zero();
    joint_transforms<S, N>(model, data, z);  // all the RNEA reads
    BaseMotion<S> still{};
    still.twist_dot.template tail<3>() = model.gravity;
    for (int i = 0; i < N; ++i)
      axis_inertia_(i) = rigid_body_torque<S, N>(model, data, still, z, VecN<S, N>(VecN<S, N>::Unit(i)))(i);
    reset();
  }

  void reset() {
    integral_.setZero();
    joint_integral_.setZero();
    blocked_ = 0;
  }

  /// One rate-loop step. Needs data.joint, data.tool and data.body_jacobian for this q
  /// (tool_kinematics, which the tick has run already); applies J-dot and runs the RNEA.
  /// base: the estimated base motion (BaseEstimator); w_c, w_c_dot: pose law output; w_t:
  /// estimated tool body rate.
  const RateOutput<S, N>& compute(const Model<S, N>& model, Data<S, N>& data, const BaseMotion<S>& base,
                                  const VecN<S, N>& qd, const Vec3<S>& w_c,
                                  const Vec3<S>& w_c_dot, const Vec3<S>& w_t, const VecN<S, N>* q = nullptr,
                                  unsigned blocked = 0) {
    // A blocked joint (at its limit, Controller::update_blocked) takes no part in the task: its
    // column is dropped, which the damped inverse treats as a singularity (row i of J# zero, the
    // integral on the error the other joints can remove), and it is held where it is, below.
    const Mat3N<S, N> J = free_columns<S, N>(data.body_jacobian.template topRows<3>(), blocked);
    Eigen::Matrix<S, N, 3> Jinv;
    out_.manipulability = damped_inverse<S, N>(J, lambda_, w0_, Jinv, &model, q, blocked);
    const bool damped = out_.manipulability < w0_;  // near a singularity (correction 6)
    const Vec3<S> e = w_c - w_t;  // eq 110
    out_.rate_error = e;
    if (law_ == RateLaw::computed_torque) {
      Vec3<S> jd_qd, j_qd;  // J_omega-dot qd (eq 105) and J_omega qd
      angular_jacobian_derivative_apply<S, N>(data, qd, jd_qd, j_qd);
      const Vec3<S> w0 = base.twist.template head<3>(), w0d = base.twist_dot.template head<3>();
      // R_0t^T w_0 and its derivative, -(J_omega qd) x (R_0t^T w_0) + R_0t^T w_0-dot (eq 106).
      // (base_rate_in_tool_derivative, with the J_omega qd just computed.)
      const Vec3<S> w0_t = base_rate_in_tool<S, N>(data, w0);
      const Vec3<S> base_term = cross<S>(w0_t, j_qd) + mul_transpose<S>(data.tool.R, w0d);
      // Near a singularity (or with a joint blocked) the integral takes only the reachable part
      // of the error, J J# e: the rest no joint motion can remove, and its integral would wind up.
      Vec3<S> integral = integral_ + (damped || blocked != 0 ? Vec3<S>(J * (Jinv * e)) : e) * dt_;
      Vec3<S> ki_int = gains_.ki * integral;
      const S n = ki_int.norm();
      if (n > max_integral_) {
        ki_int *= max_integral_ / n;
        integral *= max_integral_ / n;
      }
      Vec3<S> nu = gains_.kp * e + ki_int;  // desired tool angular acceleration (eq 112)
      if (feedforward_) nu += w_c_dot;
      // qdd = J^-1 (w_t-dot - J-dot qd - d/dt(R_0t^T w_0)) (eq 104 solved), then
      // tau = M qdd + c + g = h~ + M~ w_t-dot (eq 107-109) in one RNEA pass.
      VecN<S, N> qdd = Jinv * (nu - jd_qd - base_term);
      // Joint rates that turn the camera not at all (N > 3, or two axes aligned near a
      // singularity) would drift, free, into a joint's stop: damped.
      if (N > 3 || damped) qdd -= null_damping_ * (qd - Jinv * (J * qd));
      if (blocked != 0) hold_blocked(blocked, q, qd, qdd);
      out_.qdd = qdd;
      // Without the model's friction at the measured rates (rnea() adds it, sign(qd) included: at
      // rest that is a bang-bang Coulomb term that kept the camera in a 20 Hz, 0.01 deg limit
      // cycle); friction is fed forward at the reference rates instead, below.
      out_.unlimited = rigid_body_torque<S, N>(model, data, base, qd, qdd);
      if (friction_) {
        // Joint friction (eq 72's tau_f), fed forward at the joint rates that realise the command,
        // qd_ref = J# (w_c - R_0t^T w_0) (eq 102 solved), not at the measured ones: a resting joint
        // then gets no chatter, and the Coulomb step is smoothed over friction_velocity.
        const VecN<S, N> qd_ref = Jinv * (w_c - w0_t);
        for (int i = 0; i < N; ++i)
          out_.unlimited(i) += model.viscous(i) * qd_ref(i) + model.coulomb(i) * smooth_sign<S>(qd_ref(i) * inv_friction_velocity_);
      }
      out_.saturated = limit();
      out_.tool_accel = saturation_scale() * nu;
      if (!out_.saturated) integral_ = integral;  // conditional integration (anti-windup)
    } else {
      // PID-only baseline: per-joint PI on the joint-mapped rate error, constant axis inertia,
      // no gravity, Coriolis or base-motion feed-forward.
      const VecN<S, N> eq = Jinv * e;
      VecN<S, N> integral = joint_integral_ + eq * dt_;
      for (int i = 0; i < N; ++i) {
        const S m = gains_.ki * integral(i);
        if (std::abs(m) > max_integral_) integral(i) = (m > S(0) ? max_integral_ : -max_integral_) / gains_.ki;
      }
      VecN<S, N> acc = gains_.kp * eq + gains_.ki * integral;
      if (blocked != 0) hold_blocked(blocked, q, qd, acc);
      out_.qdd = acc;
      out_.unlimited = axis_inertia_.cwiseProduct(acc);
      out_.saturated = limit();
      out_.tool_accel.setZero();  // the baseline has no model to predict its effect with
      if (!out_.saturated) joint_integral_ = integral;
    }
    blocked_ = blocked;
    return out_;
  }

  /// A blocked joint's acceleration: held at the angle where it was blocked, at the rate loop's
  /// own natural frequency and damping (qdd = wn^2 (q_b - q) - 2 zeta wn qd).
  [[gnu::cold]] void hold_blocked(unsigned blocked, const VecN<S, N>* q, const VecN<S, N>& qd, VecN<S, N>& qdd) {
    for (int i = 0; i < N; ++i) {
      if (!(blocked & (1u << i))) continue;
      if (!(blocked_ & (1u << i)) && q != nullptr) hold_q_(i) = (*q)(i);
      qdd(i) = (q != nullptr ? gains_.ki * (hold_q_(i) - (*q)(i)) : S(0)) - gains_.kp * qd(i);
    }
  }

  const VecN<S, N>& torque_limit() const { return limit_; }
  const VecN<S, N>& axis_inertia() const { return axis_inertia_; }
  const Gains<S>& gains() const { return gains_; }
  /// The rate-error integral int e_w dt of the computed-torque law [rad].
  const Vec3<S>& integral() const { return integral_; }

 private:
  // The smallest limited / asked torque ratio over the joints (1 unsaturated).
  S saturation_scale() const {
    S r = S(1);
    if (!out_.saturated) return r;
    for (int i = 0; i < N; ++i) {
      const S a = std::abs(out_.unlimited(i));
      if (a > S(0) && std::abs(out_.torque(i)) < r * a) r = std::abs(out_.torque(i)) / a;
    }
    return r;
  }

  bool limit() {
    bool sat = false;
    for (int i = 0; i < N; ++i) {
      const S t = out_.unlimited(i);
      S c = t;
      if (c > limit_(i)) c = limit_(i);
      if (c < -limit_(i)) c = -limit_(i);
      if (!(c == c)) c = S(0);
      sat = sat || c != t;
      out_.torque(i) = c;
    }
    return sat;
  }

  RateLaw law_ = RateLaw::computed_torque;
  Gains<S> gains_{};
  VecN<S, N> limit_ = VecN<S, N>::Zero(), axis_inertia_ = VecN<S, N>::Ones();
  S lambda_ = S(0), w0_ = S(0), null_damping_ = S(0), max_integral_ = S(0), dt_ = S(0.001);
  bool feedforward_ = true, friction_ = true;
  S inv_friction_velocity_ = S(100);  ///< 1 / friction_velocity [s/rad]
  Vec3<S> integral_ = Vec3<S>::Zero();
  VecN<S, N> joint_integral_ = VecN<S, N>::Zero();
  RateOutput<S, N> out_{};
  unsigned blocked_ = 0;                       ///< the last step's blocked joints
  VecN<S, N> hold_q_ = VecN<S, N>::Zero();     ///< where each blocked joint is held [rad]
};

}  // namespace gimbal::control
