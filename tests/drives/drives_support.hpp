// Shared by the hal/drives suites: a manual clock, the loopback network with our backend and a
// peer node that speaks like the real devices (frames made with the codecs of hal/protocols/),
// the mixed reference configuration, per-scalar tolerances.
#pragma once

#include "drives/can_backend.hpp"
#include "loopback_bus.hpp"
#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"
#include "protocols/gm6020.hpp"
#include "protocols/mit.hpp"
#include "protocols/odrive.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <vector>

namespace drives_test {

using namespace gimbal;
using hal::CanFrame;
using hal::TimeNs;
namespace dc = protocols::dronecan;
namespace mit = protocols::mit;
namespace gm = protocols::gm6020;
namespace od = protocols::odrive;

constexpr double kPi = 3.14159265358979323846;

struct ManualClock final : hal::Clock {
  TimeNs t = 1'000'000'000;  // not 0: a zero timestamp must not look like "never"
  TimeNs now_ns() const override { return t; }
  void advance_ms(double ms) { t += static_cast<TimeNs>(ms * 1e6); }
};

/// Relative tolerance of arithmetic on exact inputs: a few ulps of S.
template <typename S> constexpr double tight() { return sizeof(S) == sizeof(float) ? 4e-6 : 1e-13; }

using Net = hal::LoopbackNetwork<4, 256, 16>;

/// The reference system: joint 1 a Damiao DM4310 (MIT id 1, replies on 0x11), direction -1,
/// gear 2, zero offset 0.3 rad; joint 2 a GM6020 (id 2, voltage mode), gear 1.5, offset 1 rad;
/// joint 3 an ODrive (node 3), gear 4, direction -1. IMU node 10, command source 5.
template <typename S> hal::can::SystemConfig<S, 3> reference_config() {
  hal::can::SystemConfig<S, 3> c;
  auto& j1 = c.joints[0];
  j1.type = hal::can::DriverType::mit;
  j1.mit_id = 1;
  j1.mit_master_id = 0x11;
  j1.mit_variant = mit::Variant::damiao;
  j1.mit_limits = mit::dm4310_24v<S>();
  j1.direction = S(-1);
  j1.gear_ratio = S(2);
  j1.zero_offset = S(0.3);
  j1.max_torque = S(5);
  auto& j2 = c.joints[1];
  j2.type = hal::can::DriverType::gm6020;
  j2.gm6020_id = 2;
  j2.gear_ratio = S(1.5);
  j2.zero_offset = S(1);
  j2.max_torque = S(3);
  auto& j3 = c.joints[2];
  j3.type = hal::can::DriverType::odrive;
  j3.odrive_node = 3;
  j3.gear_ratio = S(4);
  j3.direction = S(-1);
  j3.max_torque = S(4);
  c.imu.node_id = 10;
  c.commands.enabled = true;
  c.commands.gimbal_id = 0;
  c.commands.sources = {5};
  c.commands.source_count = 1;
  return c;
}

/// Our backend on one node of an in-process bus, a peer on another.
template <typename S, int N = 3> struct Rig {
  using Backend = hal::drives::CanBackend<S, N>;
  explicit Rig(const hal::can::SystemConfig<S, N>& config, bool fd = false,
               typename Backend::Options options = typename Backend::Options{})
      : net(&clock), ours(net.attach(fd)), peer(net.attach(fd)), backend(*ours, clock, config, options) {}

  ManualClock clock;
  Net net;
  Net::Node* ours;
  Net::Node* peer;
  Backend backend;

  /// Everything the backend sent since the last call, oldest first.
  std::vector<CanFrame> sent() {
    std::vector<CanFrame> out;
    hal::ReceivedFrame rf;
    while (peer->receive(rf, 0) == hal::BusStatus::ok) out.push_back(rf.frame);
    return out;
  }
  void peer_send(const CanFrame& f) { ASSERT_EQ(peer->send(f), hal::BusStatus::ok); }
  void poll() { backend.poll(clock.t); }
  hal::JointStates<S, N> states() {
    hal::JointStates<S, N> s;
    backend.drives().read(s);
    return s;
  }
};

inline std::vector<std::uint8_t> bytes_of(const CanFrame& f) { return {f.data.begin(), f.data.begin() + f.len}; }

inline CanFrame raw_frame(std::uint32_t id, std::vector<std::uint8_t> data, bool extended = false) {
  CanFrame f;
  f.id = id;
  f.extended = extended;
  f.len = static_cast<std::uint8_t>(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) f.data[i] = data[i];
  return f;
}

// ---- what the devices send ---------------------------------------------------------------

template <typename S>
CanFrame damiao_reply(S p, S v, S t, std::uint8_t error = 1, std::uint8_t t_mos = 30, std::uint8_t t_rotor = 35) {
  mit::Reply<S> r;
  r.motor_id = 1;
  r.position = p;
  r.velocity = v;
  r.torque = t;
  r.error = error;
  r.has_temperature = true;
  r.temperature_mos = t_mos;
  r.temperature_rotor = t_rotor;
  CanFrame f;
  mit::encode_reply<S>(0x11, mit::Variant::damiao, r, mit::dm4310_24v<S>(), f);
  return f;
}

template <typename S>
CanFrame gm6020_feedback(int id, std::uint16_t angle, std::int16_t rpm, std::int16_t current = 0, std::uint8_t temp = 40) {
  gm::Feedback<S> fb;
  fb.motor_id = id;
  fb.angle_raw = angle;
  fb.speed_rpm = rpm;
  fb.torque_current = current;
  fb.temperature = temp;
  CanFrame f;
  gm::encode_feedback(fb, f);
  return f;
}

template <typename S> CanFrame odrive_estimates(int node, S pos_turns, S vel_turns) {
  od::Message<S> m;
  m.node = node;
  m.cmd = od::Cmd::get_encoder_estimates;
  m.pos_estimate = pos_turns;
  m.vel_estimate = vel_turns;
  CanFrame f;
  od::encode(m, f);
  return f;
}

inline CanFrame odrive_heartbeat(int node, std::uint32_t axis_error, std::uint8_t axis_state) {
  od::Message<float> m;
  m.node = node;
  m.cmd = od::Cmd::heartbeat;
  m.axis_error = axis_error;
  m.axis_state = axis_state;
  CanFrame f;
  od::encode(m, f);
  return f;
}

/// The frames of one RawIMU transfer from node `source` (classic with TAO, or CAN FD).
template <typename S>
std::vector<CanFrame> raw_imu_frames(std::uint8_t source, std::uint8_t tid, const std::array<S, 3>& gyro,
                                     const std::array<S, 3>& accel, bool fd = false, std::uint64_t node_us = 123456,
                                     S interval = S(0), const std::array<S, 3>& gyro_mean = {},
                                     const std::array<S, 3>& accel_mean = {}) {
  dc::RawImu<S> m;
  m.timestamp_usec = node_us;
  m.integration_interval = interval;  // 0: no integrals (CanImu takes the latest sample)
  m.rate_gyro_latest = gyro;
  m.accelerometer_latest = accel;
  for (std::size_t i = 0; i < 3; ++i) {
    m.rate_gyro_integral[i] = gyro_mean[i] * interval;
    m.accelerometer_integral[i] = accel_mean[i] * interval;
  }
  std::uint8_t payload[160];
  const std::size_t n = dc::encode_raw_imu(m, !fd, payload, sizeof payload);
  std::vector<CanFrame> frames(16);
  frames.resize(dc::encode_transfer(16, dc::kRawImu, source, tid, payload, n, fd, frames.data(), frames.size()));
  return frames;
}

template <typename S>
std::vector<CanFrame> angular_command_frames(std::uint8_t source, std::uint8_t tid, std::uint8_t gimbal_id, std::uint8_t mode,
                                             const std::array<S, 4>& q_xyzw, bool fd = false) {
  dc::AngularCommand<S> m;
  m.gimbal_id = gimbal_id;
  m.command_mode = mode;
  m.quaternion_xyzw = q_xyzw;
  std::uint8_t payload[16];
  const std::size_t n = dc::encode_angular_command(m, payload, sizeof payload);
  std::vector<CanFrame> frames(4);
  frames.resize(dc::encode_transfer(16, dc::kAngularCommand, source, tid, payload, n, fd, frames.data(), frames.size()));
  return frames;
}

}  // namespace drives_test
