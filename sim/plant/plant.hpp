// The plant: the true gimbal on a moving vehicle, integrated by RK4 at the plant rate, with its
// IMU, encoders, motors and a fault schedule, seen by the control loop through the hal::
// interfaces only. Freestanding: header-only, fixed size, no heap, no exceptions, no RTTI.
#pragma once

#include "base_motion.hpp"
#include "core/dynamics.hpp"
#include "hal/interfaces.hpp"
#include "random.hpp"
#include "sensors.hpp"
#include "tool_motion.hpp"

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>

namespace gimbal::sim {

enum class FaultKind : std::uint8_t {
  none = 0,     ///< unused slot
  imu_stop,     ///< the IMU produces no samples in the window (read() returns false)
  joint_stop,   ///< drive `joint` stops replying: its state (timestamp included) freezes, valid
                ///< stays true; its commands are not received (it keeps applying the last one)
  motor_error,  ///< drive `joint` reports DriveFault::other with `code` and produces no torque
};

/// One scheduled fault, active for start_s <= t < end_s on the plant clock.
struct FaultConfig {
  FaultKind kind = FaultKind::none;
  int joint = 0;  ///< 0-based; ignored by imu_stop
  double start_s = 0;
  double end_s = 0;
  std::uint32_t code = 1;  ///< motor_error: the drive's raw error code
};

constexpr int kMaxFaults = 8;

/// Joint end stops at the model's lower/upper limits (where finite): a one-sided
/// spring-damper tau = -max(0, k (q - upper) + c qd) above upper (mirrored below lower).
/// The defaults stop a 15 rad/s swing of the 3-axis gimbal within about 2 degrees; the plant
/// shortens its step where a light model needs it (PlantSimulation::stable_step_s).
template <typename S> struct HardStopConfig {
  bool enabled = true;
  S stiffness = S(100);  ///< [N m/rad]
  S damping = S(0.1);    ///< [N m s/rad]
};

template <typename S, int N> struct PlantConfig {
  double rate_hz = 4000;  ///< RK4 step rate [Hz] (shortened where the model needs it: stable_step_s)
  BaseMotionConfig<S> base{};
  ImuConfig<S> imu{};
  EncoderConfig<S> encoder{};
  std::array<MotorConfig<S>, std::size_t(N)> motor{};
  HardStopConfig<S> hard_stop{};
  std::array<FaultConfig, kMaxFaults> faults{};
  std::uint64_t seed = 1;
  S temperature_c = S(40);  ///< what the drives report

  /// Puts f into the first free slot; false when all kMaxFaults are taken.
  bool add_fault(const FaultConfig& f) {
    for (auto& slot : faults)
      if (slot.kind == FaultKind::none) {
        slot = f;
        return true;
      }
    return false;
  }
};

template <typename S, int N> class PlantSimulation {
 public:
  using Vec = VecN<S, N>;

  /// plant_model is the true plant (already perturbed by the caller), finalised. Its joint
  /// Coulomb friction is integrated smoothed, coulomb tanh(qd / coulomb_velocity) of the joint's
  /// motor config, not by the model's sign(qd): a sign() makes the joint chatter about qd = 0
  /// under RK4 and the accelerometer would read that chatter.
  PlantSimulation(const Model<S, N>& plant_model, const PlantConfig<S, N>& config)
      : model_(plant_model), config_(config), base_gen_(config.base, Rng(config.seed).fork(1).next()),
        imu_model_(config.imu, Rng(config.seed).fork(2)), clock_(*this), imu_(*this), drives_(*this) {
    joint_coulomb_ = model_.coulomb;
    model_.coulomb.setZero();
    const double step = 1e9 / config.rate_hz;
    nominal_step_ns_ = step >= 1 ? hal::TimeNs(std::llround(step)) : 1;
    latency_ns_ = hal::TimeNs(std::llround(double(config.imu.latency_s) * 1e9));
    for (int i = 0; i < N; ++i) {
      const S l = config.motor[std::size_t(i)].torque_limit;
      limit_(i) = std::isfinite(double(l)) ? l : model_.effort_limit(i);
    }
    reset(Vec::Zero(), Vec::Zero());
  }
  PlantSimulation(const PlantSimulation&) = delete;  // the endpoints point at this object
  PlantSimulation& operator=(const PlantSimulation&) = delete;

  /// Restarts at t = 0 with the joints at (q0, qd0): drives disabled, no command, no IMU
  /// sample yet, drive states invalid until the first advance, all random streams restarted.
  void reset(const In<Vec>& q0, const In<Vec>& qd0) {
    now_ns_ = 0;
    x_.q = q0;
    x_.qd = qd0;
    x_.tau.setZero();
    command_.setZero();
    enabled_ = false;
    imu_model_ = ImuModel<S>(config_.imu, Rng(config_.seed).fork(2));
    imu_index_ = 1;
    next_imu_ns_ = imu_time(imu_index_);
    queue_head_ = queue_size_ = 0;
    latest_imu_ = hal::ImuSample<S>{};
    imu_fresh_ = false;
    cache_[0].valid = cache_[1].valid = false;
    for (int i = 0; i < N; ++i) {
      const auto k = std::size_t(i);
      states_[k] = hal::JointState<S>{};
      enc_position_[k] = config_.encoder.quantise(x_.q(i));
      enc_time_[k] = now_ns_;
    }
    step_ns_ = nominal_step_ns_;
    const double stable = stable_step_s(q0);
    if (stable * 1e9 < double(step_ns_)) step_ns_ = stable * 1e9 >= 1 ? hal::TimeNs(stable * 1e9) : 1;
    evaluate_truth();
  }

  /// The RK4 step in use [ns]: 1 / rate_hz, or shorter where the model's stiffest parts need it
  /// (stable_step_s).
  hal::TimeNs step_ns() const { return step_ns_; }

  /// The longest RK4 step that keeps the plant's stiff parts stable, from the pose q: the
  /// smoothed Coulomb friction (slope coulomb / coulomb_velocity at rest), the viscous friction,
  /// the cogging's spring and the end stops' spring-damper, each against the joint's effective
  /// inertia 1 / (M^-1)_ii. A joint of inertia I with damping b and stiffness k has |lambda| <=
  /// b / I + sqrt(k / I); RK4 is stable to |lambda h| of about 2.6 to 2.8, and 1.5 leaves room for
  /// the inertia to change with the pose. Light gimbals need it: a 1e-6 kg m^2 camera with 0.002 N m
  /// of friction smoothed over 0.02 rad/s has lambda = 1e5 /s, a step below 15 us.
  double stable_step_s(const In<Vec>& q) const {
    const MatN<S, N> M = mass_matrix<S, N>(model_, scratch_, q);
    const Eigen::Matrix<double, N, N> Minv = M.template cast<double>().inverse();
    double fastest = 0;
    for (int i = 0; i < N; ++i) {
      const auto k = std::size_t(i);
      const double inertia = Minv(i, i) > 0 ? 1.0 / Minv(i, i) : 0.0;
      if (!(inertia > 0)) continue;
      const MotorConfig<S>& mo = config_.motor[k];
      const double cv = double(mo.coulomb_velocity) > 0 ? double(mo.coulomb_velocity) : 1e-9;
      double damping = (std::abs(double(joint_coulomb_(i))) + std::abs(double(mo.coulomb))) / cv +
                       std::abs(double(model_.viscous(i))) + std::abs(double(mo.viscous));
      double stiffness = std::abs(double(mo.cogging)) * double(mo.cogging_cycles);
      if (config_.hard_stop.enabled && (std::isfinite(double(model_.lower(i))) || std::isfinite(double(model_.upper(i))))) {
        damping += std::abs(double(config_.hard_stop.damping));
        stiffness += std::abs(double(config_.hard_stop.stiffness));
      }
      const double lambda = damping / inertia + std::sqrt(stiffness / inertia);
      fastest = lambda > fastest ? lambda : fastest;
    }
    return fastest > 0 ? 1.5 / fastest : std::numeric_limits<double>::infinity();
  }

  /// Integrates from now to now + dt (RK4 at the plant rate, a step landing on every IMU
  /// sample instant), takes the IMU samples and delivers them after the latency, then the
  /// drives reply (encoder sample at now + dt).
  void advance(hal::TimeNs dt) {
    if (dt <= 0) return;
    const hal::TimeNs end = now_ns_ + dt;
    while (now_ns_ < end) {
      hal::TimeNs t1 = now_ns_ + step_ns_;
      if (t1 > end) t1 = end;
      if (imu_enabled() && next_imu_ns_ > now_ns_ && t1 > next_imu_ns_) t1 = next_imu_ns_;
      step(t1 - now_ns_);
      now_ns_ = t1;
      if (imu_enabled() && now_ns_ >= next_imu_ns_) {
        take_imu_sample();
        next_imu_ns_ = imu_time(++imu_index_);
      }
      deliver_imu();
    }
    if (truth_ns_ != now_ns_) evaluate_truth();
    reply_drives();
  }

  /// \name Truth at now
  /// @{
  hal::TimeNs now_ns() const { return now_ns_; }
  double now_s() const { return double(now_ns_) * 1e-9; }
  const Vec& q() const { return x_.q; }
  const Vec& qd() const { return x_.qd; }
  const Vec& qdd() const { return qdd_; }
  const BaseMotion<S>& base() const { return base_now_; }
  const SE3<S>& tool_pose_world() const { return tool_.pose_world; }
  Vec3<S> tool_rate_body() const { return tool_.twist.template head<3>(); }
  const Vec3<S>& tool_specific_force() const { return tool_.specific_force; }
  const ToolMotion<S>& tool() const { return tool_; }
  /// Torque the motors produce (after lag, limit, enable and faults) [N m].
  const Vec& motor_torque() const { return x_.tau; }
  /// Torque on the joints: motor torque - motor friction - cogging + end stops [N m].
  const Vec& joint_torque() const { return joint_torque_; }
  /// Kinetic energy of the links (in the world, base motion included) plus their potential
  /// energy in gravity [J], in double from the state.
  double energy() const {
    const BaseMotion<S>& b = base_now_;
    rnea<S, N>(model_, scratch_, b, x_.q, x_.qd, Vec::Zero());
    forward_kinematics<S, N>(model_, scratch_, x_.q);
    const Vec3<double> gw = model_.gravity.template cast<double>();
    const SE3<double> g0 = b.pose.template cast<double>();
    double e = 0;
    for (int i = 0; i < N; ++i) {
      const auto k = std::size_t(i);
      const Vec3<double> w = scratch_.twist[k].template head<3>().template cast<double>();
      const Vec3<double> v = scratch_.twist[k].template tail<3>().template cast<double>();
      const double m = double(model_.mass(i));
      const Vec3<double> h = model_.joint_first_moment.col(i).template cast<double>();
      const Mat3<double> I = model_.joint_inertia[k].template cast<double>();
      e += 0.5 * (w.dot(I * w) + 2 * w.dot(h.cross(v)) + m * v.squaredNorm());
      const Vec3<double> com = g0.act(scratch_.link[k].template cast<double>().act(h / m));
      e -= m * gw.dot(com);
    }
    return e;
  }
  /// @}

  const Model<S, N>& model() const { return model_; }
  const PlantConfig<S, N>& config() const { return config_; }
  const BaseMotionGenerator<S>& base_generator() const { return base_gen_; }
  const ImuModel<S>& imu_model() const { return imu_model_; }
  bool enabled() const { return enabled_; }
  /// The command the drives hold (after clamping) [N m].
  const Vec& command() const { return command_; }

  /// Is a fault of this kind (on this joint) scheduled at time t [s]?
  bool fault_active(FaultKind kind, int joint, double t) const {
    for (const auto& f : config_.faults)
      if (f.kind == kind && (kind == FaultKind::imu_stop || f.joint == joint) && t >= f.start_s && t < f.end_s)
        return true;
    return false;
  }

  /// \name HAL endpoints (references to members; valid for the plant's lifetime)
  /// @{
  hal::Clock& clock() { return clock_; }
  hal::ImuSource<S>& imu() { return imu_; }
  hal::JointDrives<S, N>& drives() { return drives_; }
  /// @}

 private:
  struct State {
    Vec q = Vec::Zero(), qd = Vec::Zero(), tau = Vec::Zero();
  };

  class ClockEndpoint final : public hal::Clock {
   public:
    explicit ClockEndpoint(const PlantSimulation& p) : p_(&p) {}
    hal::TimeNs now_ns() const override { return p_->now_ns_; }

   private:
    const PlantSimulation* p_;
  };

  class ImuEndpoint final : public hal::ImuSource<S> {
   public:
    explicit ImuEndpoint(PlantSimulation& p) : p_(&p) {}
    bool read(hal::ImuSample<S>& out) override {
      if (!p_->imu_fresh_) return false;
      out = p_->latest_imu_;
      p_->imu_fresh_ = false;
      return true;
    }

   private:
    PlantSimulation* p_;
  };

  class DriveEndpoint final : public hal::JointDrives<S, N> {
   public:
    explicit DriveEndpoint(PlantSimulation& p) : p_(&p) {}
    void read(hal::JointStates<S, N>& out) override { out = p_->states_; }
    void command_torque(const hal::VecN<S, N>& torque) override {
      const double t = p_->now_s();
      for (int i = 0; i < N; ++i) {
        if (p_->fault_active(FaultKind::joint_stop, i, t)) continue;  // never received
        const S lim = p_->limit_(i);
        S c = torque(i);
        if (!(c == c)) c = S(0);  // NaN: a drive rejects it (treated as zero)
        p_->command_(i) = c > lim ? lim : (c < -lim ? -lim : c);
      }
    }
    bool enable() override {
      p_->enabled_ = true;
      const double t = p_->now_s();
      bool ok = true;
      for (int i = 0; i < N; ++i)
        ok = ok && !p_->fault_active(FaultKind::motor_error, i, t) && !p_->fault_active(FaultKind::joint_stop, i, t);
      return ok;
    }
    void disable() override {
      p_->enabled_ = false;
      p_->x_.tau.setZero();
    }

   private:
    PlantSimulation* p_;
  };

  struct CacheEntry {
    double t = 0;
    bool valid = false;
    BaseMotion<S> motion{};
  };

  bool imu_enabled() const { return config_.imu.rate_hz > S(0); }
  hal::TimeNs imu_time(std::int64_t k) const {
    return hal::TimeNs(std::llround(double(k) * 1e9 / double(config_.imu.rate_hz)));
  }

  /// Base motion at t with a two-entry cache: RK4's k2 and k3 share a time, and a step's k4
  /// is the next step's k1.
  const BaseMotion<S>& base_at(double t) {
    for (auto& c : cache_)
      if (c.valid && c.t == t) return c.motion;
    CacheEntry& c = cache_[cache_next_];
    cache_next_ ^= 1;
    c.t = t;
    c.valid = true;
    c.motion = base_gen_.sample_next(t).motion;
    return c.motion;
  }

  /// Motor target torque per joint for the step starting now, and the ideal-motor states.
  void update_targets() {
    const double t = now_s();
    for (int i = 0; i < N; ++i) {
      const auto k = std::size_t(i);
      const bool off = !enabled_ || fault_active(FaultKind::motor_error, i, t);
      target_(i) = off ? S(0) : command_(i);
      const S f = config_.motor[k].bandwidth_hz;
      lag_rate_(i) = f > S(0) ? S(6.283185307179586476925) * f : S(0);
      if (off || lag_rate_(i) == S(0)) x_.tau(i) = target_(i);
    }
  }

  Vec joint_coulomb_ = Vec::Zero();  ///< the model's joint Coulomb friction, applied smoothed

  Vec joint_torque_at(const State& x) const {
    Vec tj;
    const auto& hs = config_.hard_stop;
    for (int i = 0; i < N; ++i) {
      const S q = x.q(i), qd = x.qd(i);
      const MotorConfig<S>& mo = config_.motor[std::size_t(i)];
      S t = x.tau(i) - mo.loss(q, qd);
      if (joint_coulomb_(i) != S(0)) t -= joint_coulomb_(i) * smooth_sign<S>(qd / mo.coulomb_velocity);
      if (hs.enabled) {
        if (q > model_.upper(i)) {
          const S f = hs.stiffness * (q - model_.upper(i)) + hs.damping * qd;
          if (f > S(0)) t -= f;
        } else if (q < model_.lower(i)) {
          const S f = hs.stiffness * (model_.lower(i) - q) - hs.damping * qd;
          if (f > S(0)) t += f;
        }
      }
      tj(i) = t;
    }
    return tj;
  }

  /// d/dt (q, qd) at time t, the motors' torque x.tau (dx.tau is not used).
  State derivative(double t, const State& x) {
    const BaseMotion<S>& b = base_at(t);
    State dx;
    dx.q = x.qd;
    dx.qd = forward_dynamics<S, N>(model_, data_, b, x.q, x.qd, joint_torque_at(x));
    return dx;
  }

  /// One RK4 step of the joints. The motors' torque loop, a first-order lag toward the target
  /// held over the step, is linear and does not depend on the joints: it is integrated exactly,
  /// tau(t0 + s) = target + (tau0 - target) e^(-a s), and RK4 takes it at its stage times (a
  /// 1 kHz torque loop, a = 6283/s, would otherwise need a step below 2.78 / a = 0.44 ms to stay
  /// stable and far less to be accurate).
  void step(hal::TimeNs h_ns) {
    update_targets();
    const double t0 = double(now_ns_) * 1e-9;
    const double h = double(h_ns) * 1e-9;
    const double tm = (double(now_ns_) + 0.5 * double(h_ns)) * 1e-9;
    const double t1 = double(now_ns_ + h_ns) * 1e-9;
    const S hs = S(h), h2 = S(0.5 * h), h6 = S(h / 6.0);
    if (h_ns != decay_h_ns_ || lag_rate_ != decay_rate_) {  // e^(-a h / 2) per joint, for this step length
      for (int i = 0; i < N; ++i) decay_half_(i) = S(std::exp(-double(lag_rate_(i)) * 0.5 * h));
      decay_h_ns_ = h_ns;
      decay_rate_ = lag_rate_;
    }
    const Vec gap = x_.tau - target_;
    const Vec tau_m = target_ + decay_half_.cwiseProduct(gap);
    const Vec tau_1 = target_ + decay_half_.cwiseProduct(decay_half_).cwiseProduct(gap);
    const auto stage = [](const State& x, const State& d, S a, const Vec& tau) {
      State y;
      y.q = x.q + a * d.q;
      y.qd = x.qd + a * d.qd;
      y.tau = tau;
      return y;
    };
    const State k1 = derivative(t0, x_);
    const State k2 = derivative(tm, stage(x_, k1, h2, tau_m));
    const State k3 = derivative(tm, stage(x_, k2, h2, tau_m));
    const State k4 = derivative(t1, stage(x_, k3, hs, tau_1));
    x_.q += h6 * (k1.q + S(2) * (k2.q + k3.q) + k4.q);
    x_.qd += h6 * (k1.qd + S(2) * (k2.qd + k3.qd) + k4.qd);
    x_.tau = tau_1;
  }

  /// qdd, base, tool motion and joint torque at now from the state.
  void evaluate_truth() {
    const double t = now_s();
    base_now_ = base_at(t);
    joint_torque_ = joint_torque_at(x_);
    qdd_ = forward_dynamics<S, N>(model_, data_, base_now_, x_.q, x_.qd, joint_torque_);
    tool_ = tool_motion<S, N>(model_, data_, base_now_, x_.q, x_.qd, qdd_);
    truth_ns_ = now_ns_;
  }

  void take_imu_sample() {
    if (fault_active(FaultKind::imu_stop, 0, now_s())) return;
    // The motor targets of the step that ends here are still in effect at its end point.
    evaluate_truth();
    const hal::ImuSample<S> s =
        imu_model_.measure(tool_.twist.template head<3>(), tool_.specific_force, now_ns_);
    if (queue_size_ == kQueue) {  // full: the oldest is lost
      queue_head_ = (queue_head_ + 1) % kQueue;
      --queue_size_;
    }
    queue_[(queue_head_ + queue_size_) % kQueue] = s;
    ++queue_size_;
  }

  void deliver_imu() {
    while (queue_size_ > 0 && queue_[queue_head_].timestamp_ns + latency_ns_ <= now_ns_) {
      latest_imu_ = queue_[queue_head_];
      imu_fresh_ = true;
      queue_head_ = (queue_head_ + 1) % kQueue;
      --queue_size_;
    }
  }

  void reply_drives() {
    const double t = now_s();
    for (int i = 0; i < N; ++i) {
      const auto k = std::size_t(i);
      if (fault_active(FaultKind::joint_stop, i, t)) continue;  // frozen
      hal::JointState<S>& s = states_[k];
      const S pos = config_.encoder.quantise(x_.q(i));
      if (config_.encoder.velocity == EncoderVelocity::difference && config_.encoder.counts_per_rev > 0) {
        const hal::TimeNs dt = now_ns_ - enc_time_[k];
        s.velocity = dt > 0 ? S(double(pos - enc_position_[k]) / (double(dt) * 1e-9)) : S(0);
      } else {
        s.velocity = x_.qd(i);
      }
      enc_position_[k] = pos;
      enc_time_[k] = now_ns_;
      s.position = pos;
      s.torque = x_.tau(i);
      s.temperature = config_.temperature_c;
      s.fault = hal::DriveFault::none;
      s.fault_code = 0;
      for (const auto& f : config_.faults)
        if (f.kind == FaultKind::motor_error && f.joint == i && t >= f.start_s && t < f.end_s) {
          s.fault = hal::DriveFault::other;
          s.fault_code = f.code;
        }
      s.timestamp_ns = now_ns_;
      s.valid = true;
    }
  }
  static constexpr std::size_t kQueue = 64;

  Model<S, N> model_;
  PlantConfig<S, N> config_;
  BaseMotionGenerator<S> base_gen_;
  ImuModel<S> imu_model_;
  Data<S, N> data_{};
  mutable Data<S, N> scratch_{};

  hal::TimeNs now_ns_ = 0, step_ns_ = 125000, nominal_step_ns_ = 125000, latency_ns_ = 0, truth_ns_ = -1;
  State x_{};
  Vec command_ = Vec::Zero(), target_ = Vec::Zero(), lag_rate_ = Vec::Zero(), limit_ = Vec::Zero();
  Vec qdd_ = Vec::Zero(), joint_torque_ = Vec::Zero();
  Vec decay_half_ = Vec::Ones(), decay_rate_ = Vec::Zero();  ///< the motor lag over half a step, for:
  hal::TimeNs decay_h_ns_ = 0;
  bool enabled_ = false;
  BaseMotion<S> base_now_{};
  ToolMotion<S> tool_{};
  std::array<CacheEntry, 2> cache_{};
  std::size_t cache_next_ = 0;

  std::int64_t imu_index_ = 1;
  hal::TimeNs next_imu_ns_ = 0;
  std::array<hal::ImuSample<S>, kQueue> queue_{};
  std::size_t queue_head_ = 0, queue_size_ = 0;
  hal::ImuSample<S> latest_imu_{};
  bool imu_fresh_ = false;

  hal::JointStates<S, N> states_{};
  std::array<S, std::size_t(N)> enc_position_{};
  std::array<hal::TimeNs, std::size_t(N)> enc_time_{};

  ClockEndpoint clock_;
  ImuEndpoint imu_;
  DriveEndpoint drives_;
};

}  // namespace gimbal::sim
