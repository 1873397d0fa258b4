// Setpoints and modes: the desired tool orientation R_d (world), its spatial rate and
// acceleration, from the mode and the user's commands, slew- and acceleration-limited on
// SO(3). No Euler angles: everything is a rotation matrix or a rotation vector; headings
// (angles about the world vertical) appear only to follow the vehicle.
#pragma once

#include "config.hpp"
#include "geometry.hpp"

namespace gimbal::control {

enum class AngleFrame : std::uint8_t { world = 0, vehicle = 1 };

/// A user command: a mode and its arguments. Rates [rad/s]: pan about the world vertical,
/// tilt about the camera's y axis, roll about the camera's x (optical) axis. The camera's axes
/// and the angle mode's orientations are those of the camera frame, the tool frame turned so
/// that at zero joint angles it has the base's axes (x forward, y left, z up: REP 103):
/// SetpointGenerator::set_home. With a tool frame that has them already (sim/models/), the two
/// are one.
template <typename S> struct Command {
  Mode mode = Mode::lock;
  S pan_rate = S(0), tilt_rate = S(0), roll_rate = S(0);
  Vec4<S> quaternion_wxyz = Vec4<S>(S(1), S(0), S(0), S(0));  ///< angle mode target
  AngleFrame frame = AngleFrame::world;
  bool follow_pitch = false;  ///< follow mode: pitch follows the vehicle too
  Mode after_recenter = Mode::lock;
};

/// The reference the pose law tracks.
template <typename S> struct Reference {
  Mat3<S> R = Mat3<S>::Identity();      ///< R_d, tool orientation desired in the world
  Vec3<S> rate = Vec3<S>::Zero();        ///< its spatial angular rate w_d (eq 77) [rad/s]
  Vec3<S> rate_dot = Vec3<S>::Zero();    ///< its time derivative [rad/s^2]
};

template <typename S> inline S wrap_angle(S a) {
  const S pi = S(3.14159265358979323846), two_pi = S(6.283185307179586);
  while (a > pi) a -= two_pi;
  while (a < -pi) a += two_pi;
  return a;
}

/// The vehicle's heading (angle about the world z of its x axis) and elevation (angle of
/// its x axis above the horizontal) [rad].
template <typename S> inline void heading_elevation(const Mat3<S>& R0, S& heading, S& elevation) {
  const Vec3<S> x = R0.col(0);
  const S h = std::sqrt(x.x() * x.x() + x.y() * x.y());
  heading = std::atan2(x.y(), x.x());
  elevation = std::atan2(x.z(), h);
}

template <typename S> class SetpointGenerator {
 public:
  [[gnu::cold]] void configure(const SetpointConfig<S>& c, S rate_hz) {
    config_ = c;
    dt_ = S(1) / rate_hz;
    rate_hz_ = rate_hz;
  }

  /// H = R_{0t}(0), the tool's orientation in the base frame at zero joint angles. The camera
  /// frame of the commands is R_t H^T: an angle goal Q (world) is the tool orientation Q H.
  void set_home(const Mat3<S>& H) {
    home_ = H;
    recenter_pose_ = H;
  }

  /// The recenter's goal along the joints (Controller): the tool's pose on the vehicle, R_{0t}(q),
  /// at the joint angles of this tick's point of the path to zero, and whether the path has
  /// arrived (the recenter ends only then). Without a path the recenter's goal is the zero pose
  /// itself, H.
  void set_recenter_pose(const Mat3<S>& pose, bool arrived) {
    recenter_pose_ = pose;
    recenter_arrived_ = arrived;
  }
  /// A recenter runs, or is queued for the next step.
  bool recentering() const { return mode_ == Mode::recenter || recenter_pending(); }
  bool recenter_pending() const { return has_pending_ && pending_.mode == Mode::recenter; }

  /// Start from the current tool orientation at rest (on activation).
  void reset(const Mat3<S>& R_tool, const Mat3<S>& R_vehicle) {
    ref_.R = R_tool;
    ref_.rate.setZero();
    ref_.rate_dot.setZero();
    enter(Mode::lock, R_tool, R_vehicle);
    command_ = Command<S>{};
  }

  /// Queues a command; it takes effect on the next step (mode entry captures the reference).
  void command(const Command<S>& c) {
    pending_ = c;
    has_pending_ = true;
    has_goal_ = false;
  }
  /// As command() with an angle (world frame) goal given as a rotation matrix.
  void command_goal(const Mat3<S>& goal) {
    Command<S> c;
    c.mode = Mode::angle;
    command(c);
    pending_goal_ = goal;
    has_goal_ = true;
  }

  /// One tick. R_vehicle: base attitude R_0; w_vehicle: its spatial rate (world).
  const Reference<S>& step(const Mat3<S>& R_vehicle, const Vec3<S>& w_vehicle_world) {
    if (has_pending_) {
      has_pending_ = false;
      const bool re_enter = pending_.mode != command_.mode || pending_.mode == Mode::angle ||
                            pending_.mode == Mode::recenter || pending_.follow_pitch != command_.follow_pitch;
      command_ = pending_;
      command_.pan_rate = clamp_abs(command_.pan_rate, config_.command_rate_limit);
      command_.tilt_rate = clamp_abs(command_.tilt_rate, config_.command_rate_limit);
      command_.roll_rate = clamp_abs(command_.roll_rate, config_.command_rate_limit);
      if (re_enter) enter(command_.mode, ref_.R, R_vehicle);
    }
    Vec3<S> goal_rate = Vec3<S>::Zero();  // spatial rate of the goal (feed-forward)
    S tau = S(0);
    switch (mode_) {
      case Mode::lock: break;
      case Mode::follow: follow(R_vehicle, goal_rate); tau = S(0); break;
      case Mode::fpv:
        goal_ = R_vehicle * offset_;
        goal_rate = w_vehicle_world;
        tau = config_.fpv_time_constant;
        break;
      case Mode::rate: {
        const Vec3<S> w = S(command_.pan_rate) * Vec3<S>::UnitZ() +
                          mul<S>(mul_by_transpose<S>(goal_, home_), Vec3<S>(command_.roll_rate, command_.tilt_rate, S(0)));
        goal_ = so3::exp<S>(Vec3<S>(w * dt_)) * goal_;
        orthonormalize<S>(goal_);
        goal_rate = w;
        break;
      }
      case Mode::angle:
        if (command_.frame == AngleFrame::vehicle) {
          goal_ = R_vehicle * mul<S>(so3::from_quaternion_wxyz<S>(command_.quaternion_wxyz), home_);
          goal_rate = w_vehicle_world;
        }
        break;
      case Mode::recenter:
        // R_0 R_{0t}(q_path): the tool's pose at zero joint angles at the path's end.
        goal_ = mul<S>(R_vehicle, recenter_pose_);
        goal_rate = w_vehicle_world;
        break;
    }
    slew(goal_rate, tau);
    if (mode_ == Mode::recenter && recenter_arrived_ && so3::log<S>(Mat3<S>(goal_ * ref_.R.transpose())).norm() < config_.recenter_tolerance &&
        ref_.rate.norm() < S(0.05)) {
      command_.mode = command_.after_recenter;
      enter(command_.mode, ref_.R, R_vehicle);
    }
    return ref_;
  }

  /// Turns the reference and the goals by C (world frame, left-multiplied; its rates are kept):
  /// the part of the error a gimbal with fewer than 3 axes cannot correct (Controller). The
  /// vehicle-relative goals (FPV, recenter, angles in the vehicle frame) are recomputed each
  /// step and stay as they are.
  [[gnu::cold]] void turn(const Mat3<S>& C) {
    ref_.R = mul<S>(C, ref_.R);
    orthonormalize<S>(ref_.R);
    goal_ = mul<S>(C, goal_);
    entry_ = mul<S>(C, entry_);
  }

  Mode mode() const { return mode_; }
  const Reference<S>& reference() const { return ref_; }
  const Mat3<S>& goal() const { return goal_; }

 private:
  static S clamp_abs(S x, S m) { return x > m ? m : (x < -m ? -m : (x == x ? x : S(0))); }

  [[gnu::cold]] void enter(Mode m, const Mat3<S>& R_ref, const Mat3<S>& R_vehicle) {
    mode_ = m;
    goal_ = R_ref;
    entry_ = R_ref;
    offset_ = R_vehicle.transpose() * R_ref;
    heading_elevation<S>(R_vehicle, entry_heading_, entry_elevation_);
    follow_heading_ = entry_heading_;
    follow_elevation_ = entry_elevation_;
    if (m == Mode::angle && command_.frame == AngleFrame::world)
      goal_ = has_goal_ ? pending_goal_ : mul<S>(so3::from_quaternion_wxyz<S>(command_.quaternion_wxyz.normalized()), home_);
    has_goal_ = false;
  }

  // Move x toward target with deadband and time constant; returns the rate of x.
  S chase(S& x, S target, S dt) const {
    const S d = wrap_angle<S>(target - x);
    const S db = config_.follow_deadband, tc = config_.follow_time_constant;
    if (std::abs(d) <= db) return S(0);
    const S excess = d > S(0) ? d - db : d + db;
    const S step = tc > S(0) ? excess * (dt / (tc + dt)) : excess;
    x = wrap_angle<S>(x + step);
    return step / dt;
  }

  void follow(const Mat3<S>& R_vehicle, Vec3<S>& goal_rate) {
    S heading, elevation;
    heading_elevation<S>(R_vehicle, heading, elevation);
    const S yaw_rate = chase(follow_heading_, heading, dt_);
    S pitch_rate = S(0);
    if (command_.follow_pitch) pitch_rate = chase(follow_elevation_, elevation, dt_);
    // Pitch about the entry heading's lateral axis (left), then yaw about the vertical.
    S sh, ch;
    sincos<S>(entry_heading_, sh, ch);
    const Vec3<S> lateral(-sh, ch, S(0));
    const Mat3<S> Rz = so3::exp<S>(Vec3<S>(S(0), S(0), wrap_angle<S>(follow_heading_ - entry_heading_)));
    const Mat3<S> Rp = so3::exp<S>(Vec3<S>(lateral * -(follow_elevation_ - entry_elevation_)));
    goal_ = Rz * Rp * entry_;
    goal_rate = yaw_rate * Vec3<S>::UnitZ() - pitch_rate * (Rz * lateral);
  }

  // Second-order slew limiter: the reference chases the goal at most max_rate, with at most
  // max_acceleration, braking in time (speed <= sqrt(2 a |e|)), plus the goal's own rate.
  void slew(const Vec3<S>& goal_rate, S tau) {
    const Vec3<S> e = so3::log<S>(mul_by_transpose<S>(goal_, ref_.R));  // spatial error
    const S n = e.norm();
    S speed = std::sqrt(S(2) * config_.max_acceleration * n);
    speed = std::min(speed, config_.max_rate);
    speed = std::min(speed, n * S(20));     // linear near zero: no chatter
    if (tau > S(0)) speed = std::min(speed, n / tau);
    speed = std::min(speed, n * rate_hz_);  // never step past the goal
    Vec3<S> want = goal_rate;
    if (n > S(0)) want += e * (speed / n);
    // (without a goal rate, |want| is speed, at most max_rate already)
    if (goal_rate.x() != S(0) || goal_rate.y() != S(0) || goal_rate.z() != S(0)) {
      const S wn = want.norm();
      if (wn > config_.max_rate) want *= config_.max_rate / wn;
    }
    Vec3<S> dw = want - ref_.rate;
    const S dmax = config_.max_acceleration * dt_;
    const S dn2 = dw.squaredNorm();
    if (dn2 > dmax * dmax) dw *= dmax / std::sqrt(dn2);
    ref_.rate += dw;
    flush_tiny<S, 3>(ref_.rate);  // it decays to zero in lock
    ref_.rate_dot = dw * rate_hz_;
    ref_.R = mul<S>(so3::exp<S>(Vec3<S>(ref_.rate * dt_)), ref_.R);
    orthonormalize<S>(ref_.R);
  }

  SetpointConfig<S> config_{};
  S dt_ = S(0.001), rate_hz_ = S(1000);
  Command<S> command_{}, pending_{};
  bool has_pending_ = false, has_goal_ = false;
  Mat3<S> pending_goal_ = Mat3<S>::Identity();
  Mode mode_ = Mode::lock;
  Reference<S> ref_{};
  Mat3<S> home_ = Mat3<S>::Identity();  // H, set_home
  Mat3<S> recenter_pose_ = Mat3<S>::Identity();  // set_recenter_pose
  bool recenter_arrived_ = true;
  Mat3<S> goal_ = Mat3<S>::Identity(), entry_ = Mat3<S>::Identity(), offset_ = Mat3<S>::Identity();
  S entry_heading_ = S(0), entry_elevation_ = S(0), follow_heading_ = S(0), follow_elevation_ = S(0);
};

}  // namespace gimbal::control
