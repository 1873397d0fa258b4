// The emulated CAN devices (sim/emulated/) on a LoopbackNetwork: a test peer speaks to them with
// the codecs of hal/protocols/ and checks what comes back bit for bit against the codecs'
// encoders fed with the plant's state through the mapping of hal/can_config.hpp (written out
// here independently), the quantisation bounds of the round trips, the state machines,
// schedules, timeouts, faults, garbage, and that a step allocates nothing. double, N = 3 only.
#include "../support/alloc_hook.hpp"  // first: replaces operator new, hooks malloc

#include "hal/loopback_bus.hpp"
#include "host/urdf_model.hpp"
#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"
#include "protocols/gm6020.hpp"
#include "protocols/mit.hpp"
#include "protocols/odrive.hpp"
#include "sim/emulated/gimbal.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace {

using namespace gimbal;
using hal::CanFrame;
using hal::TimeNs;
namespace mit = protocols::mit;
namespace gm = protocols::gm6020;
namespace od = protocols::odrive;
namespace dc = protocols::dronecan;
using Plant = sim::PlantSimulation<double, 3>;
using Gimbal = sim::emulated::EmulatedGimbal<double, 3>;
using Config = hal::can::SystemConfig<double, 3>;
using Vec = hal::VecN<double, 3>;

constexpr double kTwoPi = 6.283185307179586476925;
constexpr TimeNs kMs = 1'000'000;

const Model<double, 3>& gimbal_model() {
  static const Model<double, 3> m =
      host::load_urdf_file(std::string(GIMBAL_SOURCE_DIR) + "/sim/models/gimbal_yrp.urdf").model<3>();
  return m;
}

/// Fixed level base, ideal sensors and motors, no end stops, no torque clamp below 100 N m.
sim::PlantConfig<double, 3> quiet_plant() {
  sim::PlantConfig<double, 3> c;
  c.imu.gyro_noise_density = c.imu.accel_noise_density = 0;
  c.imu.gyro_bias_sigma = c.imu.accel_bias_sigma = 0;
  c.imu.gyro_lsb = c.imu.accel_lsb = 0;
  c.encoder.counts_per_rev = 0;
  c.hard_stop.enabled = false;
  for (auto& m : c.motor) m.torque_limit = 100;
  return c;
}

/// Joint 1 MIT (variant v), joint 2 GM6020 id 6 (group 0x2FF, slot 1), joint 3 ODrive node 3;
/// every joint with a direction, a zero offset and a gear ratio.
Config mixed_config(mit::Variant v = mit::Variant::damiao, bool fd = false) {
  Config c;
  c.bus.fd = fd;
  auto& j0 = c.joints[0];
  j0.type = hal::can::DriverType::mit;
  j0.mit_id = 1;
  j0.mit_master_id = v == mit::Variant::ben_katz ? 0 : 0x11;
  j0.mit_variant = v;
  j0.mit_limits = mit::dm4310_24v<double>();
  j0.direction = -1;
  j0.zero_offset = 0.3;
  j0.gear_ratio = 2;
  auto& j1 = c.joints[1];
  j1.type = hal::can::DriverType::gm6020;
  j1.gm6020_id = 6;
  j1.direction = -1;
  j1.zero_offset = 1.0;
  j1.gear_ratio = 1.5;
  auto& j2 = c.joints[2];
  j2.type = hal::can::DriverType::odrive;
  j2.odrive_node = 3;
  j2.odrive_encoder_rate_hz = 100;  // the ODrive's defaults: encoder estimates 10 ms, heartbeat 100 ms
  j2.odrive_heartbeat_rate_hz = 10;
  j2.direction = 1;
  j2.zero_offset = -0.5;
  j2.gear_ratio = 3;
  c.imu.node_id = 42;
  return c;
}

/// The network, the plant, the emulated gimbal on one node and the test peer on another.
struct Rig {
  explicit Rig(const Config& c, const sim::emulated::GimbalOptions<double>& o = {},
               const sim::PlantConfig<double, 3>& pc = quiet_plant(), const Vec& q0 = Vec(0.1, -0.2, 0.3),
               const Vec& qd0 = Vec(0.5, -0.7, 0.9))
      : config(c), plant(std::make_unique<Plant>(gimbal_model(), pc)) {
    plant->reset(q0, qd0);
    emu_node = net.attach(c.bus.fd);
    peer = net.attach(c.bus.fd);
    gimbal = std::make_unique<Gimbal>(c, *plant, *emu_node, o);
  }
  void send(const CanFrame& f) { ASSERT_EQ(peer->send(f), hal::BusStatus::ok); }
  std::vector<CanFrame> drain() {
    std::vector<CanFrame> out;
    hal::ReceivedFrame rf;
    while (peer->receive(rf, 0) == hal::BusStatus::ok) out.push_back(rf.frame);
    return out;
  }
  std::vector<CanFrame> drain_id(std::uint32_t id, bool extended = false) {
    std::vector<CanFrame> out;
    for (const CanFrame& f : drain())
      if (f.id == id && f.extended == extended) out.push_back(f);
    return out;
  }
  void step(TimeNs t) { gimbal->step(t); }
  TimeNs now() const { return plant->now_ns(); }
  TimeNs sub() const { return gimbal->substep_ns(); }

  Config config;
  hal::LoopbackNetwork<4, 2048> net;
  hal::LoopbackNetwork<4, 2048>::Node* emu_node = nullptr;
  hal::LoopbackNetwork<4, 2048>::Node* peer = nullptr;
  std::unique_ptr<Plant> plant;
  std::unique_ptr<Gimbal> gimbal;
};

std::unique_ptr<Rig> make_rig(const Config& c = mixed_config(), const sim::emulated::GimbalOptions<double>& o = {},
                              const sim::PlantConfig<double, 3>& pc = quiet_plant()) {
  return std::make_unique<Rig>(c, o, pc);
}

CanFrame special(std::uint16_t id, mit::Special s) {
  CanFrame f;
  mit::encode_special(id, s, f);
  return f;
}
CanFrame mit_command(std::uint16_t id, const mit::Command<double>& c) {
  CanFrame f;
  EXPECT_NE(mit::encode_command(id, c, mit::dm4310_24v<double>(), f), mit::EncodeStatus::not_finite);
  return f;
}
CanFrame odrive_frame(int node, od::Cmd cmd, std::uint32_t a = 0, std::uint32_t b = 0, double torque = 0, bool rtr = false) {
  od::Message<double> m;
  m.node = node;
  m.cmd = cmd;
  m.request = rtr;
  m.axis_requested_state = a;
  m.control_mode = a;
  m.input_mode = b;
  m.input_torque = torque;
  CanFrame f;
  EXPECT_TRUE(od::encode(m, f));
  return f;
}

