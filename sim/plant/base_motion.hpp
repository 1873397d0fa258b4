// Prescribed vehicle (base {0}) motion, analytic in time: pose, body twist and its derivative
// are computed from closed-form signals with exact first and second derivatives, so the twist
// is the true derivative of the pose and twist_dot the true derivative of the twist.
//
// R(t) = R_e(t) R_v(t): R_e = Rz(psi) Ry(theta) Rx(phi) (yaw, pitch, roll: initial attitude +
// gusts + maneuvers), R_v = the same Euler product of small body-frame rotor-vibration angles.
// p(t) = p_w(t) + R(t) r(t): p_w world motion (gusts, linear-acceleration maneuvers), r a small
// body-frame vibration displacement. Euler angles only generate the motion here; nothing is
// ever converted back to them.
//
// Everything is evaluated in double whatever S is (phases 2 pi f t with t in double seconds
// stay accurate to ~1e-12 rad for hours) and cast to S at the output.
#pragma once

#include "core/model.hpp"
#include "core/sincos.hpp"
#include "random.hpp"

#include <array>
#include <cmath>
#include <cstdint>

namespace gimbal::sim {

namespace motion_detail {
constexpr double kTwoPi = 6.283185307179586476925;
}

/// Rotor vibration: band-limited, as a sum of tones with seeded frequencies in [low_hz, high_hz]
/// and random phases, per axis independent. Amplitudes are rms values of the whole sum.
template <typename S> struct VibrationConfig {
  Vec3<S> angular_rms = Vec3<S>::Zero();  ///< body angular rate rms per body axis x, y, z [rad/s]
  Vec3<S> linear_rms = Vec3<S>::Zero();   ///< body linear acceleration rms per body axis [m/s^2]
  S low_hz = S(80);
  S high_hz = S(200);
  int tones = 24;  ///< per axis, at most kMaxTones
  /// Onset: zero before start_s, a C2 smootherstep over ramp_s, full after (0, 0: always on).
  /// Lets a run calibrate at rest (motors off on the ground) before the rotors spin up.
  S start_s = S(0);
  S ramp_s = S(0);
};

/// Low-frequency gusts: random attitude (added to roll, pitch, yaw) and world acceleration.
template <typename S> struct GustConfig {
  Vec3<S> angle_rms = Vec3<S>::Zero();  ///< rms of roll, pitch, yaw disturbance [rad]
  Vec3<S> linear_rms = Vec3<S>::Zero(); ///< rms world acceleration per world axis [m/s^2]
  S low_hz = S(0.2);
  S high_hz = S(3);
  int tones = 8;  ///< per axis, at most kMaxTones
  S start_s = S(0);  ///< onset as for VibrationConfig
  S ramp_s = S(0);
};

enum class ManeuverKind : std::uint8_t {
  none = 0,             ///< unused slot
  yaw_rate_step,        ///< yaw rate amplitude [rad/s] over the window, smooth ramps in and out
  roll_swing,           ///< roll = amplitude [rad] sin(2 pi f (t - start)) under a smooth envelope
  pitch_swing,          ///< the same on pitch
  linear_acceleration,  ///< world acceleration amplitude [m/s^2] along direction, smooth ramps
};

/// One maneuver, active on [start_s, start_s + duration_s]. Ramps are quintic smoothersteps
/// (C2: value, rate and acceleration continuous) of length ramp_s (clamped to duration_s / 2);
/// the signal is exactly zero outside the window.
template <typename S> struct Maneuver {
  ManeuverKind kind = ManeuverKind::none;
  S amplitude = S(0);     ///< rad/s (yaw_rate_step), rad (swings), m/s^2 (linear_acceleration)
  S frequency_hz = S(0);  ///< swings only
  S start_s = S(0);
  S duration_s = S(0);
  S ramp_s = S(0.2);
  Vec3<S> direction = Vec3<S>::UnitX();  ///< linear_acceleration: world direction (normalised on use)
};

constexpr int kMaxTones = 32;
constexpr int kMaxManeuvers = 16;

template <typename S> struct BaseMotionConfig {
  /// Initial attitude R = Rz(yaw) Ry(pitch) Rx(roll) [rad] and position [m].
  S yaw = S(0), pitch = S(0), roll = S(0);
  Vec3<S> position = Vec3<S>::Zero();
  VibrationConfig<S> vibration{};
  GustConfig<S> gust{};
  std::array<Maneuver<S>, kMaxManeuvers> maneuvers{};

  /// Puts m into the first free slot; false when all kMaxManeuvers are taken.
  bool add(const Maneuver<S>& m) {
    for (auto& slot : maneuvers)
      if (slot.kind == ManeuverKind::none) {
        slot = m;
        return true;
      }
    return false;
  }
};

/// A signal and its first two time derivatives (double).
struct Signal {
  double x = 0, xd = 0, xdd = 0;
  Signal& operator+=(const Signal& o) {
    x += o.x;
    xd += o.xd;
    xdd += o.xdd;
    return *this;
  }
};

/// Window envelope e(t) = s((t - a)/r) - s((t - (a + d - r))/r), s the quintic smootherstep,
/// with its derivatives and its first two integrals from -infinity.
struct Envelope {
  double e = 0, ed = 0, edd = 0;  ///< value, d/dt, d2/dt2
  double i1 = 0, i2 = 0;          ///< integral, double integral
};

namespace motion_detail {
struct Step {
  double s, sd, sdd, i1, i2;
};
// Smootherstep 10x^3 - 15x^4 + 6x^5 at x = (t - a)/r, derivatives in t, integrals in t.
inline Step smootherstep(double t, double a, double r) {
  const double x = (t - a) / r;
  if (x <= 0) return {0, 0, 0, 0, 0};
  if (x >= 1) {
    const double y = x - 1;
    return {1, 0, 0, r * (0.5 + y), r * r * (1.0 / 7.0 + 0.5 * y + 0.5 * y * y)};
  }
  const double x2 = x * x, x3 = x2 * x, x4 = x3 * x;
  const double s = x3 * (10 - 15 * x + 6 * x2);
  const double sd = 30 * x2 * (1 - x) * (1 - x) / r;
  const double sdd = 60 * x * (1 - x) * (1 - 2 * x) / (r * r);
  const double i1 = r * x4 * (2.5 - 3 * x + x2);
  const double i2 = r * r * x4 * x * (0.5 - 0.5 * x + x2 / 7.0);
  return {s, sd, sdd, i1, i2};
}
}  // namespace motion_detail

inline Envelope window(double t, double start, double duration, double ramp) {
  const double d = duration > 0 ? duration : 0;
  double r = ramp < 0.5 * d ? ramp : 0.5 * d;
  if (r < 1e-6) r = 1e-6;
  const auto up = motion_detail::smootherstep(t, start, r);
  const auto dn = motion_detail::smootherstep(t, start + d - r, r);
  return {up.s - dn.s, up.sd - dn.sd, up.sdd - dn.sdd, up.i1 - dn.i1, up.i2 - dn.i2};
}

/// Sum of tones x(t) = sum a_k sin(w_k t + phi_k).
///
/// The plant samples it at RK4's half steps, one after the other (at()): a call one step after
/// the previous one (the same step, to 1e-9 of it) turns every tone's (sin, cos) by the step's
/// rotation, a complex multiply instead of a sin and a cos (the tones were three quarters of
/// the SIL's time); every kReanchor steps, and at any other time, it evaluates them directly,
/// so the turned values stay within about 1e-12 of the direct ones. Everyone else (the
/// autopilot's samples, the log) calls direct(), which leaves that sequence alone: a log must
/// not move the plant's round-off, which the closed loop grows into a different run.
struct ToneSum {
  static constexpr int kReanchor = 64;
  std::array<double, kMaxTones> omega{}, amp{}, phase{};
  int count = 0;

