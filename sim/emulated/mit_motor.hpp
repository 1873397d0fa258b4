// An emulated MIT-mode motor (Ben Katz controller, CubeMars AK, Damiao DM-J) on the wire:
// commands on its CAN ID, the special frames (FC enter / FD exit motor mode, FE set zero, FB
// clear error), t_ff + kp (p_des - p) + kd (v_des - v) clamped to its torque range as the motor
// torque while in motor mode, one reply per frame received on its master ID (its position
// wrapped into +-p_max, as the 16-bit field holds it), CAN timeout, injectable fault. The gimbal (gimbal.hpp) feeds it the plant's motor state.
#pragma once

#include "common.hpp"
#include "hal/protocols/mit.hpp"

#include <cmath>
#include <cstdint>

namespace gimbal::sim::emulated {

template <typename S> class EmulatedMitMotor {
 public:
  EmulatedMitMotor() = default;
  EmulatedMitMotor(const hal::can::JointDriveConfig<S>& c, const DeviceOptions<S>& o) { configure(c, o); }

  /// Applies the configuration and resets the state (motor mode off, no command, no fault).
  void configure(const hal::can::JointDriveConfig<S>& c, const DeviceOptions<S>& o) {
    *this = EmulatedMitMotor{};
    id_ = c.mit_id;
    master_id_ = c.mit_master_id;
    variant_ = c.mit_variant;
    limits_ = c.mit_limits;
    map_ = JointMapping<S>::of(c);
    options_ = o;
  }

  /// Takes one frame received at now. True when it is addressed to this motor (standard ID =
  /// its CAN ID), whether accepted or refused (counted); a reply is then owed for an accepted one.
  bool accept(const hal::CanFrame& f, hal::TimeNs now) {
    if (f.extended || f.id != id_) return false;
    protocols::mit::Command<S> c;
    protocols::mit::Special sp = protocols::mit::Special::none;
    if (counters_.rx.count(protocols::mit::decode_command(f, limits_, c, sp)) != protocols::Reject::none) return true;
    last_rx_ns_ = now;
    timed_out_ = false;
    ++replies_owed_;
    switch (sp) {
      case protocols::mit::Special::none: command_ = c; break;
      case protocols::mit::Special::enter_motor_mode:
        if (fault_ == 0) motor_mode_ = true;
        command_ = {};
        break;
      case protocols::mit::Special::exit_motor_mode:
        motor_mode_ = false;
        command_ = {};
        break;
      case protocols::mit::Special::set_zero: zero_request_ = true; break;
      case protocols::mit::Special::clear_error:
        if (variant_ == protocols::mit::Variant::damiao) fault_ = 0;
        else
          hal::count_up(counters_.ignored);
        break;
    }
    return true;
  }

  /// Completes what the frames taken need of the motor's state m at the instant they arrived
  /// (FE: that position becomes 0). The gimbal calls it right after accept().
  void latch(const MotorState<S>& m) {
    if (!zero_request_) return;
    zero_shift_ = m.position;
    zero_request_ = false;
  }

  /// Motor torque request [N m] at now from the motor's sensors m (raw: before set-zero):
  /// the MIT law while in motor mode and neither faulted nor timed out, else 0.
  S motor_torque_request(const MotorState<S>& m, hal::TimeNs now) {
    latch(m);
    if (options_.can_timeout_ns > 0 && motor_mode_ && !timed_out_ && now - last_rx_ns_ > options_.can_timeout_ns) {
      timed_out_ = true;
      hal::count_up(counters_.timeouts);
    }
    if (!motor_mode_ || timed_out_ || fault_ != 0 || m.plant_fault != 0) return S(0);
    const S p = m.position - zero_shift_;
    const S t = command_.t_ff + command_.kp * (command_.p_des - p) + command_.kd * (command_.v_des - m.velocity);
    return clamp_abs(t, limits_.t_max);
  }

  /// The same as a joint torque through the mapping.
  S joint_torque_request(const MotorState<S>& m, hal::TimeNs now) { return map_.joint_torque(motor_torque_request(m, now)); }

  /// The reply this motor sends now for state m (what emit sends once per frame received).
  protocols::mit::Reply<S> reply(const MotorState<S>& m) const {
    protocols::mit::Reply<S> r;
    r.motor_id = static_cast<std::uint8_t>(variant_ == protocols::mit::Variant::damiao ? (id_ & 0x0F) : (id_ & 0xFF));
    r.position = within_range(m.position - zero_shift_);
    r.velocity = m.velocity;
    r.torque = m.torque;
    const std::uint32_t err = error_code(m);
    const auto temp = static_cast<std::int16_t>(std::lround(double(m.temperature)));
    switch (variant_) {
      case protocols::mit::Variant::damiao:
        r.error = static_cast<std::uint8_t>(err != 0 ? (err & 0x0F) : (motor_mode_ ? 1 : 0));
        r.has_temperature = true;
        r.temperature_mos = temp;
        r.temperature_rotor = temp;
        break;
      case protocols::mit::Variant::cubemars:
        r.has_temperature = options_.cubemars_long_reply;
        r.temperature_mos = temp;
        r.error = static_cast<std::uint8_t>(err);
        break;
      case protocols::mit::Variant::ben_katz:
        r.has_vbus = options_.ben_katz_vbus_raw >= 0;
        r.vbus_raw = static_cast<std::uint8_t>(options_.ben_katz_vbus_raw);
        break;
    }
    return r;
  }

  /// A motor angle as the reply's 16-bit field can hold it: past +-p_max it reappears at the
  /// other end of the range, a span of 2 p_max on (a Ben Katz controller's unclamped packing
  /// wraps the code by 65536 counts instead, one count more per wrap; neither is verified on
  /// hardware here, docs/drives.md). The firmware unwraps it (hal/drives/can_joint_drives.hpp).
  S within_range(S p) const {
    const S l = limits_.p_max;
    if (!(p > l || p < -l)) return p;
    const S span = S(2) * l;
    return p - span * std::floor((p + l) / span);
  }

  /// Sends the replies owed (one per accepted frame) with the state m.
  void emit(hal::CanBus& bus, const MotorState<S>& m) {
    for (; replies_owed_ > 0; --replies_owed_) {
      hal::CanFrame f;
      if (protocols::mit::encode_reply(master_id_, variant_, reply(m), limits_, f) == protocols::mit::EncodeStatus::not_finite)
        hal::count_up(counters_.tx_failed);
      else
        send_counted(bus, f, counters_);
    }
  }

  /// Drops owed replies (the motor is unreachable).
  void drop_replies() { replies_owed_ = 0; }

  /// Latches an error code (Damiao: the state nibble 0x8..0xE; CubeMars: byte 7; Ben Katz:
  /// not reported): no torque, motor mode left. 0 clears it (as FB does on a Damiao).
  void inject_fault(std::uint32_t code) {
    fault_ = code;
    if (code != 0) motor_mode_ = false;
  }

  /// The error the replies carry: the injected one, else the plant's, else communication lost
  /// (Damiao) after a CAN timeout, else 0.
  std::uint32_t error_code(const MotorState<S>& m) const {
    if (fault_ != 0) return fault_;
    if (m.plant_fault != 0) return m.plant_fault;
    if (timed_out_ && variant_ == protocols::mit::Variant::damiao)
      return static_cast<std::uint32_t>(protocols::mit::DamiaoState::communication_lost);
    return 0;
  }

  bool motor_mode() const { return motor_mode_; }
  bool timed_out() const { return timed_out_; }
  S zero_shift() const { return zero_shift_; }
  const protocols::mit::Command<S>& command() const { return command_; }
  const DeviceCounters& counters() const { return counters_; }
  const JointMapping<S>& mapping() const { return map_; }
  std::uint16_t can_id() const { return id_; }
  std::uint16_t master_id() const { return master_id_; }
  protocols::mit::Variant variant() const { return variant_; }
  const protocols::mit::Limits<S>& limits() const { return limits_; }

 private:
  std::uint16_t id_ = 1;
  std::uint16_t master_id_ = 0;
  protocols::mit::Variant variant_ = protocols::mit::Variant::ben_katz;
  protocols::mit::Limits<S> limits_{};
  JointMapping<S> map_{};
  DeviceOptions<S> options_{};

  protocols::mit::Command<S> command_{};
  bool motor_mode_ = false;
  bool timed_out_ = false;
  bool zero_request_ = false;
  S zero_shift_ = S(0);
  std::uint32_t fault_ = 0;
  hal::TimeNs last_rx_ns_ = 0;
  std::uint32_t replies_owed_ = 0;
  DeviceCounters counters_{};
};

}  // namespace gimbal::sim::emulated