void expect_same_frame(const CanFrame& a, const CanFrame& b) {
  EXPECT_EQ(a.id, b.id);
  EXPECT_EQ(a.extended, b.extended);
  EXPECT_EQ(a.fd, b.fd);
  EXPECT_EQ(a.rtr, b.rtr);
  ASSERT_EQ(a.len, b.len);
  for (std::size_t i = 0; i < a.len; ++i) EXPECT_EQ(a.data[i], b.data[i]) << "byte " << i;
}

// The mapping of hal/can_config.hpp, written out: motor angle = zero + dir gear q,
// motor rate = dir gear qd, motor torque = joint torque dir / gear.
double motor_angle(const hal::can::JointDriveConfig<double>& j, double q) { return j.zero_offset + j.direction * j.gear_ratio * q; }
double motor_rate(const hal::can::JointDriveConfig<double>& j, double qd) { return j.direction * j.gear_ratio * qd; }
double motor_torque_of(const hal::can::JointDriveConfig<double>& j, double tau) { return tau * j.direction / j.gear_ratio; }

// ---- MIT ------------------------------------------------------------------------------------

// Known plant state -> the reply frame of every variant equals mit::encode_reply of the mapped
// state, bit for bit (no plant step: the reply to FC at t = 0 carries the reset state).
TEST(EmulatedMit, ReplyIsTheCodecsFrameOfTheMappedPlantState) {
  for (const mit::Variant v : {mit::Variant::ben_katz, mit::Variant::cubemars, mit::Variant::damiao}) {
    SCOPED_TRACE(int(v));
    auto r = make_rig(mixed_config(v));
    const auto& j = r->config.joints[0];
    r->send(special(1, mit::Special::enter_motor_mode));
    r->step(0);
    const auto frames = r->drain_id(j.mit_master_id);
    ASSERT_EQ(frames.size(), 1u);
    mit::Reply<double> e;
    e.motor_id = 1;
    e.position = motor_angle(j, 0.1);
    e.velocity = motor_rate(j, 0.5);
    e.torque = 0;
    if (v == mit::Variant::damiao) {
      e.error = 1;  // enabled
      e.has_temperature = true;
      e.temperature_mos = e.temperature_rotor = 40;
    } else if (v == mit::Variant::cubemars) {
      e.has_temperature = true;
      e.temperature_mos = 40;
    } else {
      e.has_vbus = true;
      e.vbus_raw = 24;
    }
    CanFrame expected;
    ASSERT_EQ(mit::encode_reply(j.mit_master_id, v, e, j.mit_limits, expected), mit::EncodeStatus::ok);
    expect_same_frame(frames[0], expected);
    EXPECT_EQ(frames[0].len, v == mit::Variant::ben_katz ? 7 : 8);
  }
}

// The torque law: t_ff + kp (p_des - p) + kd (v_des - v) on the motor side, with the command's
// decoded (quantised) values, clamped to +-t_max, becomes the plant's joint torque command
// dir * gear * tau_m. Zero outside motor mode.
TEST(EmulatedMit, AppliesTheMitLawThroughTheMapping) {
  auto r = make_rig();
  const auto& j = r->config.joints[0];
  const mit::Command<double> c{0.4, -1.0, 3.0, 0.2, 0.5};
  r->send(mit_command(1, c));  // before FC: not in motor mode
  r->step(r->sub());
  EXPECT_EQ(r->plant->command()(0), 0.0);
  r->drain();

  r->send(special(1, mit::Special::enter_motor_mode));
  r->send(mit_command(1, c));
  const double p = motor_angle(j, r->plant->q()(0)), v = motor_rate(j, r->plant->qd()(0));
  r->step(r->now() + r->sub());
  mit::Command<double> q;
  mit::Special sp;
  ASSERT_EQ(mit::decode_command(mit_command(1, c), j.mit_limits, q, sp), protocols::Reject::none);
  const double tau_m = q.t_ff + q.kp * (q.p_des - p) + q.kd * (q.v_des - v);
  ASSERT_LT(std::abs(tau_m), j.mit_limits.t_max);
  EXPECT_NEAR(r->plant->command()(0), j.direction * j.gear_ratio * tau_m, 1e-12);
  EXPECT_EQ(r->drain_id(j.mit_master_id).size(), 2u);  // one reply per frame received

  // Saturation at t_max: a large position error.
  r->send(mit_command(1, {12.0, 0, 400, 0, 0}));
  r->step(r->now() + r->sub());
  EXPECT_NEAR(r->plant->command()(0), j.direction * j.gear_ratio * j.mit_limits.t_max, 1e-12);

  // FD: exit motor mode, torque 0.
  r->send(special(1, mit::Special::exit_motor_mode));
  r->step(r->now() + r->sub());
  EXPECT_EQ(r->plant->command()(0), 0.0);
  EXPECT_FALSE(r->gimbal->joint(0).mit.motor_mode());
}

