// An emulated ODrive axis speaking CANSimple: Set_Axis_State (IDLE / CLOSED_LOOP_CONTROL; other
// states are refused and counted), Set_Controller_Mode, Set_Input_Torque (applied only in
// CLOSED_LOOP with control mode torque), Clear_Errors, the cyclic heartbeat and encoder
// estimates at the configured rates, answers to RTR requests (heartbeat, error, encoder estimates,
// temperature), a CAN watchdog and an injectable axis error.
#pragma once

#include "common.hpp"
#include "hal/protocols/odrive.hpp"

#include <cstdint>

namespace gimbal::sim::emulated {

template <typename S> class EmulatedOdrive {
 public:
  using Cmd = protocols::odrive::Cmd;
  using AxisState = protocols::odrive::AxisState;
  using ControlMode = protocols::odrive::ControlMode;

  EmulatedOdrive() = default;
  EmulatedOdrive(const hal::can::JointDriveConfig<S>& c, const DeviceOptions<S>& o, hal::TimeNs now = 0) {
    configure(c, o, now);
  }

  /// Applies the configuration and resets the state: IDLE, control mode position (the ODrive
  /// default), input torque 0, no error; the first cyclic messages are due one period after now.
  void configure(const hal::can::JointDriveConfig<S>& c, const DeviceOptions<S>& o, hal::TimeNs now = 0) {
    *this = EmulatedOdrive{};
    node_ = c.odrive_node & 0x3F;
    map_ = JointMapping<S>::of(c);
    options_ = o;
    heartbeat_.start(now, period(o.odrive_heartbeat_period_ns, c.odrive_heartbeat_rate_hz));
    encoder_.start(now, period(o.odrive_encoder_period_ns, c.odrive_encoder_rate_hz));
  }

  /// A cyclic message's period: the option when set (< 0: off), else the configured rate's.
  static hal::TimeNs period(hal::TimeNs option_ns, double rate_hz) {
    if (option_ns != 0) return option_ns > 0 ? option_ns : 0;
    return rate_hz > 0 ? hal::TimeNs(1e9 / rate_hz + 0.5) : 0;
  }

  /// Takes one frame received at now; true when it is addressed to this node (standard ID
  /// with node bits = its node).
  bool accept(const hal::CanFrame& f, hal::TimeNs now) {
    if (f.extended || f.id > hal::kMaxStandardId || protocols::odrive::node_of(f.id) != node_) return false;
    protocols::odrive::Message<S> m;
    if (counters_.rx.count(protocols::odrive::decode(f, m)) != protocols::Reject::none) return true;
    last_rx_ns_ = now;
    if (m.request) {
      switch (m.cmd) {
        case Cmd::heartbeat: owe(kHeartbeat); break;
        case Cmd::get_error: owe(kError); break;
        case Cmd::get_encoder_estimates: owe(kEncoder); break;
        case Cmd::get_temperature: owe(kTemperature); break;
        default: hal::count_up(counters_.ignored); break;  // a request for a command message
      }
      return true;
    }
    switch (m.cmd) {
      case Cmd::set_axis_state:
        if (m.axis_requested_state == std::uint32_t(AxisState::idle)) {
          state_ = AxisState::idle;
        } else if (m.axis_requested_state == std::uint32_t(AxisState::closed_loop_control)) {
          if (error() == 0) {
            if (state_ != AxisState::closed_loop_control) input_torque_ = S(0);  // setpoints reset on entry
            state_ = AxisState::closed_loop_control;
          } else {
            hal::count_up(counters_.ignored);  // refused while an error is active
          }
        } else {
          hal::count_up(counters_.ignored);  // calibration and the other procedures: not emulated
        }
        break;
      case Cmd::set_controller_mode:
        control_mode_ = static_cast<ControlMode>(m.control_mode);
        input_mode_ = m.input_mode;
        break;
      case Cmd::set_input_torque:
        input_torque_ = m.input_torque;
        if (!torque_active()) hal::count_up(counters_.ignored);
        break;
      case Cmd::clear_errors:
        axis_error_ = 0;
        injected_ = 0;
        break;
      default: hal::count_up(counters_.ignored); break;  // messages an axis sends, not takes
    }
    return true;
  }

  /// Motor torque [N m] at now: input torque in CLOSED_LOOP torque mode, else 0. An error (the
  /// injected one, the plant's, the watchdog's) drops the axis to IDLE.
  S motor_torque_request(const MotorState<S>& m, hal::TimeNs now) {
    plant_fault_ = m.plant_fault;
    if (state_ == AxisState::closed_loop_control && options_.can_timeout_ns > 0 && now - last_rx_ns_ > options_.can_timeout_ns) {
      axis_error_ |= options_.odrive_watchdog_error;
      hal::count_up(counters_.timeouts);
    }
    if (error() != 0) state_ = AxisState::idle;
    return torque_active() ? input_torque_ : S(0);
  }
  S joint_torque_request(const MotorState<S>& m, hal::TimeNs now) { return map_.joint_torque(motor_torque_request(m, now)); }

  /// The next time this axis sends something by itself (-1: never).
  hal::TimeNs next_event_ns() const { return earliest(heartbeat_.next(), encoder_.next()); }

  /// Sends the answers owed to RTR requests and the cyclic messages due at now.
  void emit(hal::CanBus& bus, const MotorState<S>& m, hal::TimeNs now) {
    if (heartbeat_.due(now)) owe(kHeartbeat);
    if (encoder_.due(now)) owe(kEncoder);
    for (unsigned k = 0; k < kKinds; ++k)
      if ((owed_ & (1u << k)) != 0) send(bus, m, k);
    owed_ = 0;
  }
  /// Lets what is due pass unsent (the axis is unreachable).
  void skip(hal::TimeNs now) {
    (void)heartbeat_.due(now);
    (void)encoder_.due(now);
    owed_ = 0;
  }

  /// The message of kind cmd (heartbeat, get_error, get_encoder_estimates, get_temperature)
  /// this axis sends for state m.
  protocols::odrive::Message<S> message(Cmd cmd, const MotorState<S>& m) const {
    constexpr S kTwoPi = S(6.283185307179586476925);
    protocols::odrive::Message<S> msg;
    msg.node = node_;
    msg.cmd = cmd;
    msg.axis_error = error();
    msg.axis_state = static_cast<std::uint8_t>(state_);
    msg.trajectory_done = true;
    msg.active_errors = error();
    msg.pos_estimate = m.position / kTwoPi;
    msg.vel_estimate = m.velocity / kTwoPi;
    msg.fet_temperature = m.temperature;
    msg.motor_temperature = m.temperature;
    return msg;
  }

  /// Sets an axis error (bits of the firmware's error word): the axis goes IDLE; Clear_Errors
  /// (or 0 here) clears it.
  void inject_fault(std::uint32_t code) { injected_ = code; }

  std::uint32_t error() const { return axis_error_ | injected_ | plant_fault_; }
  AxisState axis_state() const { return state_; }
  ControlMode control_mode() const { return control_mode_; }
  std::uint32_t input_mode() const { return input_mode_; }
  S input_torque() const { return input_torque_; }
  bool torque_active() const { return state_ == AxisState::closed_loop_control && control_mode_ == ControlMode::torque; }
  const DeviceCounters& counters() const { return counters_; }
  const JointMapping<S>& mapping() const { return map_; }
  int node() const { return node_; }

 private:
  enum : unsigned { kHeartbeat = 0, kError, kEncoder, kTemperature, kKinds };
  void owe(unsigned kind) { owed_ |= 1u << kind; }
  void send(hal::CanBus& bus, const MotorState<S>& m, unsigned kind) {
    constexpr Cmd cmds[kKinds] = {Cmd::heartbeat, Cmd::get_error, Cmd::get_encoder_estimates, Cmd::get_temperature};
    hal::CanFrame f;
    if (protocols::odrive::encode(message(cmds[kind], m), f))
      send_counted(bus, f, counters_);
    else
      hal::count_up(counters_.tx_failed);
  }

  int node_ = 0;
  JointMapping<S> map_{};
  DeviceOptions<S> options_{};

  AxisState state_ = AxisState::idle;
  ControlMode control_mode_ = ControlMode::position;
  std::uint32_t input_mode_ = protocols::odrive::kInputPassthrough;
  S input_torque_ = S(0);
  std::uint32_t axis_error_ = 0, injected_ = 0, plant_fault_ = 0;
  hal::TimeNs last_rx_ns_ = 0;
  unsigned owed_ = 0;
  Schedule heartbeat_{}, encoder_{};
  DeviceCounters counters_{};
};

}  // namespace gimbal::sim::emulated