  /// count tones, frequencies uniform in [low_hz, high_hz], phases uniform, with amplitudes
  /// such that the rms of the order-th derivative is rms (order 0: the signal, 1: its rate,
  /// 2: its acceleration), i.e. a_k w_k^order = rms sqrt(2 / count).
  void generate(Rng& rng, int n, double low_hz, double high_hz, double rms, int order) {
    count = 0;
    have_last_ = false;
    if (!(rms > 0) || n <= 0) return;
    count = n < kMaxTones ? n : kMaxTones;
    const double a = rms * std::sqrt(2.0 / double(count));
    for (std::size_t k = 0; k < std::size_t(count); ++k) {
      omega[k] = motion_detail::kTwoPi * rng.uniform(low_hz, high_hz);
      phase[k] = motion_detail::kTwoPi * rng.uniform();
      amp[k] = a / std::pow(omega[k], order);
    }
  }
  /// The sum at t, evaluated directly; no state changes.
  Signal direct(double t) const {
    std::array<double, kMaxTones> sn{}, cs{};
    for (std::size_t k = 0; k < std::size_t(count); ++k) sincos<double>(omega[k] * t + phase[k], sn[k], cs[k]);
    return sum(sn, cs);
  }
  /// The sum at t, the next of a sequence of equal steps (the plant's).
  Signal at(double t) const {
    if (count == 0) return Signal{};
    const double dt = t - last_t_;
    if (have_last_ && dt == 0) return last_;
    const std::size_t n = std::size_t(count);
    if (have_last_ && turned_ < kReanchor && dt > 0 && std::abs(dt - step_) <= 1e-9 * step_) {
      for (std::size_t k = 0; k < n; ++k) {
        const double sn = sn_[k] * dcs_[k] + cs_[k] * dsn_[k];
        cs_[k] = cs_[k] * dcs_[k] - sn_[k] * dsn_[k];
        sn_[k] = sn;
      }
      ++turned_;
    } else {
      if (have_last_ && dt > 0 && !(std::abs(dt - step_) <= 1e-9 * step_)) {
        step_ = dt;  // a new step: its rotation per tone
        for (std::size_t k = 0; k < n; ++k) {
          dsn_[k] = std::sin(omega[k] * dt);
          dcs_[k] = std::cos(omega[k] * dt);
        }
      }
      for (std::size_t k = 0; k < n; ++k) {
        sincos<double>(omega[k] * t + phase[k], sn_[k], cs_[k]);
      }
      turned_ = 0;
    }
    const Signal s = sum(sn_, cs_);
    last_t_ = t;
    have_last_ = true;
    last_ = s;
    return s;
  }