// Round trip joint state -> reply frame -> mit::decode_reply -> inverse mapping, over 300 random
// states of position, rate and torque. Bounds per scalar (the codec truncates, so the error of
// a motor quantity is below one step, and the mapping divides angle and rate steps by the gear
// ratio and multiplies the torque step by it):
//   position |dq|   <= (2 p_max / 65535) / gear = 1.9e-4 rad
//   rate     |dqd|  <= (2 v_max / 4095) / gear  = 7.3e-3 rad/s
//   torque   |dtau| <= (2 t_max / 4095) * gear  = 9.8e-3 N m
TEST(EmulatedMit, MappingRoundTripWithinQuantisation) {
  // Sub-steps of 125 us: the random rates, up to 10 rad/s under a random PD torque, stay inside
  // the codec's rate range (v_max / gear) until the reply at the sub-step's end.
  sim::emulated::GimbalOptions<double> o;
  o.max_substep_ns = 125'000;
  auto r = make_rig(mixed_config(), o);
  const auto& j = r->config.joints[0];
  const auto& l = j.mit_limits;
  const double bound[3] = {2 * l.p_max / 65535 / j.gear_ratio, 2 * l.v_max / 4095 / j.gear_ratio,
                           2 * l.t_max / 4095 * j.gear_ratio};
  double worst[3] = {0, 0, 0};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uq(-5.5, 5.5), uv(-10, 10), ut(-2, 2), ukp(0.5, 2);
  r->send(special(1, mit::Special::enter_motor_mode));
  r->step(0);
  r->drain();
  for (int k = 0; k < 300; ++k) {
    r->plant->reset(Vec(uq(rng), 0.1, 0.2), Vec(uv(rng), 0, 0));
    // A torque off the reply's grid: the PD term of a random gain and target.
    r->send(mit_command(1, {ut(rng), 0, ukp(rng), 0, ut(rng)}));
    r->step(r->sub());  // applies the torque (ideal motor: the plant's torque equals it) and replies
    const auto frames = r->drain_id(j.mit_master_id);
    ASSERT_EQ(frames.size(), 1u);
    mit::Reply<double> rep;
    ASSERT_EQ(mit::decode_reply(frames[0], j.mit_variant, l, rep), protocols::Reject::none);
    const double q = j.direction * (rep.position - j.zero_offset) / j.gear_ratio;
    const double qd = j.direction * rep.velocity / j.gear_ratio;
    const double tau = rep.torque * j.direction * j.gear_ratio;
    const double err[3] = {std::abs(q - r->plant->q()(0)), std::abs(qd - r->plant->qd()(0)),
                           std::abs(tau - r->plant->motor_torque()(0))};
    for (int i = 0; i < 3; ++i) {
      EXPECT_LE(err[i], bound[i] * (1 + 1e-9)) << "scalar " << i << " sample " << k;
      worst[i] = std::max(worst[i], err[i]);
    }
  }
  // The bounds are tight: the worst errors use more than half of them.
  for (int i = 0; i < 3; ++i) EXPECT_GT(worst[i], 0.5 * bound[i]) << "scalar " << i;
}

// FE sets the position at its arrival as zero: a reply at that instant reads 0 within one
// position step, later ones the motion since (within one step).
TEST(EmulatedMit, SetZero) {
  auto r = make_rig();
  const auto& j = r->config.joints[0];
  const auto& l = j.mit_limits;
  const double p0 = motor_angle(j, r->plant->q()(0));
  r->send(special(1, mit::Special::set_zero));
  r->step(0);  // no plant motion: the reply is at the instant of the zero
  r->send(special(1, mit::Special::enter_motor_mode));
  r->step(5 * kMs);
  const auto frames = r->drain_id(j.mit_master_id);
  ASSERT_EQ(frames.size(), 2u);
  mit::Reply<double> rep;
  ASSERT_EQ(mit::decode_reply(frames[0], j.mit_variant, l, rep), protocols::Reject::none);
  EXPECT_LE(std::abs(rep.position), 2 * l.p_max / 65535);
  EXPECT_EQ(r->gimbal->joint(0).mit.zero_shift(), p0);
  ASSERT_EQ(mit::decode_reply(frames[1], j.mit_variant, l, rep), protocols::Reject::none);
  const double moved = motor_angle(j, r->plant->q()(0)) - p0;
  EXPECT_GT(std::abs(moved), 10 * 2 * l.p_max / 65535);  // the gimbal moved (gravity, initial rate)
  EXPECT_NEAR(rep.position, moved, 2 * l.p_max / 65535);
}

// No frame for longer than the CAN timeout: torque 0, Damiao reports 0xD; the next command resumes.
TEST(EmulatedMit, CanTimeoutZeroesTorque) {
  sim::emulated::GimbalOptions<double> o;
  o.device.can_timeout_ns = 20 * kMs;
  auto r = make_rig(mixed_config(), o);
  r->send(special(1, mit::Special::enter_motor_mode));
  r->send(mit_command(1, {0, 0, 0, 0, 1.0}));
  r->step(10 * kMs);
  EXPECT_NE(r->plant->command()(0), 0.0);
  EXPECT_FALSE(r->gimbal->joint(0).mit.timed_out());
  r->step(19 * kMs);
  EXPECT_NE(r->plant->command()(0), 0.0);
  r->step(25 * kMs);
  EXPECT_EQ(r->plant->command()(0), 0.0);
  EXPECT_TRUE(r->gimbal->joint(0).mit.timed_out());
  EXPECT_EQ(r->gimbal->device_counters(0).timeouts, 1u);
  EXPECT_EQ(r->gimbal->joint(0).mit.error_code(r->gimbal->motor_state(0)), 0xDu);
  r->send(mit_command(1, {0, 0, 0, 0, 1.0}));
  r->step(r->now() + r->sub());
  EXPECT_NE(r->plant->command()(0), 0.0);
  // Negative control: with the timeout off the torque stays.
  o.device.can_timeout_ns = 0;
  auto s = make_rig(mixed_config(), o);
  s->send(special(1, mit::Special::enter_motor_mode));
  s->send(mit_command(1, {0, 0, 0, 0, 1.0}));
  s->step(100 * kMs);
  EXPECT_NE(s->plant->command()(0), 0.0);
}

// An injected fault: no torque, motor mode left, the code in the replies (Damiao nibble,
// CubeMars byte 7); FB clears it on a Damiao, FC re-enables.
TEST(EmulatedMit, InjectedFaultAndClearError) {
  for (const mit::Variant v : {mit::Variant::damiao, mit::Variant::cubemars}) {
    SCOPED_TRACE(int(v));
    auto r = make_rig(mixed_config(v));
    const auto& j = r->config.joints[0];
    r->send(special(1, mit::Special::enter_motor_mode));
    r->send(mit_command(1, {0, 0, 0, 0, 1.0}));
    r->step(r->sub());
    EXPECT_NE(r->plant->command()(0), 0.0);
    r->gimbal->inject_fault(0, 0xA);
    r->send(mit_command(1, {0, 0, 0, 0, 1.0}));
    r->step(r->now() + r->sub());
    EXPECT_EQ(r->plant->command()(0), 0.0);
    auto frames = r->drain_id(j.mit_master_id);
    ASSERT_EQ(frames.size(), 3u);
    mit::Reply<double> rep;
    ASSERT_EQ(mit::decode_reply(frames[2], v, j.mit_limits, rep), protocols::Reject::none);
    EXPECT_EQ(rep.error, 0xA);
    r->send(special(1, mit::Special::enter_motor_mode));  // refused while faulted
    r->send(special(1, mit::Special::clear_error));
    r->send(special(1, mit::Special::enter_motor_mode));
    r->send(mit_command(1, {0, 0, 0, 0, 1.0}));
    r->step(r->now() + r->sub());
    frames = r->drain_id(j.mit_master_id);
    ASSERT_EQ(frames.size(), 4u);
    if (v == mit::Variant::damiao) {
      EXPECT_NE(r->plant->command()(0), 0.0);
      ASSERT_EQ(mit::decode_reply(frames[3], v, j.mit_limits, rep), protocols::Reject::none);
      EXPECT_EQ(rep.error, 1);  // enabled
    } else {  // FB is Damiao's: a CubeMars keeps the fault
      EXPECT_EQ(r->plant->command()(0), 0.0);
      EXPECT_EQ(r->gimbal->device_counters(0).ignored, 1u);
    }
  }
}

