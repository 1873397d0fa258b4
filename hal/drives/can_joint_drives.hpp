// The joint drives of the chain over one CAN bus: MIT-mode motors (Ben Katz, CubeMars, Damiao),
// DJI GM6020 and ODrive CANSimple, mixed on one bus, configured by can::SystemConfig joints.
// Freestanding, fixed size, no heap: everything is sized by N at compile time.
//
// Mapping (every family; docs/drives.md):
//   joint angle  = direction * (motor angle - zero_offset) / gear_ratio
//   joint rate   = direction * motor rate / gear_ratio
//   joint torque = direction * motor torque * gear_ratio    (so motor torque = direction * joint torque / gear_ratio)
//
// Who calls what: the backend (can_backend.hpp) feeds every received frame to handle() and
// calls send_commands() once per tick; the control loop calls read(), command_torque(),
// enable() and disable() through the JointDrives interface. command_torque() only stores the
// torques: the frames go out in send_commands(), so one tick produces one set of frames.
#pragma once

#include "../can_config.hpp"
#include "../interfaces.hpp"
#include "../protocols/gm6020.hpp"
#include "../protocols/mit.hpp"
#include "../protocols/odrive.hpp"
#include "common.hpp"

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::hal::drives {

/// What one joint's drive has shown, beyond its JointState.
struct JointCounters {
  protocols::RejectCounters rx;      ///< frames on this joint's IDs: accepted, refused by reason
  std::uint32_t torque_clamped = 0;  ///< commands clamped to min(max_torque, the driver's range)
  std::uint32_t torque_not_finite = 0;  ///< NaN or infinite torque commands (sent as 0)
  std::uint32_t timeouts = 0;        ///< transitions from fresh to stale (read() saw the timeout)
};

/// Map of the Damiao error nibble (third-party source, unverified) to DriveFault.
constexpr DriveFault damiao_fault(std::uint8_t nibble) {
  switch (nibble) {
    case 0x0: case 0x1: return DriveFault::none;  // disabled, enabled
    case 0x8: return DriveFault::over_voltage;
    case 0x9: return DriveFault::under_voltage;
    case 0xA: return DriveFault::over_current;
    case 0xB: case 0xC: return DriveFault::over_temperature;  // MOSFET, coil
    case 0xD: return DriveFault::communication;              // the motor's own CAN timeout
    default: return DriveFault::other;                       // 0xE overload, undefined values
  }
}

/// Map of the CubeMars MIT reply error code (byte 7 of the 8-byte reply; unverified, after
/// the AK-series manual's servo-mode list) to DriveFault.
constexpr DriveFault cubemars_fault(std::uint8_t code) {
  switch (code) {
    case 0: return DriveFault::none;
    case 1: return DriveFault::over_temperature;  // motor
    case 2: return DriveFault::over_current;
    case 3: return DriveFault::over_voltage;
    case 4: return DriveFault::under_voltage;
    case 5: return DriveFault::encoder;
    case 6: return DriveFault::over_temperature;  // MOSFET
    default: return DriveFault::other;            // 7 stall, undefined values
  }
}

template <typename S, int N> class CanJointDrives final : public JointDrives<S, N> {
  static_assert(N >= 1, "at least one joint");

 public:
  using Config = can::SystemConfig<S, N>;
  using JointConfig = can::JointDriveConfig<S>;

  /// The configuration is copied. When it is refused (config_error() != none) the drives send
  /// nothing, claim no frame and enable() returns false.
  CanJointDrives(CanBus& bus, const Clock& clock, const Config& config) : bus_(bus), clock_(clock) {
    for (std::size_t i = 0; i < kN; ++i) joints_[i].cfg = config.joints[i];
    error_ = validate(error_joint_);
  }
  CanJointDrives(const CanJointDrives&) = delete;
  CanJointDrives& operator=(const CanJointDrives&) = delete;

  ConfigError config_error() const { return error_; }
  /// The joint the configuration error is about (-1: none or not joint-specific).
  int config_error_joint() const { return error_joint_; }

  // ---- JointDrives -----------------------------------------------------------------------

  /// The last state of every joint. A joint whose last accepted reply is older than its
  /// timeout_ns (or that never replied) is valid = false with fault = communication; its other
  /// fields keep the last values received.
  void read(JointStates<S, N>& out) override {
    const TimeNs now = clock_.now_ns();
    for (std::size_t i = 0; i < kN; ++i) {
      Joint& j = joints_[i];
      out[i] = j.state;
      const bool fresh = j.received && elapsed_ns(j.state.timestamp_ns, now) <= j.cfg.timeout_ns;
      if (!fresh) {
        if (j.fresh_seen) count_up(j.counters.timeouts);
        j.fresh_seen = false;
        out[i].valid = false;
        out[i].fault = DriveFault::communication;
        out[i].fault_code = 0;
      } else {
        j.fresh_seen = true;
        out[i].valid = true;
      }
    }
  }

  /// Stores the torques [N m] for the next send_commands(). Non-finite entries become 0
  /// (counted); each is clamped to its joint's max_torque and its driver's range (counted).
  void command_torque(const VecN<S, N>& torque) override {
    for (std::size_t i = 0; i < kN; ++i) {
      Joint& j = joints_[i];
      S t = torque(static_cast<Eigen::Index>(i));
      if (!finite(t)) {
        count_up(j.counters.torque_not_finite);
        t = S(0);
      }
      const S limit = joint_torque_limit(j.cfg);
      if (t > limit || t < -limit) {
        count_up(j.counters.torque_clamped);
        t = t > limit ? limit : -limit;
      }
      j.torque_cmd = t;
    }
  }

  /// Sends the enable frames now: MIT FC (Damiao: FB first when its last reply reported an
  /// error), ODrive Set_Controller_Mode(torque, passthrough) + Set_Axis_State(CLOSED_LOOP);
  /// GM6020 has none (commands are gated). Commanded torques are reset to 0. Returns false when
  /// the configuration is refused or a frame could not be sent (bus-off, queue full): the
  /// drives are then left disabled. A drive's refusal shows later, in its replies (fault).
  bool enable() override {
    if (error_ != ConfigError::none) return false;
    bool ok = true;
    for (Joint& j : joints_) {
      j.torque_cmd = S(0);
      CanFrame f;
      switch (j.cfg.type) {
        case can::DriverType::mit:
          if (j.cfg.mit_variant == protocols::mit::Variant::damiao && j.mit_error >= 0x8) {
            protocols::mit::encode_special(j.cfg.mit_id, protocols::mit::Special::clear_error, f);
            ok = send(j, f) && ok;
          }
          protocols::mit::encode_special(j.cfg.mit_id, protocols::mit::Special::enter_motor_mode, f);
          ok = send(j, f) && ok;
          break;
        case can::DriverType::gm6020: break;
        case can::DriverType::odrive: {
          protocols::odrive::Message<S> m;
          m.node = j.cfg.odrive_node;
          m.cmd = protocols::odrive::Cmd::set_controller_mode;
          m.control_mode = static_cast<std::uint32_t>(protocols::odrive::ControlMode::torque);
          m.input_mode = protocols::odrive::kInputPassthrough;
          protocols::odrive::encode(m, f);
          ok = send(j, f) && ok;
          m.cmd = protocols::odrive::Cmd::set_axis_state;
          m.axis_requested_state = static_cast<std::uint32_t>(protocols::odrive::AxisState::closed_loop_control);
          protocols::odrive::encode(m, f);
          ok = send(j, f) && ok;
          break;
        }
      }
    }
    enabled_ = ok;
    if (!ok) disable();
    return ok;
  }

  /// Sends the disable frames now (MIT FD, ODrive Set_Axis_State(IDLE), a zero GM6020 group)
  /// and gates the commands: from now on send_commands() sends zero torque.
  void disable() override {
    enabled_ = false;
    for (Joint& j : joints_) j.torque_cmd = S(0);
    if (error_ != ConfigError::none) return;
    for (Joint& j : joints_) {
      CanFrame f;
      if (j.cfg.type == can::DriverType::mit) {
        protocols::mit::encode_special(j.cfg.mit_id, protocols::mit::Special::exit_motor_mode, f);
        send(j, f);
      } else if (j.cfg.type == can::DriverType::odrive) {
        protocols::odrive::Message<S> m;
        m.node = j.cfg.odrive_node;
        m.cmd = protocols::odrive::Cmd::set_axis_state;
        m.axis_requested_state = static_cast<std::uint32_t>(protocols::odrive::AxisState::idle);
        protocols::odrive::encode(m, f);
        send(j, f);
      }
    }
    send_gm6020_groups();
  }

  // ---- the backend's side ----------------------------------------------------------------

  /// Sends this tick's frames: per MIT joint one torque command (zero torque while disabled:
  /// a disabled MIT driver ignores it but replies, so its state stays readable); one frame per
  /// configured GM6020 group (zeros while disabled); per ODrive Set_Input_Torque while enabled,
  /// and the RTR request for its encoder estimates when odrive_request_interval_ns is due.
  /// Frames the bus refuses are counted (tx_counters()) and dropped.
  void send_commands(TimeNs now) {
    if (error_ != ConfigError::none) return;
    for (Joint& j : joints_) {
      CanFrame f;
      const S t_motor = motor_torque(j.cfg, enabled_ ? j.torque_cmd : S(0));
      if (j.cfg.type == can::DriverType::mit) {
        protocols::mit::Command<S> c;
        c.t_ff = t_motor;
        protocols::mit::encode_command(j.cfg.mit_id, c, j.cfg.mit_limits, f);
        send(j, f);
      } else if (j.cfg.type == can::DriverType::odrive) {
        protocols::odrive::Message<S> m;
        m.node = j.cfg.odrive_node;
        if (enabled_) {
          m.cmd = protocols::odrive::Cmd::set_input_torque;
          m.input_torque = t_motor;
          protocols::odrive::encode(m, f);
          send(j, f);
        }
        if (j.cfg.odrive_request_interval_ns > 0 &&
            (!j.requested || elapsed_ns(j.last_request_ns, now) >= j.cfg.odrive_request_interval_ns)) {
          m.cmd = protocols::odrive::Cmd::get_encoder_estimates;
          m.request = true;
          protocols::odrive::encode(m, f);
          send(j, f);
          j.requested = true;
          j.last_request_ns = now;
        }
      }
    }
    send_gm6020_groups();
  }

  /// Takes a received frame. Returns false when no joint claims its ID (the backend counts it
  /// as unrouted); true when a joint (or the MIT reply ID several share) claims it, whether it
  /// was accepted or refused (then counted in that joint's counters().rx, or in
  /// shared_counters() when it cannot be told which joint it is about).
  bool handle(const ReceivedFrame& rf) {
    if (error_ != ConfigError::none) return false;
    const CanFrame& f = rf.frame;
    if (f.extended) return false;  // every drive protocol here uses 11-bit IDs
    // MIT replies: several motors may share one reply ID (Ben Katz: 0), told apart by byte 0.
    std::size_t on_id = 0, first = kN;
    for (std::size_t i = 0; i < kN; ++i)
      if (joints_[i].cfg.type == can::DriverType::mit && joints_[i].cfg.mit_master_id == f.id) {
        if (first == kN) first = i;
        ++on_id;
      }
    if (on_id > 0) {
      const protocols::mit::Variant v = joints_[first].cfg.mit_variant;  // one variant per reply ID (validated)
      const int motor = protocols::mit::reply_motor_id(f, v);
      if (motor < 0) {
        const protocols::Reject r = mit_shape_reject(f, v);
        (on_id == 1 ? joints_[first].counters.rx : shared_).count(r);
        return true;
      }
      for (std::size_t i = first; i < kN; ++i) {
        Joint& j = joints_[i];
        if (j.cfg.type == can::DriverType::mit && j.cfg.mit_master_id == f.id && reply_byte(j.cfg) == motor) {
          handle_mit(j, rf);
          return true;
        }
      }
      (on_id == 1 ? joints_[first].counters.rx : shared_).count(protocols::Reject::unknown_node);
      return true;
    }
    for (Joint& j : joints_) {
      if (j.cfg.type == can::DriverType::gm6020 && f.id == gm6020_feedback_id(j.cfg)) {
        handle_gm6020(j, rf);
        return true;
      }
      if (j.cfg.type == can::DriverType::odrive && protocols::odrive::node_of(f.id) == j.cfg.odrive_node) {
        handle_odrive(j, rf);
        return true;
      }
    }
    return false;
  }

  // ---- what the runtime and the tests see -----------------------------------------------

  bool enabled() const { return enabled_; }
  const JointCounters& counters(std::size_t joint) const { return joints_[joint].counters; }
  /// Frames on an MIT reply ID shared by several motors that name none of them, or are too
  /// malformed to say.
  const protocols::RejectCounters& shared_counters() const { return shared_; }
  const TxCounters& tx_counters() const { return tx_; }
  const TxCounters& tx_counters(std::size_t joint) const { return joints_[joint].tx; }
  /// The last decoded state, as read() would give it fresh (no timeout applied).
  const JointState<S>& last_state(std::size_t joint) const { return joints_[joint].state; }
  /// ODrive: the last heartbeat's axis state (0 before the first), and whether one arrived.
  std::uint8_t odrive_axis_state(std::size_t joint) const { return joints_[joint].axis_state; }
  /// The last torque sent (or to be sent) to the joint's motor [N m, motor side].
  S motor_torque_command(std::size_t joint) const {
    return motor_torque(joints_[joint].cfg, enabled_ ? joints_[joint].torque_cmd : S(0));
  }
  /// GM6020 in voltage mode: the counts last computed for the joint's slot.
  std::int16_t gm6020_counts(std::size_t joint) const { return joints_[joint].gm_counts; }

  /// The joint torque limit: min(max_torque, the driver's own range seen through the gear).
  static S joint_torque_limit(const JointConfig& c) {
    S limit = c.max_torque;
    if (c.type == can::DriverType::mit) {
      const S range = c.mit_limits.t_max * c.gear_ratio;
      if (range < limit) limit = range;
    }
    return limit;
  }
  static S motor_torque(const JointConfig& c, S joint_torque) {
    const S t = c.direction * joint_torque / c.gear_ratio;
    return t == S(0) ? S(0) : t;  // never -0: a zero command is +0 on the wire
  }

 private:
  static constexpr std::size_t kN = static_cast<std::size_t>(N);
  static constexpr S kTwoPi = S(6.283185307179586476925286766559);

  /// What count_wraps keeps of a reading that wraps within one span.
  template <typename T> struct Wraps {
    bool have = false;     ///< a reading was taken
    T last{};              ///< the last reading, as sent
    std::int64_t spans = 0;  ///< whole spans turned past the range
  };

  struct Joint {
    JointConfig cfg{};
    JointState<S> state{};
    bool received = false;    ///< a reply with position was accepted
    bool fresh_seen = false;  ///< read() saw it fresh last time (for the timeout counter)
    S torque_cmd = S(0);      ///< joint side, clamped
    JointCounters counters{};
    TxCounters tx{};
    // MIT
    std::uint8_t mit_error = 0;
    Wraps<S> mit_position{};  ///< the reply's position as sent (within +-p_max), spans of 2 p_max
    // GM6020
    Wraps<std::uint16_t> gm_angle{};  ///< the rotor's 0..8191 counts, whole turns
    S gm_motor_velocity = S(0);  ///< [rad/s], for the back-EMF term
    bool gm_velocity_known = false;
    std::int16_t gm_counts = 0;
    // ODrive
    std::uint8_t axis_state = 0;
    std::uint32_t axis_error = 0;
    bool requested = false;
    TimeNs last_request_ns = 0;
  };

  bool send(Joint& j, const CanFrame& f) {
    const BusStatus s = j.tx.send(bus_, f);
    count_up(s == BusStatus::ok ? tx_.sent : tx_.failed[static_cast<std::size_t>(s) % kBusStatusCount]);
    return s == BusStatus::ok;
  }

  static int reply_byte(const JointConfig& c) {
    return c.mit_variant == protocols::mit::Variant::damiao ? (c.mit_id & 0x0F) : (c.mit_id & 0xFF);
  }
  static std::uint32_t gm6020_feedback_id(const JointConfig& c) {
    return static_cast<std::uint32_t>(protocols::gm6020::kFeedbackBase + c.gm6020_id);
  }
  static protocols::Reject mit_shape_reject(const CanFrame& f, protocols::mit::Variant v) {
    const protocols::Reject r = protocols::mit::check_classic_standard(f);
    if (r != protocols::Reject::none) return r;
    return protocols::mit::reply_length_ok(v, f.len) ? protocols::Reject::none : protocols::Reject::wrong_length;
  }

  /// Motor-side values into the joint's state: direction, zero offset and gear applied.
  void set_motion(Joint& j, S motor_angle, S motor_rate, TimeNs t) {
    const JointConfig& c = j.cfg;
    j.state.position = c.direction * (motor_angle - c.zero_offset) / c.gear_ratio;
    j.state.velocity = c.direction * motor_rate / c.gear_ratio;
    j.state.timestamp_ns = t;
    j.received = true;
  }
  S joint_torque_of_motor(const JointConfig& c, S motor_torque_value) const {
    return c.direction * motor_torque_value * c.gear_ratio;
  }

  void handle_mit(Joint& j, const ReceivedFrame& rf) {
    protocols::mit::Reply<S> r;
    if (j.counters.rx.count(protocols::mit::decode_reply(rf.frame, j.cfg.mit_variant, j.cfg.mit_limits, r)) !=
        protocols::Reject::none)
      return;
    set_motion(j, mit_unwrap(j, r.position), r.velocity, rf.timestamp_ns);
    j.state.torque = joint_torque_of_motor(j.cfg, r.torque);
    if (r.has_temperature) {
      const std::int16_t t = r.temperature_rotor > r.temperature_mos ? r.temperature_rotor : r.temperature_mos;
      j.state.temperature = S(t);
    }
    j.mit_error = r.error;
    if (j.cfg.mit_variant == protocols::mit::Variant::damiao) {
      j.state.fault = damiao_fault(r.error);
      j.state.fault_code = j.state.fault == DriveFault::none ? 0u : r.error;
    } else if (j.cfg.mit_variant == protocols::mit::Variant::cubemars && r.has_temperature) {
      j.state.fault = cubemars_fault(r.error);
      j.state.fault_code = r.error;
    } else {
      j.state.fault = DriveFault::none;
      j.state.fault_code = 0;
    }
  }

  /// x rounded to the nearest whole number (no libm on the MCU); 0 beyond +-1e9, where a zero
  /// offset that far off has no nearest turn to speak of.
  static std::int64_t nearest_whole(S x) {
    if (!(x < S(1e9) && x > S(-1e9))) return 0;
    return std::int64_t(x >= S(0) ? x + S(0.5) : x - S(0.5));
  }

  /// The whole spans a reading that wraps within one span has turned (the GM6020's rotor
  /// counts, the MIT reply's position): a step of more than half the span between two readings
  /// is a wrap, the spans kept as an integer so float keeps its resolution. The first reading is
  /// put in the span nearest the zero offset: first_spans is (zero offset - reading) / span.
  template <typename T> static std::int64_t count_wraps(Wraps<T>& w, T reading, T half_span, S first_spans) {
    if (w.have) {
      const auto step = reading - w.last;  // (a count: promoted to int)
      if (step > half_span) --w.spans;
      if (step < -half_span) ++w.spans;
    } else {
      w.spans = nearest_whole(first_spans);
    }
    w.have = true;
    w.last = reading;
    return w.spans;
  }

  /// The motor angle of an MIT reply: the 16-bit position holds +-p_max only, so a motor that
  /// turns past the range reappears at its other end (a continuous joint, or gear_ratio * joint
  /// range above 2 p_max). Unwrapped by count_wraps (valid below p_max per reply interval:
  /// 12 500 rad/s at 1 kHz for the listed motors); the first reply goes in the span nearest the
  /// zero offset (for a zero offset within the range: the reply as sent), as the GM6020's does.
  S mit_unwrap(Joint& j, S p) {
    const S span = S(2) * j.cfg.mit_limits.p_max;
    return S(count_wraps(j.mit_position, p, j.cfg.mit_limits.p_max, (j.cfg.zero_offset - p) / span)) * span + p;
  }

  void handle_gm6020(Joint& j, const ReceivedFrame& rf) {
    protocols::gm6020::Message<S> m;
    protocols::Reject r = protocols::gm6020::decode(rf.frame, m);
    if (r == protocols::Reject::none && m.kind != protocols::gm6020::Message<S>::Kind::feedback)
      r = protocols::Reject::unknown_id;  // not on a feedback ID; kept for safety
    if (j.counters.rx.count(r) != protocols::Reject::none) return;
    const protocols::gm6020::Feedback<S>& fb = m.feedback;
    // Unwrap (count_wraps): the rotor angle is 0..8191 per turn; a step of more than half a turn
    // between two feedbacks is taken as a wrap (valid below 30 000 rpm at 1 kHz feedback). The
    // first feedback: the whole turns that put the rotor nearest its zero offset. A
    // single-turn encoder cannot tell more; a gimbal powers up within half a motor turn of
    // home (else a joint resting at -0.1 deg would read 359.9 deg and trip its limit).
    constexpr auto kHalfTurn = static_cast<std::uint16_t>(protocols::gm6020::kAngleCounts / 2);
    const std::int64_t turns = count_wraps(j.gm_angle, fb.angle_raw, kHalfTurn, (j.cfg.zero_offset - fb.angle) / kTwoPi);
    // Whole turns and the count within the turn apart, so float keeps its resolution near 0.
    const S motor_angle = S(turns) * kTwoPi + fb.angle;
    set_motion(j, motor_angle, fb.velocity, rf.timestamp_ns);
    j.gm_motor_velocity = fb.velocity;
    j.gm_velocity_known = true;
    const S amps = S(fb.torque_current) * j.cfg.gm6020_amps_per_count;
    j.state.torque = joint_torque_of_motor(j.cfg, amps * j.cfg.torque_constant);
    j.state.temperature = S(fb.temperature);
    j.state.fault = DriveFault::none;
    j.state.fault_code = 0;
  }

  void handle_odrive(Joint& j, const ReceivedFrame& rf) {
    using protocols::Reject;
    using protocols::odrive::Cmd;
    protocols::odrive::Message<S> m;
    Reject r = protocols::odrive::decode(rf.frame, m);
    // A request (RTR) or a Set_ command on the node's IDs comes from another master (we never
    // receive our own frames): not a reply, refused.
    if (r == Reject::none && m.request) r = Reject::remote_frame;
    if (r == Reject::none && m.cmd != Cmd::heartbeat && m.cmd != Cmd::get_encoder_estimates &&
        m.cmd != Cmd::get_temperature && m.cmd != Cmd::get_error)
      r = Reject::unknown_id;
    // Finite floats can still overflow S on the way to radians (float: above about 5e37 turns).
    const S angle = m.pos_estimate * kTwoPi, rate = m.vel_estimate * kTwoPi;
    if (r == Reject::none && m.cmd == Cmd::get_encoder_estimates && !(finite(angle) && finite(rate)))
      r = Reject::out_of_range;
    if (j.counters.rx.count(r) != Reject::none) return;
    switch (m.cmd) {
      case Cmd::heartbeat:
        j.axis_error = m.axis_error;
        j.axis_state = m.axis_state;
        j.state.fault = m.axis_error != 0 ? DriveFault::other : DriveFault::none;  // bit meanings: firmware-specific
        j.state.fault_code = m.axis_error;
        break;
      case Cmd::get_encoder_estimates:
        set_motion(j, angle, rate, rf.timestamp_ns);
        // No torque feedback in CANSimple's cyclic set: the state carries the command (estimate).
        j.state.torque = enabled_ ? j.torque_cmd : S(0);
        break;
      case Cmd::get_temperature: j.state.temperature = m.motor_temperature; break;
      default: break;  // Get_Error: the heartbeat's axis error already says enough
    }
  }

  /// One frame per GM6020 group that has a configured motor; each slot carries its motor's
  /// current or voltage counts (zeros while disabled), slots of unconfigured motors 0.
  void send_gm6020_groups() {
    using protocols::gm6020::GroupCommand;
    using protocols::gm6020::Mode;
    for (int group = 0; group < 2; ++group) {
      GroupCommand g;
      g.first_motor = group == 0 ? 1 : 5;
      Joint* owner = nullptr;
      for (Joint& j : joints_) {
        if (j.cfg.type != can::DriverType::gm6020) continue;
        const int id = j.cfg.gm6020_id;
        if ((id <= 4) != (group == 0)) continue;
        g.mode = j.cfg.gm6020_mode == can::Gm6020Mode::voltage ? Mode::voltage : Mode::current;
        j.gm_counts = gm6020_counts_for(j);
        g.value[static_cast<std::size_t>(id - g.first_motor)] = j.gm_counts;
        if (owner == nullptr) owner = &j;
      }
      if (owner == nullptr) continue;
      CanFrame f;
      protocols::gm6020::encode_group(g, f);
      send(*owner, f);
    }
  }

  /// Counts of one GM6020 slot. Current mode: I / amps_per_count. Voltage mode: the motor's
  /// steady-state model V = R I + back_emf * omega_motor (omega from the last fresh feedback,
  /// 0 without one), / volts_per_count. Clamped to the mode's limit (counted).
  std::int16_t gm6020_counts_for(Joint& j) {
    if (!enabled_) return 0;
    const JointConfig& c = j.cfg;
    const S current = motor_torque(c, j.torque_cmd) / c.torque_constant;
    S counts;
    if (c.gm6020_mode == can::Gm6020Mode::current) {
      counts = current / c.gm6020_amps_per_count;
    } else {
      const bool fresh = j.gm_velocity_known && elapsed_ns(j.state.timestamp_ns, clock_.now_ns()) <= c.timeout_ns;
      const S omega = fresh ? j.gm_motor_velocity : S(0);
      counts = (c.resistance * current + c.back_emf * omega) / c.gm6020_volts_per_count;
    }
    const S limit = S(c.gm6020_mode == can::Gm6020Mode::current ? protocols::gm6020::kCurrentLimit
                                                                : protocols::gm6020::kVoltageLimit);
    if (!finite(counts)) counts = S(0);
    if (counts > limit || counts < -limit) {
      count_up(j.counters.torque_clamped);
      counts = counts > limit ? limit : -limit;
    }
    const S rounded = counts < S(0) ? counts - S(0.5) : counts + S(0.5);
    return static_cast<std::int16_t>(rounded);  // |rounded| <= limit + 0.5 < 32768
  }

  // ---- configuration -------------------------------------------------------------------

  static bool positive(S x) { return finite(x) && x > S(0); }

  /// True when joint b receives or sends on id.
  static bool uses_id(const JointConfig& b, std::uint32_t id) {
    switch (b.type) {
      case can::DriverType::mit: return id == b.mit_id || id == b.mit_master_id;
      case can::DriverType::gm6020:
        return id == gm6020_feedback_id(b) || id == protocols::gm6020::kVoltage1to4 || id == protocols::gm6020::kVoltage5to7 ||
               id == protocols::gm6020::kCurrent1to4 || id == protocols::gm6020::kCurrent5to7;
      case can::DriverType::odrive: return id <= kMaxStandardId && protocols::odrive::node_of(id) == b.odrive_node;
    }
    return false;
  }
  /// True when a frame a receives could be taken for one b sends or receives.
  static bool collides(const JointConfig& a, const JointConfig& b) {
    switch (a.type) {
      case can::DriverType::mit: return uses_id(b, a.mit_master_id) || uses_id(b, a.mit_id);
      case can::DriverType::gm6020: return uses_id(b, gm6020_feedback_id(a));
      case can::DriverType::odrive:
        for (std::uint32_t cmd = 0; cmd < 32; ++cmd)
          if (uses_id(b, std::uint32_t(a.odrive_node) << 5 | cmd)) return true;
        return false;
    }
    return false;
  }

  ConfigError validate(int& which) const {
    which = -1;
    protocols::mit::Bus<S, kN> mit_bus;
    for (std::size_t i = 0; i < kN; ++i) {
      const JointConfig& c = joints_[i].cfg;
      which = static_cast<int>(i);
      if (c.direction != S(1) && c.direction != S(-1)) return ConfigError::bad_direction;
      if (!positive(c.gear_ratio)) return ConfigError::bad_gear_ratio;
      if (!positive(c.torque_constant)) return ConfigError::bad_torque_constant;
      if (!finite(c.max_torque) || c.max_torque < S(0)) return ConfigError::bad_max_torque;
      if (!finite(c.zero_offset)) return ConfigError::bad_zero_offset;
      if (c.timeout_ns <= 0) return ConfigError::bad_timeout;
      switch (c.type) {
        case can::DriverType::mit: {
          const protocols::mit::Limits<S>& l = c.mit_limits;
          if (!positive(l.p_max) || !positive(l.v_max) || !positive(l.t_max) || !positive(l.kp_max) || !positive(l.kd_max))
            return ConfigError::bad_mit_limits;
          if (c.mit_id == 0 || c.mit_id > kMaxStandardId || c.mit_master_id > kMaxStandardId || c.mit_id == c.mit_master_id)
            return ConfigError::bad_mit_id;
          if (!mit_bus.add({c.mit_id, c.mit_master_id, c.mit_variant, c.mit_limits})) return ConfigError::mit_ambiguous;
          break;
        }
        case can::DriverType::gm6020:
          if (c.gm6020_id < 1 || c.gm6020_id > protocols::gm6020::kMaxMotors) return ConfigError::bad_gm6020_id;
          if (!positive(c.gm6020_volts_per_count) || !positive(c.gm6020_amps_per_count) || !finite(c.resistance) ||
              c.resistance < S(0) || !finite(c.back_emf) || c.back_emf < S(0))
            return ConfigError::bad_gm6020_constants;
          for (std::size_t k = 0; k < i; ++k) {
            const JointConfig& o = joints_[k].cfg;
            if (o.type != can::DriverType::gm6020) continue;
            if (o.gm6020_id == c.gm6020_id) return ConfigError::gm6020_duplicate;
            if ((o.gm6020_id <= 4) == (c.gm6020_id <= 4) && o.gm6020_mode != c.gm6020_mode)
              return ConfigError::gm6020_mixed_group;
          }
          break;
        case can::DriverType::odrive:
          if (c.odrive_node > protocols::odrive::kMaxNode) return ConfigError::bad_odrive_node;
          if (c.odrive_request_interval_ns < 0) return ConfigError::bad_interval;
          for (std::size_t k = 0; k < i; ++k)
            if (joints_[k].cfg.type == can::DriverType::odrive && joints_[k].cfg.odrive_node == c.odrive_node)
              return ConfigError::odrive_duplicate;
          break;
      }
    }
    for (std::size_t i = 0; i < kN; ++i)
      for (std::size_t k = 0; k < kN; ++k) {
        const JointConfig& a = joints_[i].cfg;
        const JointConfig& b = joints_[k].cfg;
        if (i == k || a.type == b.type) continue;  // within a family: checked above
        which = static_cast<int>(i);
        if (collides(a, b)) return ConfigError::id_collision;
      }
    which = -1;
    return ConfigError::none;
  }

  CanBus& bus_;
  const Clock& clock_;
  std::array<Joint, kN> joints_{};
  ConfigError error_ = ConfigError::none;
  int error_joint_ = -1;
  bool enabled_ = false;
  protocols::RejectCounters shared_{};
  TxCounters tx_{};
};

}  // namespace gimbal::hal::drives