 private:
  // The sum and its derivatives from each tone's sin and cos.
  Signal sum(const std::array<double, kMaxTones>& sn, const std::array<double, kMaxTones>& cs) const {
    Signal s;
    for (std::size_t k = 0; k < std::size_t(count); ++k) {
      s.x += amp[k] * sn[k];
      s.xd += amp[k] * omega[k] * cs[k];
      s.xdd -= amp[k] * omega[k] * omega[k] * sn[k];
    }
    return s;
  }
  mutable std::array<double, kMaxTones> sn_{}, cs_{}, dsn_{}, dcs_{};  // sin, cos of each tone now; of its step
  mutable double last_t_ = 0, step_ = -1;
  mutable int turned_ = 0;
  mutable bool have_last_ = false;
  mutable Signal last_{};
};

/// x(t) e(t) for an onset envelope e with its derivatives (product rule).
inline Signal gated(const Signal& x, double t, double start, double ramp) {
  if (!(start > 0) && !(ramp > 0)) return x;
  const auto e = motion_detail::smootherstep(t, start, ramp > 1e-6 ? ramp : 1e-6);
  return {x.x * e.s, x.xd * e.s + x.x * e.sd, x.xdd * e.s + 2 * x.xd * e.sd + x.x * e.sdd};
}

/// Rotation and body rate of R = Rz(psi) Ry(theta) Rx(phi) from the angles (x: phi, y: theta,
/// z: psi) and their derivatives: omega = Rx^T (Ry^T psid e_z + thetad e_y) + phid e_x and its
/// derivative by the product rule (d/dt Ra^T = -hat(a-dot e_a) Ra^T for a rotation about e_a).
struct Rotation {
  Mat3<double> R = Mat3<double>::Identity();
  Vec3<double> w = Vec3<double>::Zero(), wd = Vec3<double>::Zero();
};

inline Rotation euler_zyx(const Signal& phi, const Signal& theta, const Signal& psi) {
  // (gimbal::sincos: about 1 ulp of the C library's in a third of its time; these were 8 % of the SIL)
  double cx, sx, cy, sy, cz, sz;
  sincos<double>(phi.x, sx, cx);
  sincos<double>(theta.x, sy, cy);
  sincos<double>(psi.x, sz, cz);
  Mat3<double> Rx, Ry, Rz;
  Rx << 1, 0, 0, 0, cx, -sx, 0, sx, cx;
  Ry << cy, 0, sy, 0, 1, 0, -sy, 0, cy;
  Rz << cz, -sz, 0, sz, cz, 0, 0, 0, 1;
  const Vec3<double> ex = Vec3<double>::UnitX(), ey = Vec3<double>::UnitY(), ez = Vec3<double>::UnitZ();
  const Vec3<double> a = Ry.transpose() * (psi.xd * ez);
  const Vec3<double> b = a + theta.xd * ey;
  const Vec3<double> bd = Ry.transpose() * (psi.xdd * ez) - (theta.xd * ey).cross(a) + theta.xdd * ey;
  const Vec3<double> c = Rx.transpose() * b;
  Rotation r;
  r.R = Rz * Ry * Rx;
  r.w = c + phi.xd * ex;
  r.wd = Rx.transpose() * bd - (phi.xd * ex).cross(c) + phi.xdd * ex;
  return r;
}

/// R = R1 R2 with body rates: w = R2^T w1 + w2, wd = R2^T wd1 - w2 x (R2^T w1) + wd2.
inline Rotation compose(const Rotation& r1, const Rotation& r2) {
  const Vec3<double> w1 = r2.R.transpose() * r1.w;
  Rotation r;
  r.R = r1.R * r2.R;
  r.w = w1 + r2.w;
  r.wd = r2.R.transpose() * r1.wd - r2.w.cross(w1) + r2.wd;
  return r;
}

/// Base motion at one instant plus what tests want besides it.
template <typename S> struct BaseMotionSample {
  BaseMotion<S> motion{};
  Vec3<S> velocity_world = Vec3<S>::Zero();      ///< of the origin of {0} [m/s]
  Vec3<S> acceleration_world = Vec3<S>::Zero();  ///< of the origin of {0} [m/s^2] (gravity not included)
};

template <typename S> class BaseMotionGenerator {
 public:
  /// Draws the tone frequencies and phases from seed (one independent stream per channel).
  BaseMotionGenerator(const BaseMotionConfig<S>& config, std::uint64_t seed) : config_(config) {
    const Rng root(seed);
    const auto& v = config.vibration;
    const auto& g = config.gust;
    for (int a = 0; a < 3; ++a) {
      const auto k = std::size_t(a);
      const auto stream = std::uint64_t(a);
      Rng r0 = root.fork(10 + stream), r1 = root.fork(20 + stream), r2 = root.fork(30 + stream),
          r3 = root.fork(40 + stream);
      vib_angle_[k].generate(r0, v.tones, double(v.low_hz), double(v.high_hz), double(v.angular_rms(a)), 1);
      vib_linear_[k].generate(r1, v.tones, double(v.low_hz), double(v.high_hz), double(v.linear_rms(a)), 2);
      gust_angle_[k].generate(r2, g.tones, double(g.low_hz), double(g.high_hz), double(g.angle_rms(a)), 0);
      gust_linear_[k].generate(r3, g.tones, double(g.low_hz), double(g.high_hz), double(g.linear_rms(a)), 2);
    }
  }

  BaseMotion<S> at(double t) const { return sample(t).motion; }
  Vec3<S> acceleration_world(double t) const { return sample(t).acceleration_world; }

  /// Everything at time t [s], computed in double; touches nothing the plant's sequence keeps.
  BaseMotionSample<S> sample(double t) const { return evaluate(t, false); }
  /// The same for the plant's RK4 stages, one after the other: the tones turned from the previous
  /// call's (ToneSum::at). Equal to sample(t) within 1e-12 of the tones' amplitude.
  BaseMotionSample<S> sample_next(double t) const { return evaluate(t, true); }

  const BaseMotionConfig<S>& config() const { return config_; }

 private:
  BaseMotionSample<S> evaluate(double t, bool sequential) const {
    const auto tones = [t, sequential](const ToneSum& x) { return sequential ? x.at(t) : x.direct(t); };
    // Vehicle attitude (roll, pitch, yaw) and world position signals.
    Signal ang[3], pos[3];
    ang[0].x = double(config_.roll);
    ang[1].x = double(config_.pitch);
    ang[2].x = double(config_.yaw);
    for (int a = 0; a < 3; ++a) {
      const auto k = std::size_t(a);
      const double gs = double(config_.gust.start_s), gr = double(config_.gust.ramp_s);
      ang[k] += gated(tones(gust_angle_[k]), t, gs, gr);
      pos[k].x = double(config_.position(a));
      pos[k] += gated(tones(gust_linear_[k]), t, gs, gr);
    }
    for (const auto& m : config_.maneuvers) {
      if (m.kind == ManeuverKind::none) continue;
      const Envelope e = window(t, double(m.start_s), double(m.duration_s), double(m.ramp_s));
      const double A = double(m.amplitude);
      switch (m.kind) {
        case ManeuverKind::yaw_rate_step:
          ang[2] += Signal{A * e.i1, A * e.e, A * e.ed};
          break;
        case ManeuverKind::roll_swing:
        case ManeuverKind::pitch_swing: {
          const double w = motion_detail::kTwoPi * double(m.frequency_hz);
          const double th = w * (t - double(m.start_s));
          double sn, cs;
          sincos<double>(th, sn, cs);
          const Signal s{A * e.e * sn, A * (e.ed * sn + e.e * w * cs),
                         A * (e.edd * sn + 2 * e.ed * w * cs - e.e * w * w * sn)};
          ang[m.kind == ManeuverKind::roll_swing ? 0 : 1] += s;
          break;
        }
        case ManeuverKind::linear_acceleration: {
          const Vec3<double> d = m.direction.template cast<double>().normalized();
          for (int a = 0; a < 3; ++a)
            pos[std::size_t(a)] += Signal{A * d(a) * e.i2, A * d(a) * e.i1, A * d(a) * e.e};
          break;
        }
        case ManeuverKind::none:
          break;
      }
    }
    // Attitude: vehicle Euler product times the body-frame vibration rotation.
    Rotation rot = euler_zyx(ang[0], ang[1], ang[2]);
    const double vs = double(config_.vibration.start_s), vr = double(config_.vibration.ramp_s);
    if (vib_angle_[0].count + vib_angle_[1].count + vib_angle_[2].count > 0)
      rot = compose(rot, euler_zyx(gated(tones(vib_angle_[0]), t, vs, vr), gated(tones(vib_angle_[1]), t, vs, vr),
                                   gated(tones(vib_angle_[2]), t, vs, vr)));
    // Position p = p_w + R r (r: body-frame vibration displacement).
    Vec3<double> p(pos[0].x, pos[1].x, pos[2].x), pd(pos[0].xd, pos[1].xd, pos[2].xd),
        pdd(pos[0].xdd, pos[1].xdd, pos[2].xdd);
    if (vib_linear_[0].count + vib_linear_[1].count + vib_linear_[2].count > 0) {
      const Signal r0 = gated(tones(vib_linear_[0]), t, vs, vr), r1 = gated(tones(vib_linear_[1]), t, vs, vr),
                   r2 = gated(tones(vib_linear_[2]), t, vs, vr);
      const Vec3<double> r(r0.x, r1.x, r2.x), rd(r0.xd, r1.xd, r2.xd), rdd(r0.xdd, r1.xdd, r2.xdd);
      const Vec3<double>& w = rot.w;
      p += rot.R * r;
      pd += rot.R * (rd + w.cross(r));
      pdd += rot.R * (rdd + 2 * w.cross(rd) + rot.wd.cross(r) + w.cross(w.cross(r)));
    }
    // Body twist [omega; R^T p-dot] and its derivative [omega-dot; R^T p-ddot - omega x v].
    const Vec3<double> v = rot.R.transpose() * pd;
    const Vec3<double> vd = rot.R.transpose() * pdd - rot.w.cross(v);
    BaseMotionSample<S> out;
    out.motion.pose.R = rot.R.cast<S>();
    out.motion.pose.p = p.cast<S>();
    out.motion.twist << rot.w.cast<S>(), v.cast<S>();
    out.motion.twist_dot << rot.wd.cast<S>(), vd.cast<S>();
    out.velocity_world = pd.cast<S>();
    out.acceleration_world = pdd.cast<S>();
    return out;
  }

  BaseMotionConfig<S> config_;
  std::array<ToneSum, 3> vib_angle_{}, vib_linear_{}, gust_angle_{}, gust_linear_{};
};

}  // namespace gimbal::sim