// The plant's scheduled faults act through the emulated drive: motor_error -> code in the
// reply; joint_stop -> no reply.
TEST(EmulatedMit, PlantFaultsReachTheWire) {
  auto pc = quiet_plant();
  pc.add_fault({sim::FaultKind::motor_error, 0, 0.0, 0.010, 0xB});
  pc.add_fault({sim::FaultKind::joint_stop, 0, 0.020, 0.030, 0});
  auto r = make_rig(mixed_config(), {}, pc);
  const auto& j = r->config.joints[0];
  const TimeNs times[3] = {5 * kMs, 25 * kMs, 35 * kMs};
  const std::size_t replies[3] = {1, 0, 1};
  for (int k = 0; k < 3; ++k) {
    r->step(times[k]);
    r->drain();
    r->send(special(1, mit::Special::enter_motor_mode));
    r->step(times[k] + kMs);
    const auto frames = r->drain_id(j.mit_master_id);
    ASSERT_EQ(frames.size(), replies[k]) << k;
    if (k == 0) {
      mit::Reply<double> rep;
      ASSERT_EQ(mit::decode_reply(frames[0], j.mit_variant, j.mit_limits, rep), protocols::Reject::none);
      EXPECT_EQ(rep.error, 0xB);
    }
  }
  EXPECT_EQ(r->gimbal->counters().unreachable, 1u);
}

// ---- GM6020 ---------------------------------------------------------------------------------

// Voltage mode: I = (V - back_emf w) / R with w the motor rate, torque = kt I, joint torque
// dir gear kt I. Only its slot of its group counts. Current mode: I = counts * A per count.
TEST(EmulatedGm6020, VoltageAndCurrentModels) {
  auto r = make_rig();
  const auto& j = r->config.joints[1];
  gm::GroupCommand c{gm::Mode::voltage, 5, {20000, 3000, -25000, 0}};
  CanFrame f;
  gm::encode_group(c, f);
  r->send(f);
  const double w = motor_rate(j, r->plant->qd()(1));
  r->step(r->sub());
  const double i_exp = (3000 * j.gm6020_volts_per_count - j.back_emf * w) / j.resistance;
  ASSERT_LT(std::abs(i_exp), 3.0);
  EXPECT_NEAR(r->plant->command()(1), j.direction * j.gear_ratio * j.torque_constant * i_exp, 1e-12);
  // The current group is not this motor's (voltage mode): ignored, counted unclaimed.
  gm::encode_group({gm::Mode::current, 5, {0, 16000, 0, 0}}, f);
  const auto unclaimed = r->gimbal->counters().unclaimed;
  r->send(f);
  r->step(r->now() + r->sub());
  EXPECT_EQ(r->gimbal->counters().unclaimed, unclaimed + 1);
  EXPECT_EQ(r->gimbal->joint(1).gm6020.command_value(), 3000);

  Config cc = mixed_config();
  cc.joints[1].gm6020_id = 2;
  cc.joints[1].gm6020_mode = hal::can::Gm6020Mode::current;
  auto s = make_rig(cc);
  gm::encode_group({gm::Mode::current, 1, {0, -8192, 0, 0}}, f);
  s->send(f);
  s->step(s->sub());
  EXPECT_NEAR(s->plant->command()(1), j.direction * j.gear_ratio * j.torque_constant * (-8192 * j.gm6020_amps_per_count), 1e-12);
  // Beyond the current limit (3 A): clamped.
  gm::encode_group({gm::Mode::current, 1, {0, 16384, 0, 0}}, f);
  s->send(f);
  s->step(s->now() + s->sub());
  EXPECT_NEAR(s->plant->command()(1), j.direction * j.gear_ratio * j.torque_constant * 3.0, 1e-12);
}

// Feedback on 0x204 + id equals gm6020::encode_feedback of the mapped plant state; the angle
// wraps 0..8191 (a rotor turning through 0 runs ... 8190, 8191, 0, 1 ...).
TEST(EmulatedGm6020, FeedbackAndAngleWrap) {
  const auto c = mixed_config();
  const auto& j = c.joints[1];
  // Joint 2 at the angle where the motor angle is just above 2 pi, turning so that it falls.
  const double q0 = (kTwoPi + 0.01 - j.zero_offset) / (j.direction * j.gear_ratio);
  const double qd0 = 1.0;  // motor rate dir gear qd = -1.5 rad/s: about 2 counts per ms
  auto r = std::make_unique<Rig>(c, sim::emulated::GimbalOptions<double>{}, quiet_plant(), Vec(0.1, q0, 0.3),
                                 Vec(0, qd0, 0));
  std::vector<int> raw;
  for (int k = 1; k <= 20; ++k) {
    r->step(k * kMs);
    const auto frames = r->drain_id(gm::kFeedbackBase + 6);
    ASSERT_EQ(frames.size(), 1u) << k;
    const double angle = motor_angle(j, r->plant->q()(1));
    const double turns = angle / kTwoPi - std::floor(angle / kTwoPi);
    gm::Feedback<double> e;
    e.motor_id = 6;
    e.angle_raw = static_cast<std::uint16_t>(std::floor(turns * 8192));
    e.speed_rpm = static_cast<std::int16_t>(std::lround(motor_rate(j, r->plant->qd()(1)) * 60 / kTwoPi));
    e.torque_current = static_cast<std::int16_t>(
        std::lround(motor_torque_of(j, r->plant->motor_torque()(1)) / j.torque_constant / j.gm6020_amps_per_count));
    e.temperature = 40;
    CanFrame expected;
    gm::encode_feedback(e, expected);
    expect_same_frame(frames[0], expected);
    gm::Message<double> m;
    ASSERT_EQ(gm::decode(frames[0], m), protocols::Reject::none);
    raw.push_back(m.feedback.angle_raw);
  }
  bool wrapped = false;
  for (std::size_t k = 1; k < raw.size(); ++k) {
    EXPECT_LT(raw[k], 8192);
    if (raw[k] > raw[k - 1] + 4000) wrapped = true;  // 0 -> 8191 going backwards
    else
      EXPECT_LE(raw[k], raw[k - 1]);  // decreasing between wraps
  }
  EXPECT_TRUE(wrapped) << ::testing::PrintToString(raw);
}

