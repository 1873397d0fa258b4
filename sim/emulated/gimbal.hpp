// The emulated CAN-wired gimbal: for a hal::can::SystemConfig, one emulated drive per joint
// (MIT motor, GM6020 or ODrive, as configured) and the DroneCAN IMU, all on one hal::CanBus,
// driven by a plant simulator. A runner calls step(now) at (or above) the control rate:
//
//   1. every frame queued on the bus goes to the devices (each claims what is addressed to it;
//      a frame no device claims is counted `unclaimed`);
//   2. the plant advances to now in sub-steps (at most max_substep_ns, and ending on every
//      device's scheduled send time); before each sub-step every drive computes its torque from
//      its latest command and the plant's state then (the MIT PD law and the GM6020 back-EMF
//      are so re-evaluated at the plant rate); after each the IMU takes the plant's sample and
//      the devices send what their schedules say (GM6020 feedback, ODrive heartbeat and
//      encoder estimates, RawIMU, NodeStatus);
//   3. the replies owed (one per MIT frame received, ODrive RTR answers) go out with the
//      state at now.
// With GimbalOptions::latency_ns > 0 every frame sent is held that long (DelayLine) and reaches
// the bus at the end of the sub-step where it falls due (sub-steps end on those times too).
//
// Faults of the plant's schedule act through the devices: motor_error -> the drive reports the
// code and produces no torque; joint_stop -> the drive neither receives nor sends; imu_stop ->
// the IMU has no new sample, so no RawIMU. A configuration without [imu] has no bus IMU: the
// plant's IMU is then left unread (a local IMU, read by the loop itself). Allocation-free per step.
#pragma once

#include "gm6020.hpp"
#include "imu.hpp"
#include "mit_motor.hpp"
#include "odrive.hpp"
#include "sim/plant/plant.hpp"

#include <array>
#include <cstdint>

namespace gimbal::sim::emulated {

/// Holds what the devices send for a fixed latency before it reaches the bus (a driver's
/// reply delay plus the frame's time on the wire, as one number): a hal::CanBus in front of
/// the real one. Latency 0 passes every frame straight through. Fixed capacity: a frame that
/// does not fit is refused with would_block (and counted by its device).
class DelayLine final : public hal::CanBus {
 public:
  static constexpr std::size_t kCapacity = 512;

  explicit DelayLine(hal::CanBus& bus, hal::TimeNs latency_ns = 0) : bus_(bus), latency_(latency_ns > 0 ? latency_ns : 0) {}
  DelayLine(const DelayLine&) = delete;
  DelayLine& operator=(const DelayLine&) = delete;

  /// The time the next send() is stamped with.
  void set_now(hal::TimeNs now) { now_ = now; }
  /// Hands the frames due at now to the bus, oldest first.
  void flush(hal::TimeNs now) {
    while (size_ > 0 && queue_[head_].due_ns <= now) {
      if (bus_.send(queue_[head_].frame) != hal::BusStatus::ok) hal::count_up(refused_);
      head_ = (head_ + 1) % kCapacity;
      --size_;
    }
  }
  /// When the oldest held frame is due (-1: none held).
  hal::TimeNs next_due_ns() const { return size_ > 0 ? queue_[head_].due_ns : -1; }
  std::size_t held() const { return size_; }
  /// Frames the bus refused when their time came.
  std::uint32_t refused() const { return refused_; }
  hal::TimeNs latency_ns() const { return latency_; }

  hal::BusStatus send(const hal::CanFrame& frame) override {
    if (latency_ == 0) return bus_.send(frame);
    if (size_ == kCapacity) return hal::BusStatus::would_block;
    queue_[(head_ + size_) % kCapacity] = Held{frame, now_ + latency_};
    ++size_;
    return hal::BusStatus::ok;
  }
  hal::BusStatus receive(hal::ReceivedFrame& out, hal::TimeNs timeout_ns) override { return bus_.receive(out, timeout_ns); }
  hal::BusStatus set_filters(const hal::CanFilter* filters, std::size_t count) override {
    return bus_.set_filters(filters, count);
  }
  hal::BusState state() const override { return bus_.state(); }
  hal::BusCounters counters() const override { return bus_.counters(); }
  bool fd_enabled() const override { return bus_.fd_enabled(); }
  hal::BusStatus recover() override { return bus_.recover(); }

