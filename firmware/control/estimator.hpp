// Attitude of the tool from its IMU (complementary filter on SO(3) with gyro-bias
// estimation, accelerometer gating, start-up levelling and gyro calibration), and the base
// (vehicle) motion from the tool estimate, the joint states and eq 102.
#pragma once

#include "accel_bias_filter.hpp"
#include "config.hpp"
#include "geometry.hpp"
#include "core/kinematics.hpp"
#include "core/long_division.hpp"
#include "hal/types.hpp"

namespace gimbal::control {

/// Mahony-type complementary filter on SO(3):
///   R <- R exp((omega_m - b + kP sigma) dt),  b <- b - kI sigma dt,
///   sigma = u_meas x u_pred (u: the "up" direction in {t}, measured from the accelerometer,
///   predicted as R^T e_z), applied only while the accelerometer reads about 1 g and the
///   tool turns slowly (it lies in turns). kP = 2 pi f_c, kI = (2 pi f_b)^2.
/// Yaw about the world vertical is not observable from the accelerometer: it is held by the
/// gyro (bias calibrated at rest) and can be slaved to the autopilot's heading (set_yaw_reference).
/// With EstimatorConfig::accel_bias_sigma > 0 the accelerometer's bias is a state too
/// (AccelBiasFilter): the proportional correction is then that filter's, on the accelerometer
/// less its bias estimate, and the integrator takes ki / kP of it.
template <typename S> class AttitudeEstimator {
 public:
  enum class Phase : std::uint8_t { calibrating = 0, running = 1 };

  [[gnu::cold]] void configure(const EstimatorConfig<S>& config) {
    config_ = config;
    const S two_pi = S(6.283185307179586);
    kp_ = two_pi * config.crossover_hz;
    ki_ = (two_pi * config.bias_crossover_hz) * (two_pi * config.bias_crossover_hz);
    kp_level_ = two_pi * config.levelling_crossover_hz;
    af_ = two_pi * config.accel_filter_hz;
    rate_gate2_ = config.rate_gate * config.rate_gate;
    still_gate2_ = (S(0.1) * config.rate_gate) * (S(0.1) * config.rate_gate);
    bias_filter_.configure(config.accel_bias_sigma, config.accel_bias_walk, config.gravity);
    r_vehicle_ = config.vehicle_accel_density * config.vehicle_accel_density;
    r_aid_ = config.autopilot_accel_density * config.autopilot_accel_density;
    r_level_ = config.levelling_accel_density * config.levelling_accel_density;
    reset();
  }

  /// Forget everything: calibrate and level again from the next samples.
  void reset() {
    phase_ = Phase::calibrating;
    R_.setIdentity();
    bias_.setZero();
    accel_bias_.setZero();
    bias_filter_.reset();
    rate_.setZero();
    restart_calibration();
    have_time_ = false;
    accel_used_ = false;
    aid_accepted_ = false;
    levelling_ = false;
    for (AidBin& b : bins_) b = AidBin{};
    last_bin_ = 0;
    have_aid_from_ = false;
    have_record_ = false;
    have_comp_ = false;
    pending_.valid = false;
  }

  /// One IMU sample. accel_compensation: a known non-gravitational acceleration of the tool in {t},
  /// subtracted from the accelerometer (aided: the lever arm's, so that the recorded specific force
  /// is the vehicle origin's; else zero). tool_in_base: the tool's orientation on the vehicle from
  /// the joints, R_0t(q) (forward kinematics), at the sample; only the calibration uses it: the
  /// vehicle is at rest then, but the unpowered camera may still be settling on its joints, and
  /// that motion (read by the encoders) is not gyro bias. Identity: the camera is taken as still.
  void update(const hal::ImuSample<S>& sample, const Vec3<S>& accel_compensation = Vec3<S>::Zero(),
              const Mat3<S>& tool_in_base = Mat3<S>::Identity()) {
    if (!sample.valid || !finite3<S>(sample.gyro) || !finite3<S>(sample.accel)) return;
    S dt = S(0);
    if (have_time_) {
      if (sample.timestamp_ns <= last_ns_) return;  // stale or repeated sample
      dt = hal::seconds<S>(sample.timestamp_ns - last_ns_);
    } else {
      have_time_ = true;
    }
    const hal::TimeNs prev_ns = last_ns_;
    last_ns_ = sample.timestamp_ns;
    if (phase_ == Phase::calibrating) {
      calibrate(sample, tool_in_base);
      return;
    }
    const Vec3<S> w = sample.gyro - bias_;
    const Vec3<S> w_prev = rate_;
    rate_ = w;
    if (!(dt > S(0)) || dt > config_.max_dt) {
      // A gap (IMU outage): do not integrate across it; re-level from this sample (the smallest
      // rotation that makes the estimate's up the measured one: tilt restored, heading kept).
      const Vec3<S> a = sample.accel - accel_compensation - accel_bias_;
      const bool relevel = a.norm() > S(0.5) * config_.gravity;
      if (relevel) {
        const Vec3<S> u_pred = R_.row(2).transpose();
        R_ = R_ * rotation_between<S>(Vec3<S>(a / a.norm()), u_pred);
        orthonormalize<S>(R_);
      }
      accel_f_ = mul<S>(R_, a);
      if (relevel && bias_filter_.started()) {  // one raw sample: vibration and all
        const S v = config_.accel_gate * config_.gravity;
        bias_filter_.level(R_, accel_f_.z() - config_.gravity, v * v);
      }
      accel_rate_.setZero();
      accel_norm_fast_ = accel_f_.norm();
      have_record_ = false;  // nothing recorded across the gap
      return;
    }
    // Propagate with the gyro (trapezoid over the sample interval: second order, no half-sample
    // lag), then correct with the accelerometer sample of the same instant.
    R_ = mul<S>(R_, so3::exp<S>(Vec3<S>((w + w_prev) * (S(0.5) * dt))));
    // The compensated specific force in the world frame: recorded for aid(), and filtered.
    const Vec3<S> f_raw = mul<S>(R_, Vec3<S>(sample.accel - accel_compensation - accel_bias_));
    const S w2 = w.squaredNorm();  // compared with the gates squared: no square root per sample
    if (have_record_) record(prev_ns, f_prev_, last_ns_, f_raw, !(w2 < rate_gate2_));
    f_prev_ = f_raw;
    have_record_ = true;
    // Second-order low-pass (critically damped, semi-implicit) of the compensated specific force,
    // in the world frame so that turning the camera adds no lag: rotor vibration must not
    // reach the tilt correction.
    const S h = dt < S(0.5) / af_ ? dt : S(0.5) / af_;
    accel_rate_ += h * (af_ * af_ * (f_raw - accel_f_) - S(2) * af_ * accel_rate_);
    accel_f_ += h * accel_rate_;
    flush_tiny<S, 3>(accel_rate_);
    flush_tiny<S, 3>(accel_f_);
    const Vec3<S> f = mul_transpose<S>(R_, accel_f_);
    const S n = f.norm();
    // The gate also watches a faster (first-order, 2x the cut-off) magnitude, so that it closes
    // before the slower direction filter has swung toward a turn's specific force.
    const S k_fast = S(2) * af_ * dt / (S(1) + S(2) * af_ * dt);
    accel_norm_fast_ += k_fast * (f_raw.norm() - accel_norm_fast_);
    const S gate = config_.accel_gate * config_.gravity;
    // Levelling ends at its time, or at a sign that the vehicle moves while the camera holds
    // still: the accelerometer's magnitude out of the gate (still for a quarter second), or its
    // ripple, the force about its 20 ms mean in {t} (rotor vibration, any direction), above half
    // the gate (still for half a second: the camera's own turn rings on a long lever arm). While
    // the camera itself turns (the recenter, the probe) its lever arm's acceleration only closes
    // the gate for those samples, and the ripple restarts.
    if (levelling_) {
      ripple_mean_ += dt / (dt + S(0.02)) * (sample.accel - ripple_mean_);
      ripple_sq_ += dt / (dt + S(0.05)) * ((sample.accel - ripple_mean_).squaredNorm() - ripple_sq_);
      // The camera turns (or is commanded to: its first milliseconds' acceleration rings before
      // the gyro shows the turn): its own ripple, not the vehicle's.
      if (!(w2 < still_gate2_) || commanded_turn_) {
        still_since_ns_ = sample.timestamp_ns;
        ripple_mean_ = sample.accel;
        ripple_sq_ = S(0);
      }
      const hal::TimeNs still = sample.timestamp_ns - still_since_ns_;
      const bool moving = !(std::abs(n - config_.gravity) < gate) || !(std::abs(accel_norm_fast_ - config_.gravity) < gate);
      const bool vibrating = !(ripple_sq_ < S(0.25) * gate * gate);
      if ((moving && still >= kStillNs) || (vibrating && still >= kRingNs) ||
          !(hal::seconds<S>(sample.timestamp_ns - levelling_start_ns_) < config_.levelling_s)) {
        levelling_ = false;
      }
    }
    // Aided, the autopilot's acceleration corrects the tilt instead (aid()); the gyro holds it in
    // between. Levelling (at rest) uses the accelerometer whether aided or not.
    accel_used_ = (!aided_ || levelling_) && std::abs(n - config_.gravity) < gate &&
                  std::abs(accel_norm_fast_ - config_.gravity) < gate && w2 < rate_gate2_;
    // With the accelerometer-bias filter (EstimatorConfig::accel_bias_sigma > 0), it takes the
    // tilt correction over from the calibration's end: while levelling, and unaided after it
    // (aided, aid() feeds it), at the same crossovers while the camera keeps its pose.
    const bool filtered = bias_filter_.started() && (levelling_ || !aided_);
    if (bias_filter_.started() && !filtered) bias_filter_.advance(dt);  // time passes for aid()
    // The bias filter's stillness: the rate low-passed as the force is (vibration is not a turn).
    if (bias_filter_.started()) {
      rate_f_ += (af_ * dt / (S(1) + af_ * dt)) * (w - rate_f_);
      if (!(rate_f_.squaredNorm() < still_gate2_)) moved_ns_ = sample.timestamp_ns;
    }
    if (accel_used_ && filtered) {
      // Only with the camera still, and the low-passed force settled since it moved: a turn's
      // lever-arm acceleration, which the magnitude gate does not see across gravity, is not
      // the bias the turn reveals.
      if (sample.timestamp_ns - moved_ns_ >= kSettleNs) bias_filter_.add(accel_f_, dt);
    } else if (accel_used_) {
      const Vec3<S> u_meas = f / n;
      const Vec3<S> u_pred = R_.row(2).transpose();
      const Vec3<S> sigma = u_meas.cross(u_pred);
      if (!levelling_) bias_ -= ki_ * sigma * dt;  // the calibrated bias stands while levelling
      R_ = mul<S>(R_, so3::exp<S>(Vec3<S>((levelling_ ? kp_level_ : kp_) * sigma * dt)));
    }
    if (filtered) {
      bias_filter_.advance(dt);
      if (bias_filter_.due()) {
        const S r = levelling_ ? r_level_ : r_vehicle_, k = levelling_ ? kp_level_ : kp_;
        apply_bias_filter(bias_filter_.update_interval(R_, r, k * k * r));
      }
    }
    orthonormalize<S>(R_);
  }

  /// Turns the estimate about the world vertical by fraction k (1: at once) of the heading
  /// difference to R_ref_tool (the tool's orientation implied by the autopilot's attitude and
  /// the joints), leaving tilt untouched: the estimator's world frame becomes the autopilot's.
  /// The difference is the turn about the vertical nearest E = R_ref R^T (world frame): exact
  /// for a pure heading error, and blind to a tilt error to first order, whichever way the
  /// camera points (the headings of one tool axis took a tilt error about that axis's horizontal
  /// direction for heading, times the tangent of its elevation: a camera pitched 60 deg down
  /// read 0.1 deg of tilt as 0.17 deg of heading).
  void align_heading(const Mat3<S>& R_ref_tool, S k) {
    const Mat3<S> E = mul_by_transpose<S>(R_ref_tool, R_);
    const S d = std::atan2(E(1, 0) - E(0, 1), E(0, 0) + E(1, 1));
    const Mat3<S> Rz = so3::exp<S>(Vec3<S>(S(0), S(0), k * d));
    R_ = mul<S>(Rz, R_);
    accel_f_ = Rz * accel_f_;  // the filter state is in the world frame
  }

  /// Whether the loop commands the camera to turn (its reference moves): the levelling's end test
  /// then takes the accelerometer's ripple and magnitude for the camera's own, as it does once the
  /// gyro shows the turn.
  void set_commanded_turn(bool on) { commanded_turn_ = on; }

  /// Aiding by the autopilot's acceleration (docs/tuning.md, "Estimator"). While on, the per-sample
  /// accelerometer correction is off and aid() corrects the tilt instead, once per autopilot message.
  void set_aided(bool on) {
    aided_ = on;
    if (!on) {  // the compensation record restarts with the next aided tick
      have_comp_ = false;
      pending_.valid = false;
    }
  }

  /// Aided: the known non-gravitational acceleration of the tool (world frame; the lever arm's)
  /// at time t, recorded beside the specific force (trapezoid between successive calls) and
  /// subtracted from it over aid()'s window. t may lag the samples (a differentiator's delay
  /// given back): an aid() whose window this record does not yet reach waits for it (one).
  void record_compensation(hal::TimeNs t, const Vec3<S>& c_world) {
    if (!finite3<S>(c_world)) return;
    if (have_comp_ && !(t > comp_t_)) return;
    if (have_comp_ && t - comp_t_ <= kCompGapNs) record_into(comp_t_, comp_prev_, t, c_world, false, true);
    comp_t_ = t;
    comp_prev_ = c_world;
    have_comp_ = true;
    if (pending_.valid && comp_t_ >= pending_.to_ns) {
      pending_.valid = false;
      (void)apply_aid(pending_.from_ns, pending_.to_ns, pending_.expected);
    }
  }
  bool aided() const { return aided_; }

  /// One autopilot acceleration message: the mean specific force over [from_ns, to_ns] (the
  /// autopilot's averaging window, in this clock) as the autopilot measured it, in the world
  /// frame (its acceleration plus g up). It is compared with the specific force recorded from
  /// this IMU (less the compensation given to update()) averaged over the same window, so the autopilot's
  /// latency and averaging do not enter the correction (delay-matched aiding). The correction
  /// gains are the filter's (kP, kI), applied for the window's length. Returns false, changing
  /// nothing, when the window is not covered by recorded samples, the tool turned faster than
  /// rate_gate within it, or the magnitudes disagree by more than accel_gate.
  bool aid(hal::TimeNs from_ns, hal::TimeNs to_ns, const Vec3<S>& expected_world) {
    aid_accepted_ = false;
    if (phase_ != Phase::running || !(to_ns > from_ns) || !finite3<S>(expected_world)) return false;
    aid_from_ns_ = have_aid_from_ && aid_from_ns_ < from_ns && pending_.valid ? aid_from_ns_ : from_ns;
    have_aid_from_ = true;
    if (have_comp_ && comp_t_ < to_ns) {  // the compensation record has not reached the window's end
      pending_ = Pending{from_ns, to_ns, expected_world, true};
      return false;
    }
    return apply_aid(from_ns, to_ns, expected_world);
  }
  /// The last aid() call was used.
  bool aid_accepted() const { return aid_accepted_; }

 private:
  // The calibration's end: the estimate is levelled by the biased accelerometer, so the filter
  // starts knowing c = -R b.
  [[gnu::cold]] void start_bias_filter() {
    if (!bias_filter_.enabled()) return;
    // The calibration's mean force: at rest, its noise over the calibration's length.
    const S T = config_.calibration_s > S(0.1) ? config_.calibration_s : S(0.1);
    bias_filter_.level(R_, accel_f_.z() - config_.gravity, r_level_ / T);
  }
  // The filter's update fed back: the tilt into R (and the gyro-bias integrator, as the
  // complementary filter's proportional correction feeds it: ki / kp of it), the bias into the
  // accelerometer's estimate, and both into the low-passed specific force.
  [[gnu::cold]] void apply_bias_filter(const typename AccelBiasFilter<S>::Correction& c) {
    const Mat3<S> C = so3::exp<S>(c.tilt);
    R_ = C * R_;
    orthonormalize<S>(R_);
    if (!levelling_) bias_ -= (ki_ / kp_) * (R_.transpose() * c.tilt);  // the calibrated bias stands while levelling
    accel_bias_ += c.bias;
    const Vec3<S> db = R_ * c.bias;
    accel_f_ = C * accel_f_ - db;
    correct_record(C, db);
    f_prev_ = C * f_prev_ - db;
  }
  // The aid's record is in the estimate's world frame, of the force less the bias estimate: a
  // correction of either applies to the bins a later aid() can still read. Its windows follow
  // one another, so those are the bins from the last aid()'s start on. Unaided, none: the first
  // aid after the autopilot's return reads bins at most one bias-filter update old (0.1 s:
  // corrections of microradians), and the correction's tick stays short.
  void correct_record(const Mat3<S>& C, const Vec3<S>& db) {
    comp_prev_ = C * comp_prev_;
    if (!aided_) return;
    std::int64_t first = last_bin_ - (kAidBins - 1);
    if (have_aid_from_) {
      const std::int64_t k = bin_of(aid_from_ns_);
      first = k > first ? k : first;
    }
    for (std::int64_t k = first; k <= last_bin_; ++k) {
      AidBin& b = bins_[slot_of(k)];
      if (b.index != k) continue;
      b.integral = C * b.integral - (S(1e-9) * hal::nanoseconds<S>(b.covered_ns)) * db;
      b.comp = C * b.comp;
    }
  }

  [[gnu::cold]] bool apply_aid(hal::TimeNs from_ns, hal::TimeNs to_ns, const Vec3<S>& expected_world) {
    aid_accepted_ = false;
    if (phase_ != Phase::running || levelling_) return false;  // levelling: the accelerometer at rest is better
    const std::int64_t bin = config_.aid_bin_ns;
    const std::int64_t first = bin_of(from_ns), last = bin_of(to_ns - 1);
    if (last - first + 1 > kAidBins || last_bin_ - first >= kAidBins) return false;
    // The integral of the recorded specific force over the window (edge bins by their overlap).
    Vec3<S> integral = Vec3<S>::Zero(), comp = Vec3<S>::Zero();
    S covered = S(0), comp_covered = S(0);
    for (std::int64_t k = first; k <= last; ++k) {
      const AidBin& b = bins_[slot_of(k)];
      if (b.index != k) continue;
      if (b.turning) return false;
      const std::int64_t lo = k * bin > from_ns ? k * bin : from_ns, hi = (k + 1) * bin < to_ns ? (k + 1) * bin : to_ns;
      const S share = hal::nanoseconds<S>(hi - lo) / hal::nanoseconds<S>(bin);
      integral += share * b.integral;
      covered += share * hal::nanoseconds<S>(b.covered_ns);
      comp += share * b.comp;
      comp_covered += share * hal::nanoseconds<S>(b.comp_ns);
    }
    const S window = hal::nanoseconds<S>(to_ns - from_ns);
    if (covered < S(0.6) * window) return false;
    Vec3<S> f = integral / (covered * S(1e-9));
    if (have_comp_) {
      if (comp_covered < S(0.6) * window) return false;
      f -= comp / (comp_covered * S(1e-9));
    }
    const S nf = f.norm(), ne = expected_world.norm();
    if (!(std::abs(nf - ne) < config_.accel_gate * config_.gravity) || !(ne > S(0.5) * config_.gravity)) return false;
    // R = Exp(delta) R_true makes the measured world vector Exp(delta) times the expected one;
    // sigma = u_meas x u_exp = -delta (its part across u), so R <- Exp(kP sigma T) R shrinks it.
    const S T = hal::seconds<S>(to_ns - from_ns);
    if (bias_filter_.started()) {  // the bias filter corrects the tilt, with the camera still
      if (to_ns - moved_ns_ < kSettleNs) return false;
      const typename AccelBiasFilter<S>::Correction c =
          bias_filter_.update_residual(Vec3<S>(f - expected_world), R_, r_aid_ / T, kp_ * kp_ * r_aid_);
      apply_bias_filter(c);
      aid_accepted_ = true;
      return true;
    }
    const Vec3<S> sigma = Vec3<S>(f / nf).cross(Vec3<S>(expected_world / ne));
    bias_ -= ki_ * T * (R_.transpose() * sigma);
    const Mat3<S> C = so3::exp<S>(Vec3<S>(kp_ * T * sigma));
    R_ = C * R_;
    orthonormalize<S>(R_);
    accel_f_ = C * accel_f_;
    correct_record(C, Vec3<S>::Zero());
    aid_accepted_ = true;
    return true;
  }

 public:

  Phase phase() const { return phase_; }
  bool ready() const { return phase_ == Phase::running; }
  /// In the levelling after the calibration (EstimatorConfig::levelling_s).
  bool levelling() const { return levelling_; }
  /// What the levelling has left at most (it ends early when the vehicle moves) [s]; 0 when over.
  S levelling_left() const {
    if (!levelling_) return S(0);
    const S left = config_.levelling_s - hal::seconds<S>(last_ns_ - levelling_start_ns_);
    return left > S(0) ? left : S(0);
  }
  /// Tool orientation in the world, R_t (eq 100).
  const Mat3<S>& orientation() const { return R_; }
  /// Bias-corrected body rate of the tool, omega_{b_t} in {t} [rad/s].
  const Vec3<S>& rate() const { return rate_; }
  const Vec3<S>& bias() const { return bias_; }
  /// The accelerometer's bias estimate, in {t} [m/s^2] (zero without EstimatorConfig::accel_bias_sigma).
  const Vec3<S>& accel_bias() const { return accel_bias_; }
  bool accel_used() const { return accel_used_; }
  /// The accelerometer bias's least-known direction in {t} when its standard deviation is still
  /// above `fraction` of the prior's (no pose so far has shown it); false otherwise or without
  /// the bias filter.
  [[gnu::cold]] bool bias_unobserved(Vec3<S>& v, S fraction) const {
    if (!bias_filter_.started()) return false;
    return bias_filter_.least_known(v) > fraction * fraction * bias_filter_.prior_variance();
  }
  /// Calibration was restarted because the gyro moved (not at rest) this many times.
  std::uint32_t calibration_restarts() const { return restarts_; }

 private:
  static constexpr int kAidBins = 128;  ///< history of the world-frame specific force for aid()
  static_assert((kAidBins & (kAidBins - 1)) == 0, "slot_of masks: a power of two");
  static constexpr hal::TimeNs kCompGapNs = 50'000'000;  ///< longer between compensations: not joined
  struct AidBin {
    Vec3<S> integral = Vec3<S>::Zero();  ///< integral of the specific force over the covered time [m/s]
    Vec3<S> comp = Vec3<S>::Zero();      ///< integral of the compensation (record_compensation) [m/s]
    std::int64_t index = -1;             ///< bin number (time / aid_bin_ns) this slot holds
    std::int32_t covered_ns = 0;         ///< time within the bin with a record (a bin is milliseconds)
    std::int32_t comp_ns = 0;            ///< time within the bin with a compensation
    bool turning = false;
  };
  struct Pending {
    hal::TimeNs from_ns = 0, to_ns = 0;
    Vec3<S> expected = Vec3<S>::Zero();
    bool valid = false;
  };
  // floor(a / aid_bin_ns) by 32-bit divisions (core/long_division.hpp: no libgcc 64-bit division on the MCU).
  std::int64_t bin_of(std::int64_t a) const { return floor_divide(a, static_cast<std::uint32_t>(config_.aid_bin_ns)); }
  // The ring slot of bin k (k < 0 too: times before the clock's epoch, a lagged compensation).
  // k mod kAidBins in [0, kAidBins) by a mask (two's complement), no 64-bit division on the MCU.
  static std::size_t slot_of(std::int64_t k) { return std::size_t(k & std::int64_t(kAidBins - 1)); }

  // The specific force between two samples, linearly interpolated, integrated (trapezoid) into
  // the bins the interval spans, split at the bin edges.
  void record(hal::TimeNs t0, const Vec3<S>& f0, hal::TimeNs t1, const Vec3<S>& f1, bool turning) {
    record_into(t0, f0, t1, f1, turning, false);
  }
  // ... into the specific-force integral, or (compensation) into the compensation's.
  void record_into(hal::TimeNs t0, const Vec3<S>& f0, hal::TimeNs t1, const Vec3<S>& f1, bool turning, bool compensation) {
    if (!(t1 > t0)) return;
    const std::int64_t bin = config_.aid_bin_ns;
    const S inv = S(1) / hal::nanoseconds<S>(t1 - t0);
    hal::TimeNs a = t0;
    Vec3<S> fa = f0;
    while (a < t1) {
      const std::int64_t k = bin_of(a);
      const hal::TimeNs b = (k + 1) * bin < t1 ? (k + 1) * bin : t1;
      const Vec3<S> fb = b == t1 ? f1 : Vec3<S>(f0 + (f1 - f0) * (hal::nanoseconds<S>(b - t0) * inv));
      AidBin& slot = bins_[slot_of(k)];
      if (slot.index != k) {
        slot = AidBin{};
        slot.index = k;
      }
      const Vec3<S> area = (fa + fb) * (S(0.5e-9) * hal::nanoseconds<S>(b - a));
      if (compensation) {
        slot.comp += area;
        slot.comp_ns += std::int32_t(b - a);
      } else {
        slot.integral += area;
        slot.covered_ns += std::int32_t(b - a);
        slot.turning = slot.turning || turning;
        last_bin_ = k;
      }
      a = b;
      fa = fb;
    }
  }

  void restart_calibration() {
    gyro_sum_.setZero();
    accel_sum_.setZero();
    gyro_min_.setConstant(S(1e30));
    gyro_max_.setConstant(S(-1e30));
    joint_turn_.setZero();
    count_ = 0;
  }

  [[gnu::cold]] void calibrate(const hal::ImuSample<S>& s, const Mat3<S>& tool_in_base) {
    if (count_ == 0) calibration_start_ns_ = s.timestamp_ns;
    gyro_min_ = gyro_min_.cwiseMin(s.gyro);
    gyro_max_ = gyro_max_.cwiseMax(s.gyro);
    if ((gyro_max_ - gyro_min_).maxCoeff() > S(2) * config_.rest_rate) {  // moved: start over after this sample
      ++restarts_;
      restart_calibration();
      return;
    }
    // On the still vehicle, gyro - bias is the joints' rotation, and gravity is fixed in {0}:
    // the joints' turn since the previous sample is summed in {t} (a body-frame increment) and
    // the accelerometer in {t} as it was at the first sample. A pose equal to that one (the
    // joints did not move) is used as it is, so a still camera calibrates exactly as without
    // the joints, with no round-off of R^T R.
    if (count_ == 0) {
      calibration_first_R_ = calibration_prev_R_ = tool_in_base;
    } else if (tool_in_base != calibration_prev_R_) {
      joint_turn_ += so3::log<S>(Mat3<S>(calibration_prev_R_.transpose() * tool_in_base));
      calibration_prev_R_ = tool_in_base;
    }
    const bool moved = tool_in_base != calibration_first_R_;
    gyro_sum_ += s.gyro;
    accel_sum_ += moved ? Vec3<S>(calibration_first_R_.transpose() * (tool_in_base * s.accel)) : s.accel;
    ++count_;
    const S elapsed = hal::seconds<S>(s.timestamp_ns - calibration_start_ns_);
    if (elapsed + S(1e-9) < config_.calibration_s) return;
    const S inv = S(1) / S(count_);
    // Bias: the mean gyro less the joints' mean rate (their turn over the samples' span).
    bias_ = gyro_sum_ * inv;
    if (elapsed > S(0)) bias_ -= joint_turn_ / elapsed;
    Vec3<S> a = accel_sum_ * inv;  // in {t} as at the first sample; now:
    if (moved) a = tool_in_base.transpose() * (calibration_first_R_ * a);
    if (a.norm() > S(0.5) * config_.gravity) {
      // Level: R^T e_z = a / |a| (the accelerometer reads +g up at rest), shortest arc.
      R_ = rotation_between<S>(Vec3<S>(a / a.norm()), Vec3<S>::UnitZ());
    }
    rate_.setZero();
    accel_f_ = R_ * a;  // world frame
    accel_rate_.setZero();
    accel_norm_fast_ = a.norm();
    phase_ = Phase::running;
    levelling_ = config_.levelling_s > S(0);
    start_bias_filter();
    levelling_start_ns_ = s.timestamp_ns;
    ripple_sq_ = S(0);
    ripple_mean_ = s.accel;
    still_since_ns_ = s.timestamp_ns;
    moved_ns_ = s.timestamp_ns - kSettleNs;  // at rest: settled
    rate_f_.setZero();
  }

  EstimatorConfig<S> config_{};
  S kp_ = S(0), ki_ = S(0), kp_level_ = S(0), af_ = S(31.4);
  S rate_gate2_ = S(0), still_gate2_ = S(0);  ///< rate_gate and a tenth of it, squared
  Vec3<S> accel_f_ = Vec3<S>::Zero(), accel_rate_ = Vec3<S>::Zero();
  S accel_norm_fast_ = S(0);
  Phase phase_ = Phase::calibrating;
  Mat3<S> R_ = Mat3<S>::Identity();
  Vec3<S> bias_ = Vec3<S>::Zero(), rate_ = Vec3<S>::Zero();
  Vec3<S> accel_bias_ = Vec3<S>::Zero();
  S r_vehicle_ = S(0), r_aid_ = S(0), r_level_ = S(0);
  AccelBiasFilter<S> bias_filter_{};
  Vec3<S> gyro_sum_ = Vec3<S>::Zero(), accel_sum_ = Vec3<S>::Zero();
  Vec3<S> gyro_min_ = Vec3<S>::Zero(), gyro_max_ = Vec3<S>::Zero();
  Mat3<S> calibration_first_R_ = Mat3<S>::Identity(), calibration_prev_R_ = Mat3<S>::Identity();
  Vec3<S> joint_turn_ = Vec3<S>::Zero();  ///< the joints' rotation over the calibration, in {t} [rad]
  std::uint32_t count_ = 0, restarts_ = 0;
  hal::TimeNs last_ns_ = 0, calibration_start_ns_ = 0, levelling_start_ns_ = 0;
  bool levelling_ = false;
  static constexpr hal::TimeNs kStillNs = 250'000'000;  ///< levelling: the camera still this long before motion is judged
  static constexpr hal::TimeNs kRingNs = 500'000'000;   ///< ... and before vibration is (its own turn rings)
  hal::TimeNs still_since_ns_ = 0;
  static constexpr hal::TimeNs kSettleNs = 250'000'000;  ///< the bias filter: still this long before a sample counts
  hal::TimeNs moved_ns_ = 0;
  Vec3<S> rate_f_ = Vec3<S>::Zero();
  S ripple_sq_ = S(0);  ///< mean square of a about its 20 ms mean while levelling [m^2/s^4]
  Vec3<S> ripple_mean_ = Vec3<S>::Zero();  ///< that mean, in {t} [m/s^2]
  bool have_time_ = false;
  bool accel_used_ = false;
  bool aided_ = false, aid_accepted_ = false, commanded_turn_ = false;
  AidBin bins_[kAidBins] = {};
  std::int64_t last_bin_ = 0;
  hal::TimeNs aid_from_ns_ = 0;  ///< the last aid()'s window start (with a pending one: the earlier)
  bool have_aid_from_ = false;
  Vec3<S> f_prev_ = Vec3<S>::Zero();
  bool have_record_ = false;
  Vec3<S> comp_prev_ = Vec3<S>::Zero();
  hal::TimeNs comp_t_ = 0;
  bool have_comp_ = false;
  Pending pending_{};
};

/// The lever arm's acceleration: the tool origin's acceleration relative to the base origin, in
/// the world, d^2/dt^2 (R_0 p_{0t}(q)), the joints' motion included. From the tool's body twist
/// with the base origin held still, V_t = Ad_{g_0t}^-1 V_0 + J qd (eq 7, V_0 = (w_0, 0)), and its
/// derivative V_t-dot = Ad^-1 V_0-dot + ad_{Ad^-1 V_0} J qd + J qdd + J-dot qd, as
/// R_0 R_0t (v_t-dot + w_t x v_t). J: the body Jacobian (6 x N, eq 8); w_0, w_0_dot: the base's
/// body rate and its derivative in {0}. A camera held still by a yaw joint that turns against
/// the vehicle's yaw has none: the vehicle-fixed w_0 x (w_0 x r) of a rigid arm is cancelled by
/// the joint's motion.
template <typename S, int N>
inline Vec3<S> lever_arm_acceleration(const Mat3<S>& R0, const SE3<S>& g0t, const Mat6N<S, N>& J, const VecN<S, N>& qd,
                                      const VecN<S, N>& qdd, const Vec3<S>& w0, const Vec3<S>& w0_dot) {
  using detail::Cols;
  using detail::Xyz;
  const Cols<S> R = detail::cols<S>(g0t.R);
  const Xyz<S> p = detail::xyz<S>(g0t.p), w0x = detail::xyz<S>(w0), w0dx = detail::xyz<S>(w0_dot);
  // The base's twist and its derivative seen in {t} (the base origin still).
  const Xyz<S> wb = mul_transpose(R, w0x);
  const Xyz<S> vb = mul_transpose(R, cross(w0x, p)), vbd = mul_transpose(R, cross(w0dx, p));
  // J qd, J qdd and J-dot qd = sum_i -ad_{V_>i} J_i qd_i (kinematics.hpp, body_jacobian_derivative).
  // Only the linear rows are needed: (J qd)_v, (J qdd)_v and (J-dot qd)_v.
  Xyz<S> wr{S(0), S(0), S(0)}, vr = wr, br = wr, dv = wr;
#pragma GCC unroll 8
  for (int i = N - 1; i >= 0; --i) {
    const Xyz<S> ji{J(0, i), J(1, i), J(2, i)}, li{J(3, i), J(4, i), J(5, i)};
    dv = dv + qd(i) * (cross(ji, vr) + cross(li, wr));  // the linear rows of -ad_{(wr, vr)} (ji, li) qd_i
    wr = wr + qd(i) * ji;
    vr = vr + qd(i) * li;
    br = br + qdd(i) * li;
  }
  const Xyz<S> w = wb + wr, v = vb + vr;
  // the linear rows of ad_{(wb, vb)} (wr, vr): vb x wr + wb x vr
  const Xyz<S> v_dot = vbd + cross(vb, wr) + cross(wb, vr) + br + dv;
  const Xyz<S> a = detail::cols<S>(R0) * (R * (v_dot + cross(w, v)));
  return Vec3<S>(a.x, a.y, a.z);
}

/// The base (vehicle) motion the dynamics need, from the tool estimate and the joints:
///   R_0 = R_t R_{0t}(q)^T (eq 100),
///   omega_0 = R_{0t} (omega_t - J_omega qd) (eq 102 solved for the base rate),
///   omega_0-dot and qdd by second-order filtered differentiators (the same filter),
///   a_0 (world) = R_t f + g - lever_arm_acceleration low-passed (aided too: the autopilot's
///   acceleration is late and a mean over its period, which aliases the rotors' vibration),
/// or the autopilot's attitude and rate where it supplies them.
template <typename S, int N> class BaseEstimator {
 public:
  [[gnu::cold]] void configure(const EstimatorConfig<S>& c, S rate_hz) {
    const S two_pi = S(6.283185307179586);
    wf_ = two_pi * c.base_angular_accel_filter_hz;
    // Through int32 (the delay is milliseconds): float to int64 would pull in double routines on a
    // single-precision FPU.
    const S pf = two_pi * c.base_rate_filter_hz;
    kpf_ = pf > S(0) ? pf / (rate_hz + pf) : S(1);  // backward Euler, pf dt / (1 + pf dt)
    const S lag = differentiator_lag<S>(c);  // [s], at most 0.1 in a validated configuration; clamped at 1
    lag_ns_ = hal::TimeNs(std::int32_t((lag < S(1) ? lag : S(1)) * S(1e9) + S(0.5)));
    af_ = two_pi * c.base_accel_filter_hz;
    dt_ = S(1) / rate_hz;
    wf2_ = wf_ * wf_;
    wd2_ = S(2) * kZeta * wf_;
    ka_ = af_ * dt_ / (S(1) + af_ * dt_);
    gravity_ = c.gravity;
    reset();
  }
  void reset() {
    initialised_ = false;
    w_f_.setZero();
    w_dot_.setZero();
    accel_.setZero();
    lever_.setZero();
    qd_f_.setZero();
    qdd_.setZero();
    motion_ = BaseMotion<S>{};
  }

  /// tool: g_{0,t}(q) and its body Jacobian J (6 x N), qd, the tool estimate, the raw
  /// accelerometer reading.
  void update(const SE3<S>& g0t, const Mat6N<S, N>& J, const VecN<S, N>& qd, const Mat3<S>& R_t,
              const Vec3<S>& w_t, const Vec3<S>& specific_force, const hal::VehicleState<S>* vehicle) {
    Mat3<S> R0 = mul_by_transpose<S>(R_t, g0t.R);
    Vec3<S> w0 = mul<S>(g0t.R, Vec3<S>(w_t - J.template topRows<3>() * qd));
    if (vehicle != nullptr && vehicle->has_rate) w0 = vehicle->rate;
    if (!initialised_) {
      w_f_ = w0;
      w_in_ = w0;
      w_dot_.setZero();
      qd_f_ = qd;
      qd_in_ = qd;
      qdd_.setZero();
      initialised_ = true;
    }
    // The inputs' low-pass (base_rate_filter_hz; kpf_ = 1 without one).
    w_in_ += kpf_ * (w0 - w_in_);
    qd_in_ += kpf_ * (qd - qd_in_);
    flush_tiny<S, 3>(w_in_);
    flush_tiny<S, N>(qd_in_);
    // State-variable filter: x1' = x2, x2' = wf^2 (u - x1) - 2 zeta wf x2 (semi-implicit Euler).
    w_dot_ += dt_ * (wf2_ * (w_in_ - w_f_) - wd2_ * w_dot_);
    w_f_ += dt_ * w_dot_;
    // The same filter on the joint rates: qdd lags as omega_0-dot does.
    qdd_ += dt_ * (wf2_ * (qd_in_ - qd_f_) - wd2_ * qdd_);
    qd_f_ += dt_ * qdd_;
    flush_tiny<S, 3>(w_dot_);
    flush_tiny<S, 3>(w_f_);
    flush_tiny<S, N>(qdd_);
    flush_tiny<S, N>(qd_f_);
    // Every input from the filter, so that the whole lever term lags by lag_ns(), which the
    // aided record gives back (AttitudeEstimator::record_compensation).
    lever_ = lever_arm_acceleration<S, N>(R0, g0t, J, qd_f_, qdd_, w_f_, w_dot_);
    const Vec3<S> g(S(0), S(0), -gravity_);
    accel_ += ka_ * (Vec3<S>(mul<S>(R_t, specific_force) + g - lever_) - accel_);
    flush_tiny<S, 3>(accel_);
    motion_.pose.R = R0;
    motion_.pose.p.setZero();
    motion_.twist << w0, Vec3<S>::Zero();
    // v = 0 in {0}: the body-frame v-dot is then the classical acceleration of the origin.
    motion_.twist_dot << w_dot_, mul_transpose<S>(R0, accel_);
  }

  /// The base motion for the dynamics (pose rotation, body twist with v = 0, its derivative).
  const BaseMotion<S>& motion() const { return motion_; }
  const Vec3<S>& angular_acceleration() const { return w_dot_; }
  const Vec3<S>& acceleration_world() const { return accel_; }
  /// The lever arm's acceleration of the last update (lever_arm_acceleration), world frame.
  const Vec3<S>& lever_acceleration() const { return lever_; }
  /// The differentiators' delay at low frequencies, 2 zeta / omega_n: what lever_acceleration()
  /// and omega_0-dot lag the truth by [ns].
  hal::TimeNs lag_ns() const { return lag_ns_; }

 private:
  static constexpr S kZeta = S(kDifferentiatorZeta);  ///< the differentiators' damping
  S wf_ = S(1), af_ = S(0), dt_ = S(0.001), gravity_ = S(9.81), kpf_ = S(1);
  S wf2_ = S(1), wd2_ = S(2), ka_ = S(0);  ///< wf^2, 2 zeta wf, the acceleration low-pass's gain
  Vec3<S> w_in_ = Vec3<S>::Zero();  // the differentiators' low-passed inputs
  VecN<S, N> qd_in_ = VecN<S, N>::Zero();
  hal::TimeNs lag_ns_ = 0;
  bool initialised_ = false;
  Vec3<S> w_f_ = Vec3<S>::Zero(), w_dot_ = Vec3<S>::Zero(), accel_ = Vec3<S>::Zero(), lever_ = Vec3<S>::Zero();
  VecN<S, N> qd_f_ = VecN<S, N>::Zero(), qdd_ = VecN<S, N>::Zero();  // the joint-rate differentiator
  BaseMotion<S> motion_{};
};

}  // namespace gimbal::control