// 1 s of simulated time, stepped irregularly: 1000 +- 1 feedback frames, whatever the step.
TEST(EmulatedGm6020, FeedbackScheduleIsOneKilohertz) {
  for (const TimeNs step : {TimeNs(125'000), TimeNs(700'000), TimeNs(3'300'000)}) {
    auto r = make_rig();
    std::size_t n = 0;
    while (r->now() < 1000 * kMs) {
      r->step(std::min(r->now() + step, 1000 * kMs));
      n += r->drain_id(gm::kFeedbackBase + 6).size();
    }
    EXPECT_NEAR(double(n), 1000.0, 1.0) << step;
  }
}

// ---- ODrive ---------------------------------------------------------------------------------

TEST(EmulatedOdrive, StateMachineAndTorqueOnlyInClosedLoopTorqueMode) {
  auto r = make_rig();
  const auto& j = r->config.joints[2];
  auto& ax = r->gimbal->joint(2).odrive;
  const auto step = [&] { r->step(r->now() + r->sub()); };
  EXPECT_EQ(ax.axis_state(), od::AxisState::idle);
  r->send(odrive_frame(3, od::Cmd::set_controller_mode, 1, 1));  // torque, passthrough
  r->send(odrive_frame(3, od::Cmd::set_input_torque, 0, 0, 0.5));
  step();
  EXPECT_EQ(r->plant->command()(2), 0.0);  // IDLE: ignored
  EXPECT_EQ(r->gimbal->device_counters(2).ignored, 1u);
  r->send(odrive_frame(3, od::Cmd::set_axis_state, 8));
  step();
  EXPECT_EQ(ax.axis_state(), od::AxisState::closed_loop_control);
  EXPECT_EQ(r->plant->command()(2), 0.0);  // the torque sent in IDLE was reset on entry
  r->send(odrive_frame(3, od::Cmd::set_input_torque, 0, 0, 0.5));
  step();
  EXPECT_NEAR(r->plant->command()(2), j.direction * j.gear_ratio * 0.5, 1e-7);
  r->send(odrive_frame(3, od::Cmd::set_controller_mode, 2, 1));  // velocity mode: not emulated, no torque
  step();
  EXPECT_EQ(r->plant->command()(2), 0.0);
  r->send(odrive_frame(3, od::Cmd::set_controller_mode, 1, 1));
  step();
  EXPECT_NEAR(r->plant->command()(2), j.direction * j.gear_ratio * 0.5, 1e-7);
  r->send(odrive_frame(3, od::Cmd::set_axis_state, 1));
  step();
  EXPECT_EQ(r->plant->command()(2), 0.0);
  // Calibration requests are not emulated: refused, counted, state unchanged.
  r->send(odrive_frame(3, od::Cmd::set_axis_state, 3));
  step();
  EXPECT_EQ(ax.axis_state(), od::AxisState::idle);
  // An injected error: CLOSED_LOOP refused until Clear_Errors.
  r->gimbal->inject_fault(2, 0x40);
  r->send(odrive_frame(3, od::Cmd::set_axis_state, 8));
  step();
  EXPECT_EQ(ax.axis_state(), od::AxisState::idle);
  EXPECT_EQ(ax.error(), 0x40u);
  r->send(odrive_frame(3, od::Cmd::clear_errors));
  r->send(odrive_frame(3, od::Cmd::set_axis_state, 8));
  r->send(odrive_frame(3, od::Cmd::set_input_torque, 0, 0, -0.25));
  step();
  EXPECT_EQ(ax.error(), 0u);
  EXPECT_NEAR(r->plant->command()(2), j.direction * j.gear_ratio * -0.25, 1e-7);
  // An error in CLOSED_LOOP drops the axis to IDLE.
  r->gimbal->inject_fault(2, 0x1000);
  step();
  EXPECT_EQ(ax.axis_state(), od::AxisState::idle);
  EXPECT_EQ(r->plant->command()(2), 0.0);
}

// Heartbeat and encoder estimates equal od::encode of the expected messages; RTR requests are
// answered in the same step.
TEST(EmulatedOdrive, FramesAndRtr) {
  auto r = make_rig();
  const auto& j = r->config.joints[2];
  r->gimbal->inject_fault(2, 0x20);
  r->step(100 * kMs);  // the first heartbeat is due at 100 ms, the 10th encoder estimate too
  const auto frames = r->drain();
  const CanFrame* hb = nullptr;
  const CanFrame* enc = nullptr;
  for (const CanFrame& f : frames) {
    if (f.id == od::arbitration_id(3, od::Cmd::heartbeat)) hb = &f;
    if (f.id == od::arbitration_id(3, od::Cmd::get_encoder_estimates)) enc = &f;  // the last one
  }
  ASSERT_NE(hb, nullptr);
  ASSERT_NE(enc, nullptr);
  od::Message<double> e;
  e.node = 3;
  e.cmd = od::Cmd::heartbeat;
  e.axis_error = 0x20;
  e.axis_state = 1;
  e.trajectory_done = true;
  CanFrame expected;
  ASSERT_TRUE(od::encode(e, expected));
  expect_same_frame(*hb, expected);
  e.cmd = od::Cmd::get_encoder_estimates;
  e.pos_estimate = motor_angle(j, r->plant->q()(2)) / kTwoPi;
  e.vel_estimate = motor_rate(j, r->plant->qd()(2)) / kTwoPi;
  ASSERT_TRUE(od::encode(e, expected));
  expect_same_frame(*enc, expected);

  r->send(odrive_frame(3, od::Cmd::get_encoder_estimates, 0, 0, 0, true));
  r->send(odrive_frame(3, od::Cmd::get_temperature, 0, 0, 0, true));
  r->step(r->now() + r->sub());
  const auto answers = r->drain();
  ASSERT_EQ(answers.size(), 2u);
  od::Message<double> m;
  ASSERT_EQ(od::decode(answers[0], m), protocols::Reject::none);
  EXPECT_EQ(m.cmd, od::Cmd::get_encoder_estimates);
  // Round trip to the joint within float32: |dq| <= 2 pi |turns| 2^-24 / gear.
  const double q = j.direction * (double(m.pos_estimate) * kTwoPi - j.zero_offset) / j.gear_ratio;
  EXPECT_NEAR(q, r->plant->q()(2), kTwoPi * std::abs(m.pos_estimate) * 0x1p-24 / j.gear_ratio + 1e-15);
  ASSERT_EQ(od::decode(answers[1], m), protocols::Reject::none);
  EXPECT_EQ(m.cmd, od::Cmd::get_temperature);
  EXPECT_EQ(m.motor_temperature, 40.0);
}