 private:
  struct Held {
    hal::CanFrame frame;
    hal::TimeNs due_ns = 0;
  };
  hal::CanBus& bus_;
  hal::TimeNs latency_;
  hal::TimeNs now_ = 0;
  std::array<Held, kCapacity> queue_{};
  std::size_t head_ = 0, size_ = 0;
  std::uint32_t refused_ = 0;
};

template <typename S> struct GimbalOptions {
  DeviceOptions<S> device{};
  ImuOptions<S> imu{};          ///< sample_period_s <= 0 (the default): the plant's IMU period
  hal::TimeNs max_substep_ns = 0;  ///< 0: the plant's RK4 step
  /// Every frame the devices send reaches the bus this much later (0: at once; see DelayLine).
  hal::TimeNs latency_ns = 0;
  /// Frames taken from the bus per step at most (a flood cannot stall the emulation).
  std::uint32_t max_frames_per_step = 4096;
};

struct GimbalCounters {
  std::uint32_t rx_frames = 0;   ///< frames taken from the bus
  std::uint32_t unclaimed = 0;   ///< frames no device is addressed by (other IDs, other protocols)
  std::uint32_t unreachable = 0; ///< frames addressed to a drive the plant's joint_stop fault cuts off
};

template <typename S, int N> class EmulatedGimbal {
 public:
  using Plant = PlantSimulation<S, N>;

  /// One joint's drive: the device of its configured type (the other two are idle).
  struct JointDevice {
    hal::can::DriverType type = hal::can::DriverType::mit;
    EmulatedMitMotor<S> mit{};
    EmulatedGm6020<S> gm6020{};
    EmulatedOdrive<S> odrive{};
  };

  /// Devices start at the plant's current time. The plant's drives are enabled (each emulated
  /// drive decides its own torque, 0 until commanded).
  EmulatedGimbal(const hal::can::SystemConfig<S, N>& config, Plant& plant, hal::CanBus& bus,
                 const GimbalOptions<S>& options = {})
      : config_(config), plant_(plant), bus_(bus), out_(bus, options.latency_ns), options_(options) {
    const hal::TimeNs now = plant.now_ns();
    for (std::size_t i = 0; i < std::size_t(N); ++i) {
      const hal::can::JointDriveConfig<S>& c = config.joints[i];
      JointDevice& d = joints_[i];
      d.type = c.type;
      switch (c.type) {
        case hal::can::DriverType::mit: d.mit.configure(c, options.device); break;
        case hal::can::DriverType::gm6020: d.gm6020.configure(c, options.device, now); break;
        case hal::can::DriverType::odrive: d.odrive.configure(c, options.device, now); break;
      }
    }
    ImuOptions<S> io = options.imu;
    if (io.sample_period_s <= 0 && plant.config().imu.rate_hz > S(0))
      io.sample_period_s = 1.0 / double(plant.config().imu.rate_hz);
    imu_.configure(config.imu, config.bus.fd, io, now);
    const hal::TimeNs plant_step = hal::TimeNs(1e9 / plant.config().rate_hz + 0.5);
    substep_ = options.max_substep_ns > 0 ? options.max_substep_ns : (plant_step > 0 ? plant_step : 1);
    plant_.drives().enable();
  }
  EmulatedGimbal(const EmulatedGimbal&) = delete;
  EmulatedGimbal& operator=(const EmulatedGimbal&) = delete;

  /// Receive, advance the plant to now, send (see the file comment). now before the plant's
  /// time: frames are still taken and replies sent, the plant does not move.
  void step(hal::TimeNs now) {
    if (!plant_.enabled()) plant_.drives().enable();  // after a plant reset
    receive(plant_.now_ns());
    while (plant_.now_ns() < now) {
      const hal::TimeNs t0 = plant_.now_ns();
      hal::TimeNs t1 = t0 + substep_;
      if (t1 > now) t1 = now;
      const hal::TimeNs ev = next_event_ns();
      if (ev > t0 && ev < t1) t1 = ev;
      apply_torques(t0);
      plant_.advance(t1 - t0);
      if (config_.imu.enabled) imu_.poll(plant_.imu());  // else the IMU is not ours: its samples stay unread
      out_.flush(t1);
      out_.set_now(t1);
      emit_scheduled(t1);
      out_.flush(t1);
    }
    out_.set_now(plant_.now_ns());
    emit_replies();
    out_.flush(plant_.now_ns());
  }

  /// One control period of a firmware whose tick at t has sent its frames: the devices take
  /// them, the plant goes to t + reply_ns (the MIT replies leave with the state then; skipped
  /// unless 0 < reply_ns < dt), then on to t + dt. The order of the in-process CAN SIL and of
  /// `gimbal emulate --lockstep`.
  void step_period(hal::TimeNs t, hal::TimeNs dt, hal::TimeNs reply_ns) {
    if (reply_ns > 0 && reply_ns < dt) step(t + reply_ns);
    step(t + dt);
  }

  /// The state drive i reads from the plant now (motor side).
  MotorState<S> motor_state(int i) const {
    const JointMapping<S> map = JointMapping<S>::of(config_.joints[std::size_t(i)]);
    MotorState<S> m;
    m.position = quantise_angle(map.motor_position(plant_.q()(i)), options_.device.motor_encoder_counts);
    m.velocity = map.motor_velocity(plant_.qd()(i));
    m.torque = map.motor_torque(plant_.motor_torque()(i));
    m.temperature = plant_.config().temperature_c;
    const double t = plant_.now_s();
    for (const FaultConfig& f : plant_.config().faults)
      if (f.kind == FaultKind::motor_error && f.joint == i && t >= f.start_s && t < f.end_s) m.plant_fault = f.code;
    return m;
  }

  /// The earliest scheduled send of any device (-1: none).
  hal::TimeNs next_event_ns() const {
    hal::TimeNs ev = earliest(imu_.next_event_ns(), out_.next_due_ns());
    for (const JointDevice& d : joints_) {
      if (d.type == hal::can::DriverType::gm6020) ev = earliest(ev, d.gm6020.next_event_ns());
      if (d.type == hal::can::DriverType::odrive) ev = earliest(ev, d.odrive.next_event_ns());
    }
    return ev;
  }

  JointDevice& joint(int i) { return joints_[std::size_t(i)]; }
  const JointDevice& joint(int i) const { return joints_[std::size_t(i)]; }
  EmulatedImu<S>& imu() { return imu_; }
  const EmulatedImu<S>& imu() const { return imu_; }
  /// Injects a fault (error code; 0 clears) into joint i's drive.
  void inject_fault(int i, std::uint32_t code) {
    JointDevice& d = joint(i);
    switch (d.type) {
      case hal::can::DriverType::mit: d.mit.inject_fault(code); break;
      case hal::can::DriverType::gm6020: d.gm6020.inject_fault(code); break;
      case hal::can::DriverType::odrive: d.odrive.inject_fault(code); break;
    }
  }
  /// The counters of joint i's drive.
  const DeviceCounters& device_counters(int i) const {
    const JointDevice& d = joint(i);
    return d.type == hal::can::DriverType::mit ? d.mit.counters()
           : d.type == hal::can::DriverType::gm6020 ? d.gm6020.counters() : d.odrive.counters();
  }
  const GimbalCounters& counters() const { return counters_; }
  /// The latency stage between the devices and the bus.
  const DelayLine& delay_line() const { return out_; }
  Plant& plant() { return plant_; }
  const hal::can::SystemConfig<S, N>& config() const { return config_; }
  hal::TimeNs substep_ns() const { return substep_; }

 private:
  bool reachable(int i) const { return !plant_.fault_active(FaultKind::joint_stop, i, plant_.now_s()); }

  void receive(hal::TimeNs now) {
    hal::ReceivedFrame rf;
    for (std::uint32_t k = 0; k < options_.max_frames_per_step; ++k) {
      if (bus_.receive(rf, 0) != hal::BusStatus::ok) break;
      hal::count_up(counters_.rx_frames);
      bool claimed = false;
      for (int i = 0; i < N; ++i) {
        if (!addressed(i, rf.frame)) continue;
        claimed = true;
        if (!reachable(i)) {
          hal::count_up(counters_.unreachable);
          continue;
        }
        JointDevice& d = joints_[std::size_t(i)];
        switch (d.type) {
          case hal::can::DriverType::mit:
            if (d.mit.accept(rf.frame, now)) d.mit.latch(motor_state(i));
            break;
          case hal::can::DriverType::gm6020: (void)d.gm6020.accept(rf.frame, now); break;
          case hal::can::DriverType::odrive: (void)d.odrive.accept(rf.frame, now); break;
        }
      }
      if (!claimed) hal::count_up(counters_.unclaimed);
    }
  }

  /// Whether drive i is addressed by f (the ID test of its accept(), without taking it).
  bool addressed(int i, const hal::CanFrame& f) const {
    const JointDevice& d = joints_[std::size_t(i)];
    if (f.extended) return false;
    switch (d.type) {
      case hal::can::DriverType::mit: return f.id == d.mit.can_id();
      case hal::can::DriverType::gm6020: return f.id == d.gm6020.group_id();
      case hal::can::DriverType::odrive: return f.id <= hal::kMaxStandardId && protocols::odrive::node_of(f.id) == d.odrive.node();
    }
    return false;
  }

  void apply_torques(hal::TimeNs now) {
    VecN<S, N> tau = VecN<S, N>::Zero();
    for (int i = 0; i < N; ++i) {
      const MotorState<S> m = motor_state(i);
      JointDevice& d = joints_[std::size_t(i)];
      switch (d.type) {
        case hal::can::DriverType::mit: tau(i) = d.mit.joint_torque_request(m, now); break;
        case hal::can::DriverType::gm6020: tau(i) = d.gm6020.joint_torque_request(m, now); break;
        case hal::can::DriverType::odrive: tau(i) = d.odrive.joint_torque_request(m, now); break;
      }
    }
    plant_.drives().command_torque(tau);
  }

  void emit_scheduled(hal::TimeNs now) {
    for (int i = 0; i < N; ++i) {
      JointDevice& d = joints_[std::size_t(i)];
      if (d.type == hal::can::DriverType::mit) continue;
      const bool up = reachable(i);
      const MotorState<S> m = motor_state(i);
      if (d.type == hal::can::DriverType::gm6020) {
        if (up) d.gm6020.emit(out_, m, now);
        else d.gm6020.skip(now);
      } else {
        if (up) d.odrive.emit(out_, m, now);
        else d.odrive.skip(now);
      }
    }
    imu_.emit(out_, now);
  }

  void emit_replies() {
    const hal::TimeNs now = plant_.now_ns();
    for (int i = 0; i < N; ++i) {
      JointDevice& d = joints_[std::size_t(i)];
      const bool up = reachable(i);
      if (d.type == hal::can::DriverType::mit) {
        if (up) d.mit.emit(out_, motor_state(i));
        else d.mit.drop_replies();
      } else if (d.type == hal::can::DriverType::odrive) {
        // RTR answers owed: emit() also sends any cyclic message due at now (none: those went
        // out at the end of the sub-step that reached now).
        if (up) d.odrive.emit(out_, motor_state(i), now);
        else d.odrive.skip(now);
      }
    }
  }

  hal::can::SystemConfig<S, N> config_;
  Plant& plant_;
  hal::CanBus& bus_;
  DelayLine out_;
  GimbalOptions<S> options_;
  std::array<JointDevice, std::size_t(N)> joints_{};
  EmulatedImu<S> imu_{};
  hal::TimeNs substep_ = 125'000;
  GimbalCounters counters_{};
};

}  // namespace gimbal::sim::emulated