TEST(EmulatedOdrive, CyclicRates) {
  auto r = make_rig();
  std::size_t hb = 0, enc = 0;
  while (r->now() < 1000 * kMs) {
    r->step(r->now() + 900'000);
    for (const CanFrame& f : r->drain()) {
      hb += f.id == od::arbitration_id(3, od::Cmd::heartbeat);
      enc += f.id == od::arbitration_id(3, od::Cmd::get_encoder_estimates);
    }
  }
  EXPECT_NEAR(double(hb), 10.0, 1.0);
  EXPECT_NEAR(double(enc), 100.0, 1.0);
}

// The CAN watchdog: CLOSED_LOOP and silence beyond the timeout -> error, IDLE, no torque.
TEST(EmulatedOdrive, WatchdogZeroesTorque) {
  sim::emulated::GimbalOptions<double> o;
  o.device.can_timeout_ns = 20 * kMs;
  auto r = make_rig(mixed_config(), o);
  r->send(odrive_frame(3, od::Cmd::set_controller_mode, 1, 1));
  r->send(odrive_frame(3, od::Cmd::set_axis_state, 8));
  r->send(odrive_frame(3, od::Cmd::set_input_torque, 0, 0, 0.3));
  r->step(15 * kMs);
  EXPECT_NE(r->plant->command()(2), 0.0);
  r->step(30 * kMs);
  EXPECT_EQ(r->plant->command()(2), 0.0);
  EXPECT_EQ(r->gimbal->joint(2).odrive.axis_state(), od::AxisState::idle);
  EXPECT_EQ(r->gimbal->joint(2).odrive.error(), o.device.odrive_watchdog_error);
}

// ---- IMU ------------------------------------------------------------------------------------

/// A mount rotation (IMU axes -> {t}) that mixes all axes: about (1, 2, 3) by 0.7 rad.
std::array<double, 9> mount_rotation() {
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::array<double, 9> a{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) a[std::size_t(3 * r + c)] = R(r, c);
  return a;
}

// RawIMU transfers reassembled by dronecan::Receiver give back the plant's sample in the IMU's
// axes (R^T times the {t} sample): float16 fields within half an ulp, |d| <= 2^-11 |x| + 2^-25,
// the timestamp as the node's clock reads it; classic: 7 frames per transfer, transfer IDs 0, 1, ... mod 32; FD: one.
TEST(EmulatedImu, RawImuReassemblesToThePlantSample) {
  for (const bool fd : {false, true}) {
    SCOPED_TRACE(fd);
    Config c = mixed_config(mit::Variant::damiao, fd);
    c.imu.rotation = mount_rotation();
    auto r = make_rig(c);
    const Eigen::Matrix3d R = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(c.imu.rotation.data());
    dc::Receiver<4, 136> rx(dc::kGimbalTypes.data(), dc::kGimbalTypes.size());
    std::size_t transfers = 0;
    for (int k = 1; k <= 40; ++k) {
      r->step(k * kMs);
      const auto frames = r->drain();
      std::size_t imu_frames = 0;
      for (const CanFrame& f : frames) {
        if (!f.extended) continue;
        ++imu_frames;
        EXPECT_EQ(f.fd, fd);
        EXPECT_EQ(dc::parse_frame_id(f.id).source, 42);
        if (rx.accept(f, std::uint64_t(k) * 1000) != dc::RxResult::complete) continue;
        const dc::Transfer& t = rx.transfer();
        ASSERT_EQ(t.data_type_id, dc::kRawImu.id);
        EXPECT_EQ(t.transfer_id, transfers % 32);
        dc::RawImu<double> m;
        ASSERT_EQ(dc::decode_raw_imu(t.payload, t.len, !fd, m), protocols::Reject::none);
        const hal::ImuSample<double>& s = r->gimbal->imu().latest();
        // The node's own clock: the plant's time, 20 ppm fast, plus an offset (ImuOptions).
        const sim::emulated::ImuOptions<double> node{};
        EXPECT_EQ(m.timestamp_usec, std::uint64_t((double(s.timestamp_ns) * (1 + node.node_clock_ppm * 1e-6) +
                                                   double(node.node_clock_offset_ns)) * 1e-3));
        EXPECT_EQ(s.timestamp_ns, k * kMs);
        const Eigen::Vector3d g = R.transpose() * s.gyro, a = R.transpose() * s.accel;
        for (int i = 0; i < 3; ++i) {
          EXPECT_NEAR(m.rate_gyro_latest[std::size_t(i)], g(i), std::abs(g(i)) * 0x1p-11 + 0x1p-25);
          EXPECT_NEAR(m.accelerometer_latest[std::size_t(i)], a(i), std::abs(a(i)) * 0x1p-11 + 0x1p-25);
          // One sample per transfer: the integral is the sample times its period, in float32.
          EXPECT_NEAR(m.rate_gyro_integral[std::size_t(i)], g(i) * 1e-3, std::abs(g(i)) * 1e-3 * 0x1p-23);
        }
        EXPECT_FLOAT_EQ(float(m.integration_interval), 1e-3f);
        // Negative control of the rotation: the {t} sample itself differs (gravity along z of {t}).
        EXPECT_GT((Eigen::Vector3d(m.accelerometer_latest[0], m.accelerometer_latest[1], m.accelerometer_latest[2]) - s.accel)
                      .norm(),
                  1.0);
        ++transfers;
      }
      EXPECT_EQ(imu_frames, fd ? 1u : 7u) << k;  // NodeStatus only at 1 s
    }
    EXPECT_EQ(transfers, 40u);
    EXPECT_EQ(rx.counters().total_rejected(), 0u);
  }
}

// The integrals cover the plant's sample period (500 Hz here: 2 ms per transfer), and with
// RawIMU at 100 Hz five samples per transfer: interval 10 ms, integral = sum of samples x 2 ms.
TEST(EmulatedImu, IntegralsFollowThePlantRate) {
  for (const double rate : {0.0, 100.0}) {
    SCOPED_TRACE(rate);
    auto pc = quiet_plant();
    pc.imu.rate_hz = 500;
    sim::emulated::GimbalOptions<double> o;
    o.imu.rate_hz = rate;
    auto r = make_rig(mixed_config(), o, pc);
    dc::Receiver<4, 136> rx(dc::kGimbalTypes.data(), dc::kGimbalTypes.size());
    std::vector<dc::RawImu<double>> got;
    while (r->now() < 50 * kMs) {
      r->step(r->now() + kMs);
      for (const CanFrame& f : r->drain())
        if (f.extended && rx.accept(f, std::uint64_t(r->now() / 1000)) == dc::RxResult::complete &&
            rx.transfer().data_type_id == dc::kRawImu.id) {
          dc::RawImu<double> m;
          ASSERT_EQ(dc::decode_raw_imu(rx.transfer().payload, rx.transfer().len, true, m), protocols::Reject::none);
          got.push_back(m);
        }
    }
    ASSERT_EQ(got.size(), rate > 0 ? 5u : 25u);
    const double interval = rate > 0 ? 10e-3 : 2e-3;
    for (const auto& m : got) {
      EXPECT_NEAR(m.integration_interval, interval, 1e-9);
      // One sample per transfer: integral = latest (float16) x 2 ms. Five: the swinging gimbal's
      // specific force changes little over 10 ms (gravity dominates), so integral ~ latest x 10 ms
      // within 5 % of g x 10 ms (one sample's worth would be 80 % short).
      const double tol = rate > 0 ? 0.05 * 9.81 * interval : std::abs(m.accelerometer_latest[2]) * interval * 0x1p-10;
      EXPECT_NEAR(m.accelerometer_integral[2], m.accelerometer_latest[2] * interval, tol);
    }
  }
}

// NodeStatus at 1 Hz with the uptime; RawIMU at a configured rate; silence on request and
// during the plant's imu_stop fault.
TEST(EmulatedImu, NodeStatusRateAndSilence) {
  sim::emulated::GimbalOptions<double> o;
  o.imu.rate_hz = 250;
  auto pc = quiet_plant();
  pc.add_fault({sim::FaultKind::imu_stop, 0, 2.0, 2.5, 0});
  auto r = make_rig(mixed_config(), o, pc);
  dc::Receiver<4, 136> rx(dc::kGimbalTypes.data(), dc::kGimbalTypes.size());
  std::vector<std::uint32_t> uptimes;
  std::size_t imu_in_window = 0, imu_total = 0;
  while (r->now() < 3000 * kMs) {
    r->step(r->now() + kMs);
    if (r->now() == 1500 * kMs) r->gimbal->imu().set_silent(true);
    if (r->now() == 1600 * kMs) r->gimbal->imu().set_silent(false);
    for (const CanFrame& f : r->drain()) {
      if (!f.extended || rx.accept(f, std::uint64_t(r->now() / 1000)) != dc::RxResult::complete) continue;
      const dc::Transfer& t = rx.transfer();
      if (t.data_type_id == dc::kNodeStatus.id) {
        dc::NodeStatus st;
        ASSERT_EQ(dc::decode_node_status(t.payload, t.len, st), protocols::Reject::none);
        uptimes.push_back(st.uptime_sec);
      } else if (t.data_type_id == dc::kRawImu.id) {
        ++imu_total;
        const TimeNs now = r->now();
        if ((now > 1500 * kMs && now <= 1600 * kMs) || (now > 2000 * kMs && now < 2500 * kMs)) ++imu_in_window;
      }
    }
  }
  EXPECT_EQ(uptimes, (std::vector<std::uint32_t>{1, 2, 3}));
  EXPECT_EQ(imu_in_window, 0u);
  EXPECT_NEAR(double(imu_total), 250.0 * (3.0 - 0.1 - 0.5), 2.0);
}

// ---- latency --------------------------------------------------------------------------------

// GimbalOptions::latency_ns holds every frame that long: an MIT reply to a frame taken at t
// appears at t + latency (not at t), the GM6020 feedback due at 1 ms at 1.3 ms; the rate is
// unchanged (1000 +- 1 feedbacks in 1 s).
TEST(EmulatedLatency, FramesReachTheBusLater) {
  sim::emulated::GimbalOptions<double> o;
  o.latency_ns = 300'000;
  auto r = make_rig(mixed_config(), o);
  r->send(special(1, mit::Special::enter_motor_mode));
  r->step(0);
  EXPECT_EQ(r->drain_id(0x11).size(), 0u);
  EXPECT_EQ(r->gimbal->delay_line().held(), 1u);
  r->step(299'000);
  EXPECT_EQ(r->drain_id(0x11).size(), 0u);
  r->step(300'000);
  EXPECT_EQ(r->drain_id(0x11).size(), 1u);
  r->step(1'299'000);
  EXPECT_EQ(r->drain_id(gm::kFeedbackBase + 6).size(), 0u);
  r->step(1'300'000);
  EXPECT_EQ(r->drain_id(gm::kFeedbackBase + 6).size(), 1u);
  std::size_t n = 1;
  while (r->now() < 1000 * kMs + 300'000) {
    r->step(r->now() + 700'000);
    n += r->drain_id(gm::kFeedbackBase + 6).size();
  }
  EXPECT_NEAR(double(n), 1000.0, 1.0);
  EXPECT_EQ(r->gimbal->delay_line().refused(), 0u);
}

// ---- garbage --------------------------------------------------------------------------------

// Frames with the devices' IDs but the wrong DLC, remote frames, CAN FD and out-of-range
// values are refused and counted by the device addressed; other IDs count as unclaimed;
// nothing is replied to them and nothing changes.
TEST(EmulatedGarbage, RefusedAndCounted) {
  auto r = make_rig(mixed_config(mit::Variant::damiao, true));
  CanFrame f;
  // MIT id 1: DLC 7, remote, FD.
  f = mit_command(1, {0, 0, 0, 0, 1});
  f.len = 7;
  r->send(f);
  f = CanFrame{};
  f.id = 1;
  f.rtr = true;
  f.len = 8;
  r->send(f);
  f = mit_command(1, {0, 0, 0, 0, 1});
  f.fd = true;
  r->send(f);
  // GM6020 group 0x2FF: DLC 4; out of range (40000 in a slot).
  gm::encode_group({gm::Mode::voltage, 5, {0, 100, 0, 0}}, f);
  f.len = 4;
  r->send(f);
  gm::encode_group({gm::Mode::voltage, 5, {0, 100, 0, 0}}, f);
  f.data[2] = 0x7F;  // slot 1 = 32767 > 30000
  f.data[3] = 0xFF;
  r->send(f);
  // ODrive node 3: unknown command 0x1F, Set_Input_Torque with 2 bytes, NaN torque.
  f = CanFrame{};
  f.id = od::arbitration_id(3, od::Cmd::heartbeat) | 0x1F;
  f.len = 8;
  r->send(f);
  f = odrive_frame(3, od::Cmd::set_input_torque, 0, 0, 0.1);
  f.len = 2;
  r->send(f);
  f = odrive_frame(3, od::Cmd::set_input_torque, 0, 0, 0.1);
  protocols::store_le32(f.data.data(), 0x7FC00000u);
  r->send(f);
  // Other IDs: standard and extended, classic and FD.
  for (const std::uint32_t id : {0x2u, 0x123u, 0x7FFu}) {
    f = CanFrame{};
    f.id = id;
    f.len = 3;
    r->send(f);
  }
  f = CanFrame{};
  f.id = 0x1FFFFFFF;
  f.extended = true;
  f.fd = true;
  f.len = 64;
  r->send(f);
  r->step(r->sub());
  const auto& mc = r->gimbal->device_counters(0).rx;
  EXPECT_EQ(mc[protocols::Reject::wrong_length], 1u);
  EXPECT_EQ(mc[protocols::Reject::remote_frame], 1u);
  EXPECT_EQ(mc[protocols::Reject::wrong_format], 1u);
  EXPECT_EQ(mc.accepted, 0u);
  const auto& gc = r->gimbal->device_counters(1).rx;
  EXPECT_EQ(gc[protocols::Reject::wrong_length], 1u);
  EXPECT_EQ(gc[protocols::Reject::out_of_range], 1u);
  EXPECT_EQ(gc.accepted, 0u);
  const auto& oc = r->gimbal->device_counters(2).rx;
  EXPECT_EQ(oc[protocols::Reject::unknown_id], 1u);
  EXPECT_EQ(oc[protocols::Reject::wrong_length], 1u);
  EXPECT_EQ(oc[protocols::Reject::not_finite], 1u);
  EXPECT_EQ(oc.accepted, 0u);
  EXPECT_EQ(r->gimbal->counters().unclaimed, 4u);
  EXPECT_EQ(r->gimbal->counters().rx_frames, 12u);
  EXPECT_EQ(r->drain_id(0x11).size(), 0u);  // no MIT reply to refused frames
  EXPECT_EQ(r->plant->command(), Vec::Zero());
}

// 20000 random frames (random IDs near the devices', lengths, flags, bytes) and the gimbal
// keeps running: every frame is counted once, as claimed (accepted or refused) or unclaimed.
TEST(EmulatedGarbage, RandomFramesNeverCrash) {
  auto r = make_rig(mixed_config(mit::Variant::cubemars, true));
  std::mt19937 rng(11);
  const std::uint32_t ids[] = {1, 0x2FF, 0x1FF, 0x2FE, 0x60, 0x67, 0x6E, 0x79, 0x11, 0x20A};
  std::uint32_t sent = 0;
  for (int k = 0; k < 20000; ++k) {
    CanFrame f;
    f.extended = rng() % 8 == 0;
    f.id = rng() % 2 ? ids[rng() % 10] : (f.extended ? rng() & hal::kMaxExtendedId : rng() & hal::kMaxStandardId);
    f.fd = rng() % 4 == 0;
    f.rtr = !f.fd && rng() % 8 == 0;
    f.len = static_cast<std::uint8_t>(f.fd ? hal::fd_length_for(rng() % 65) : rng() % 9);
    for (auto& b : f.data) b = static_cast<std::uint8_t>(rng());
    if (rng() % 4 == 0)
      for (std::size_t i = 0; i < 7; ++i) f.data[i] = 0xFF;  // special-frame look-alikes
    r->send(f);
    ++sent;
    if (k % 50 == 49) {
      r->step(r->now() + r->sub());
      r->drain();
    }
  }
  r->step(r->now() + r->sub());
  const auto& g = r->gimbal->counters();
  EXPECT_EQ(g.rx_frames, sent);
  std::uint32_t claimed = 0;
  for (int i = 0; i < 3; ++i) {
    const auto& c = r->gimbal->device_counters(i).rx;
    claimed += c.accepted + c.total_rejected();
  }
  EXPECT_EQ(claimed + g.unclaimed, sent);
  EXPECT_GT(g.unclaimed, 0u);
  EXPECT_TRUE(r->plant->q().allFinite());
}

// ---- allocation -----------------------------------------------------------------------------

// 200 ms of a running gimbal with traffic on every device: no operator new, no malloc.
TEST(EmulatedAllocation, StepAllocatesNothing) {
  auto r = make_rig();
  std::vector<CanFrame> out;
  out.reserve(4096);
  const CanFrame cmds[] = {special(1, mit::Special::enter_motor_mode), mit_command(1, {0.1, 0, 2, 0.1, 0.2}),
                           odrive_frame(3, od::Cmd::set_axis_state, 8),
                           odrive_frame(3, od::Cmd::get_encoder_estimates, 0, 0, 0, true)};
  CanFrame group;
  gm::encode_group({gm::Mode::voltage, 5, {0, 1000, 0, 0}}, group);
  r->step(kMs);
  const unsigned long news = alloc_hook::news.load(), mallocs = alloc_hook::mallocs.load();
  for (int k = 2; k <= 200; ++k) {
    for (const CanFrame& f : cmds) (void)r->peer->send(f);
    (void)r->peer->send(group);
    r->step(k * kMs);
    hal::ReceivedFrame rf;
    while (r->peer->receive(rf, 0) == hal::BusStatus::ok) out.push_back(rf.frame);
    out.clear();
  }
  EXPECT_EQ(alloc_hook::news.load(), news);
  EXPECT_EQ(alloc_hook::mallocs.load(), mallocs);
  // Positive control: the hooks see an allocation.
  {
    std::vector<int> v(10, 1);
    out.push_back(CanFrame{});
    out.shrink_to_fit();
    EXPECT_EQ(v[0], 1);
  }
  EXPECT_GT(alloc_hook::news.load(), news);
}

}  // namespace
