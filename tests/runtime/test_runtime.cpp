// The runtime's tick (firmware/targets/linux/runtime.hpp) in-process: the backend and the
// controller on one node of hal::LoopbackNetwork, a peer on another that plays the IMU
// (DroneCAN RawIMU, one CAN FD frame, made with the codecs) and three MIT motors (two Damiao,
// one CubeMars: one reply per command, made with the codecs), the clock stepped by hand.
// One executable (compile time): the allocation test is here too, so alloc_hook comes first.
#include "../support/alloc_hook.hpp"

#include "../drives/drives_support.hpp"
#include "host/urdf_model.hpp"
#include "runtime.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

namespace {

using namespace drives_test;
using gimbal::control::FaultReason;
using gimbal::hal::Lifecycle;
namespace rt = gimbal::runtime;

const std::string kConfig = std::string(GIMBAL_SOURCE_DIR) + "/tests/runtime/gimbal_test.toml";

/// The motors and the IMU as the peer plays them.
struct Peer {
  Net::Node* node = nullptr;
  bool imu_on = true;
  std::uint8_t imu_node = 10;
  std::array<bool, 3> reply_on{true, true, true};
  std::array<std::uint8_t, 3> error{1, 0, 1};  // Damiao nibble 1 = enabled; CubeMars code 0 = none
  std::uint8_t tid = 0;
  std::vector<CanFrame> imu_frames;  // made once per transfer ID below (no heap in the measured window)
  std::array<std::vector<CanFrame>, 32> imu_by_tid;
  // What the runtime sent since clear().
  std::array<int, 3> commands{}, exits{}, enters{};
  std::array<double, 3> last_torque{};
  std::array<double, 3> max_abs_torque{};
  std::array<bool, 3> gains_zero{true, true, true};
  std::vector<std::uint32_t> order;  // MIT IDs in the order received, + 0x100 for an exit frame
  int unexpected = 0;
  int extended = 0;  // our NodeStatus and camera_gimbal.Status frames

  static mit::Variant variant(int j) { return j == 1 ? mit::Variant::cubemars : mit::Variant::damiao; }
  static mit::Limits<double> limits(int j) { return j == 1 ? mit::ak60_6<double>() : mit::dm4310_24v<double>(); }

  void init() {
    for (std::size_t t = 0; t < imu_by_tid.size(); ++t)
      imu_by_tid[t] = raw_imu_frames<double>(imu_node, std::uint8_t(t), {0, 0, 0}, {0, 0, 9.81}, true);
  }
  void clear() {
    commands = exits = enters = {};
    last_torque = max_abs_torque = {};
    gains_zero = {true, true, true};
    order.clear();
    unexpected = 0;
    extended = 0;
  }
  void send_imu() {
    if (!imu_on) return;
    for (const CanFrame& f : imu_by_tid[tid % 32]) node->send(f);
    tid = std::uint8_t((tid + 1) % 32);
  }
  void reply(int j) {
    mit::Reply<double> r;
    r.motor_id = std::uint8_t(j + 1);
    r.error = error[std::size_t(j)];
    r.has_temperature = true;
    r.temperature_mos = 30;
    r.temperature_rotor = 31;
    CanFrame f;
    mit::encode_reply<double>(std::uint16_t(0x11 + j), variant(j), r, limits(j), f);
    node->send(f);
  }
  /// Takes everything the runtime sent; one reply per MIT frame (commands and special frames).
  void process() {
    hal::ReceivedFrame rf;
    while (node->receive(rf, 0) == hal::BusStatus::ok) {
      const CanFrame& f = rf.frame;
      if (f.extended) {  // our NodeStatus / camera_gimbal.Status
        ++extended;
        continue;
      }
      if (f.id < 1 || f.id > 3) {
        ++unexpected;
        continue;
      }
      const int j = int(f.id) - 1;
      mit::Command<double> c;
      mit::Special sp = mit::Special::none;
      if (mit::decode_command<double>(f, limits(j), c, sp) != protocols::Reject::none) {
        ++unexpected;
        continue;
      }
      if (sp == mit::Special::exit_motor_mode) {
        ++exits[std::size_t(j)];
        order.push_back(0x100 + f.id);
      } else if (sp == mit::Special::enter_motor_mode) {
        ++enters[std::size_t(j)];
      } else if (sp == mit::Special::none) {
        ++commands[std::size_t(j)];
        order.push_back(f.id);
        last_torque[std::size_t(j)] = c.t_ff;
        max_abs_torque[std::size_t(j)] = std::max(max_abs_torque[std::size_t(j)], std::abs(c.t_ff));
        if (c.kp != 0 || c.kd != 0) gains_zero[std::size_t(j)] = false;
      }
      if (reply_on[std::size_t(j)]) reply(j);
    }
  }
};

rt::Options test_options(bool bus_auto_recover = true) {
  rt::Options o;
  o.bus_auto_recover = bus_auto_recover;
  o.bus_recover_interval_ns = 5'000'000;
  return o;
}

struct Rig {
  explicit Rig(const rt::Options& o = test_options(), host::CanConfig c = host::load_can_config(kConfig))
      : config(std::move(c)),
        net(&clock),
        ours(net.attach(true)),
        model(host::load_urdf_file(config.model).model<3>()),
        runtime(*ours, clock, config, model, o) {
    peer.node = net.attach(true);
    peer.init();
  }
  ManualClock clock;
  host::CanConfig config;
  Net net;
  Net::Node* ours;
  Model<double, 3> model;
  rt::Runtime runtime;
  Peer peer;

  /// One millisecond: the peer's IMU transfer, the tick, the peer's replies.
  void step() {
    peer.send_imu();
    runtime.tick();
    peer.process();
    clock.advance_ms(1);
  }
  void steps(int n) {
    for (int i = 0; i < n; ++i) step();
  }
  /// Started and stepped until active; the tick count it took, or -1.
  int start_until_active(int max_ticks = 2000) {
    runtime.start();
    for (int i = 0; i < max_ticks; ++i) {
      step();
      if (runtime.controller().state() == Lifecycle::active) return i + 1;
    }
    return -1;
  }
  /// Ticks until the controller's reason is r (at most max), or -1.
  int ticks_until(FaultReason r, int max) {
    for (int i = 0; i < max; ++i) {
      step();
      if (runtime.controller().state() == Lifecycle::fault && runtime.controller().reason() == r) return i + 1;
    }
    return -1;
  }
};

/// Zero as the MIT mapping carries it: t = 0 is the 12-bit code 2047, which decodes to -t_max / 4095.
bool all_zero(const std::array<double, 3>& t) {
  return std::abs(t[0]) <= 10.0 / 4095 && std::abs(t[1]) <= 15.0 / 4095 && std::abs(t[2]) <= 10.0 / 4095;
}

// ---- configuration ---------------------------------------------------------------------------

TEST(RuntimeConfig, ControllerAndRuntimeTablesAreRead) {
  const host::CanConfig c = host::load_can_config(kConfig);
  EXPECT_DOUBLE_EQ(c.controller.imu_timeout, 0.01);
  EXPECT_DOUBLE_EQ(c.controller.calibration, 0.2);
  ASSERT_EQ(c.controller.torque_limit.values.size(), 3u);
  EXPECT_DOUBLE_EQ(c.controller.torque_limit.at(2), 0.4);
  EXPECT_TRUE(c.controller.auto_recover);
  EXPECT_EQ(c.runtime.trigger, "timer");
  EXPECT_EQ(c.runtime.realtime_priority, 80);
  const auto cc = host::to_controller_config<3>(c.controller, c.control_rate_hz);
  EXPECT_EQ(cc.supervisor.imu_timeout_ns, 10'000'000);
  EXPECT_EQ(cc.rate_hz, 1000.0);
  EXPECT_EQ(control::validate(cc), nullptr);
}

std::string with(const std::string& extra) {
  return std::string(R"(
model = ")") + GIMBAL_SOURCE_DIR + R"(/sim/models/gimbal_yrp.urdf"
[bus]
bitrate = 1000000
[[joint]]
name = "a"
driver = "mit"
id = 1
motor = "dm4310_24v"
direction = 1
max_torque = 1
[[joint]]
name = "b"
driver = "mit"
id = 2
motor = "dm4310_24v"
direction = 1
max_torque = 1
[[joint]]
name = "c"
driver = "mit"
id = 3
motor = "dm4310_24v"
direction = 1
max_torque = 1
)" + extra;
}

TEST(RuntimeConfig, DefaultsWithoutTheTables) {
  const host::CanConfig c = host::parse_can_config(with(""), "g.toml");
  ASSERT_EQ(c.controller.torque_limit.values.size(), 3u);  // the joints' max_torque
  EXPECT_DOUBLE_EQ(c.controller.torque_limit.at(0), 1.0);
  EXPECT_EQ(c.runtime.trigger, "timer");
  EXPECT_EQ(c.start_mode, "lock");
}

TEST(RuntimeConfig, BadKeysAreErrorsNamingTheKey) {
  auto errors = [](const std::string& extra) {
    const host::CanCheck r = host::check_can_config(with(extra), "g.toml");
    std::string all;
    for (const std::string& e : r.errors) all += e + "\n";
    return all;
  };
  EXPECT_EQ(errors("[controller]\nimu_timeout = 0.01\n"), "");  // positive control
  EXPECT_NE(errors("[controller]\nimu_timout = 0.01\n").find("controller.imu_timout"), std::string::npos);
  EXPECT_NE(errors("[controller.estimator]\ncrossover = 1\n").find("controller.estimator.crossover"), std::string::npos);
  EXPECT_NE(errors("[controller]\nrate_law = \"lqr\"\n").find("controller.rate_law"), std::string::npos);
  EXPECT_NE(errors("[controller]\ntorque_limit = [1, 1]\n").find("torque_limit: has 2 values"), std::string::npos);
  EXPECT_NE(errors("[controller]\ntorque_limit = 2\n").find("above its max_torque"), std::string::npos);
  EXPECT_NE(errors("[controller]\nrate_natural_frequency_hz = 500\n").find("tuning.rate_natural_frequency_hz"),
            std::string::npos);
  EXPECT_NE(errors("[controller]\nstart_mode = \"rate\"\n").find("controller.start_mode"), std::string::npos);
  EXPECT_NE(errors("[runtime]\ntrigger = \"imu\"\n").find("needs an [imu] table"), std::string::npos);
  EXPECT_NE(errors("[runtime]\nprio = 3\n").find("runtime.prio"), std::string::npos);
  EXPECT_NE(errors("[runtime]\nrealtime_priority = 100\n").find("runtime.realtime_priority"), std::string::npos);
}

// ---- the tick --------------------------------------------------------------------------------

TEST(Runtime, TorqueFramesEveryTickOnTheConfiguredIds) {
  Rig r;
  ASSERT_EQ(r.runtime.error(), "");
  const int t = r.start_until_active();
  ASSERT_GT(t, 150);  // the 0.2 s calibration at rest comes first
  ASSERT_LT(t, 400);
  r.peer.clear();
  r.steps(200);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
  for (std::size_t j = 0; j < 3; ++j) {
    EXPECT_EQ(r.peer.commands[j], 200) << "joint " << j;
    EXPECT_TRUE(r.peer.gains_zero[j]) << "a pure torque command has kp = kd = 0";
    EXPECT_EQ(r.peer.exits[j], 0);
  }
  EXPECT_EQ(r.peer.unexpected, 0);
  EXPECT_GE(r.peer.extended, 2);  // camera_gimbal.Status at 10 Hz (one FD frame each)
  EXPECT_LE(r.peer.max_abs_torque[0], 0.8 + 0.01);  // the configured limits (MIT 12-bit steps: 0.005 N m)
  EXPECT_LE(r.peer.max_abs_torque[1], 0.6 + 0.01);
  EXPECT_LE(r.peer.max_abs_torque[2], 0.4 + 0.01);
  EXPECT_GT(r.runtime.latency().count(), 190u);
  EXPECT_EQ(r.runtime.event_count(), 1u);  // inactive -> active
  EXPECT_EQ(r.runtime.events()[0].state, Lifecycle::active);
}

TEST(Runtime, ImuStopIsAnImuTimeoutWithinTheTimeoutPlusTwoTicks) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(50);
  r.peer.imu_on = false;
  const int n = r.ticks_until(FaultReason::imu_timeout, 100);
  ASSERT_GT(n, 0);
  EXPECT_LE(n, 10 + 2);  // imu_timeout = 10 ms at 1 kHz
  EXPECT_GE(n, 9);       // and not before it (negative control)
  r.peer.clear();
  r.steps(5);
  EXPECT_TRUE(all_zero(r.peer.last_torque));
  for (std::size_t j = 0; j < 3; ++j) {
    EXPECT_EQ(r.peer.exits[j], 0) << "the disable frames left with the fault tick";
    EXPECT_EQ(r.peer.commands[j], 5);
  }
  // The fault tick itself sent the disable frames.
  const auto& tx = r.runtime.backend().drives().tx_counters();
  EXPECT_GT(tx.sent, 0u);
  EXPECT_EQ(r.runtime.events()[r.runtime.event_count() - 1].reason, FaultReason::imu_timeout);
}

TEST(Runtime, FaultSendsDisableFramesAndZeroTorque) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  r.peer.imu_on = false;
  r.peer.clear();
  ASSERT_GT(r.ticks_until(FaultReason::imu_timeout, 100), 0);
  for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(r.peer.exits[j], 1) << "FF..FD once per motor";
  EXPECT_TRUE(all_zero(r.peer.last_torque));
}

TEST(Runtime, SilentMotorIsAJointTimeout) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  r.peer.reply_on[1] = false;
  const int n = r.ticks_until(FaultReason::joint_timeout, 100);
  ASSERT_GT(n, 0);
  EXPECT_LE(n, 10 + 2);
  EXPECT_EQ(r.runtime.backend().drives().last_state(1).fault, hal::DriveFault::none);
}

TEST(Runtime, DamiaoErrorNibbleIsAMotorFault) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  r.peer.error[0] = 0xA;  // over-current
  ASSERT_GT(r.ticks_until(FaultReason::motor_fault, 3), 0);
  EXPECT_EQ(r.runtime.backend().drives().last_state(0).fault, hal::DriveFault::over_current);
  EXPECT_EQ(r.runtime.backend().drives().last_state(0).fault_code, 0xAu);
  const nlohmann::json s = nlohmann::json::parse(rt::summary_json(r.runtime, rt::LoopStats{}, {}));
  EXPECT_EQ(s["final_reason"], "motor_fault");
  EXPECT_EQ(s["joints"][0]["fault"], "over_current");
}

TEST(Runtime, CubeMarsErrorCodeIsAMotorFault) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  r.peer.error[1] = 3;  // over-voltage
  ASSERT_GT(r.ticks_until(FaultReason::motor_fault, 3), 0);
  EXPECT_EQ(r.runtime.backend().drives().last_state(1).fault, hal::DriveFault::over_voltage);
  // The cause goes away: auto_recover (0.05 s) re-arms.
  r.peer.error[1] = 0;
  r.steps(120);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
}

TEST(Runtime, BusOffReachesTheSafeStateAndRecoversWhenTheCauseIsGone) {
  Rig r(test_options(false));  // recovery is the test's call here
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  r.ours->force_bus_off();
  r.peer.clear();
  int n = 0;
  for (; n < 100 && r.runtime.controller().state() == Lifecycle::active; ++n) r.step();
  EXPECT_LE(n, 10 + 2);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::fault);
  EXPECT_TRUE(r.runtime.controller().reason() == FaultReason::joint_timeout ||
              r.runtime.controller().reason() == FaultReason::imu_timeout);
  for (std::size_t j = 0; j < 3; ++j) EXPECT_EQ(r.peer.commands[j], 0) << "nothing leaves a bus-off node";
  EXPECT_GT(r.runtime.backend().tx_counters()[hal::BusStatus::bus_off], 0u);
  EXPECT_EQ(r.runtime.bus_off().entries, 1u);
  EXPECT_EQ(r.runtime.bus_off().recover_requests, 0u);
  r.steps(50);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::fault);  // the cause persists
  ASSERT_EQ(r.ours->recover(), hal::BusStatus::ok);             // ... and goes away
  r.steps(150);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
  EXPECT_EQ(r.runtime.bus_off().recoveries, 1u);
  EXPECT_GT(r.peer.commands[0], 100);
}

TEST(Runtime, BusOffAutoRecoverAsksTheBusAtItsInterval) {
  Rig r(test_options(true));
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  // Bus-off again after every recovery for 40 ms (the cause persists), then no more.
  for (int i = 0; i < 40; ++i) {
    r.ours->force_bus_off();
    r.step();
  }
  EXPECT_GE(r.runtime.bus_off().recover_requests, 7u);  // every 5 ms
  EXPECT_LE(r.runtime.bus_off().recover_requests, 9u);
  r.steps(200);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
  EXPECT_EQ(r.ours->state(), hal::BusState::error_active);
}

TEST(Runtime, OnlyConfiguredIdsAreAccepted) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  const auto unrouted = r.runtime.backend().counters().unrouted[protocols::Reject::unknown_id];
  const auto imu_foreign = r.runtime.backend().imu().counters()[protocols::Reject::unknown_node];
  const auto j0_foreign = r.runtime.backend().drives().counters(0).rx[protocols::Reject::unknown_node];
  // A Damiao reply on an unconfigured master ID, one naming motor 7 on joint 0's reply ID, a
  // GM6020 group frame nobody has, a RawIMU from node 11 claiming a huge acceleration.
  mit::Reply<double> bad;
  bad.motor_id = 1;
  bad.position = 5;
  CanFrame f;
  mit::encode_reply<double>(0x55, mit::Variant::damiao, bad, mit::dm4310_24v<double>(), f);
  r.peer.node->send(f);
  bad.motor_id = 7;
  mit::encode_reply<double>(0x11, mit::Variant::damiao, bad, mit::dm4310_24v<double>(), f);
  r.peer.node->send(f);
  r.peer.node->send(raw_frame(0x1FF, {1, 2, 3, 4, 5, 6, 7, 8}));
  for (const CanFrame& g : raw_imu_frames<double>(11, 0, {5, 5, 5}, {0, 90, 0}, true)) r.peer.node->send(g);
  r.steps(3);
  EXPECT_EQ(r.runtime.backend().counters().unrouted[protocols::Reject::unknown_id], unrouted + 2);
  EXPECT_EQ(r.runtime.backend().drives().counters(0).rx[protocols::Reject::unknown_node], j0_foreign + 1);
  EXPECT_EQ(r.runtime.backend().imu().counters()[protocols::Reject::unknown_node], imu_foreign + 1);
  EXPECT_NEAR(r.runtime.backend().drives().last_state(0).position, 0.0, 1e-3);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
}

TEST(Runtime, AngularCommandsBySourceNormAndRate) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  const double h = std::sqrt(0.5);
  auto send = [&](std::uint8_t source, std::uint8_t tid, const std::array<double, 4>& q_xyzw) {
    for (const CanFrame& f : angular_command_frames<double>(source, tid, 0, 1, q_xyzw)) r.peer.node->send(f);
  };
  send(6, 0, {0, 0, h, h});  // an unlisted source
  r.steps(2);
  EXPECT_EQ(r.runtime.commands_applied(), 0u);
  EXPECT_GE(r.runtime.backend().commands().counters().rx[protocols::Reject::unknown_node], 1u);
  send(5, 0, {0, 0, 1.5, 1.5});  // norm 2.1: refused
  r.steps(2);
  EXPECT_EQ(r.runtime.commands_applied(), 0u);
  EXPECT_EQ(r.runtime.backend().commands().counters().rx[protocols::Reject::out_of_range], 1u);
  send(5, 1, {0, 0, 0.0871557, 0.9961947});  // 10 deg yaw: accepted (positive control)
  r.steps(2);
  EXPECT_EQ(r.runtime.commands_applied(), 1u);
  EXPECT_EQ(r.runtime.controller().outputs().mode, control::Mode::angle);
  send(5, 2, {0, 0, 0, 1});  // 4 ms later: above max_rate_hz = 20
  r.steps(2);
  EXPECT_EQ(r.runtime.commands_applied(), 1u);
  EXPECT_EQ(r.runtime.backend().commands().counters().rate_limited, 1u);
  r.steps(50);
  send(5, 3, {0, 0, 0, 1});
  r.steps(2);
  EXPECT_EQ(r.runtime.commands_applied(), 2u);
}

// DroneCAN's axes (x forward, y right, z down; the specification's "Coordinate frames"), as an
// autopilot builds its command: PX4's mount driver sends Quatf(Eulerf(roll, pitch, yaw)), the
// Tait-Bryan z-y-x quaternion, pitch negative down, yaw positive to the right. The camera's
// commanded orientation on the vehicle, R_0^T goal H^T, must then look down and to the right in
// the loop's own axes (x forward, y left, z up).
std::array<double, 4> frd_euler_xyzw(double roll, double pitch, double yaw) {
  const double cr = std::cos(roll / 2), sr = std::sin(roll / 2), cp = std::cos(pitch / 2), sp = std::sin(pitch / 2),
               cy = std::cos(yaw / 2), sy = std::sin(yaw / 2);
  return {sr * cp * cy - cr * sp * sy, cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy,
          cr * cp * cy + sr * sp * sy};
}

TEST(Runtime, BodyFrameCommandsAreInDroneCansAxes) {
  for (const bool frd : {true, false}) {
    host::CanConfig c = host::load_can_config(kConfig);
    c.commands.frame = frd ? hal::can::CommandFrame::frd : hal::can::CommandFrame::flu;
    Rig r(test_options(), c);
    ASSERT_GT(r.start_until_active(), 0);
    r.steps(300);
    std::uint8_t tid = 0;
    auto look = [&](const std::array<double, 4>& q_xyzw) {
      for (const CanFrame& f : angular_command_frames<double>(5, tid++, 0, 2, q_xyzw)) r.peer.node->send(f);
      r.steps(50);
      const auto& ctl = r.runtime.controller();
      const Mat3<double> on_vehicle = ctl.base_estimator().motion().pose.R.transpose() * ctl.setpoint().goal() *
                                      ctl.home_orientation().transpose();
      return Vec3<double>(on_vehicle.col(0));  // the camera's forward axis on the vehicle
    };
    const double a = 30 * kPi / 180, tol = 2e-3;  // float16 on the wire
    const Vec3<double> down = look(frd_euler_xyzw(0, -a, 0));
    const Vec3<double> right = look(frd_euler_xyzw(0, 0, a));
    const double s = frd ? 1 : -1;  // the same frames read in the loop's axes: up and left
    EXPECT_NEAR(down.z(), -s * std::sin(a), tol) << "frd " << frd;
    EXPECT_NEAR(down.x(), std::cos(a), tol);
    EXPECT_NEAR(right.y(), -s * std::sin(a), tol) << "frd " << frd;
    EXPECT_NEAR(right.x(), std::cos(a), tol);
    EXPECT_EQ(r.runtime.commands_applied(), 2u);
  }
}

// ANGULAR_VELOCITY: the rate quaternion (the rotation of one second) becomes a rate command,
// its rotation vector the pan / tilt / roll rates; a non-unit one is refused; the rate is
// zeroed when no command follows within commands.rate_timeout_ms (500 ms by default).
TEST(Runtime, AngularVelocityCommandsPanAndTimeOut) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(300);  // past the recenter on start
  auto send = [&](std::uint8_t tid, const std::array<double, 4>& q_xyzw) {
    for (const CanFrame& f : angular_command_frames<double>(5, tid, 0, 0, q_xyzw)) r.peer.node->send(f);
  };
  auto heading = [&] {
    const Mat3<double>& G = r.runtime.controller().setpoint().goal();
    return std::atan2(G(1, 0), G(0, 0));
  };
  send(0, {0, 0, 0.5, 0.5});  // norm 0.71: refused (the backend's rate limit still counts it)
  r.steps(100);
  EXPECT_EQ(r.runtime.commands_refused(), 1u);
  EXPECT_EQ(r.runtime.commands_applied(), 0u);
  const double h0 = heading();
  // 0.2 rad/s of pan to the left: the rotation of 0.2 rad about DroneCAN's z (down) in one
  // second is a turn to the right, so -0.2 rad about z.
  const std::array<double, 4> pan{0, 0, -std::sin(0.1), std::cos(0.1)};
  std::uint8_t tid = 1;
  for (int k = 0; k < 4; ++k) {  // every 100 ms for 0.4 s
    send(tid++, pan);
    r.steps(100);
  }
  EXPECT_EQ(r.runtime.controller().outputs().mode, control::Mode::rate);
  EXPECT_EQ(r.runtime.commands_applied(), 4u);
  EXPECT_NEAR(heading() - h0, 0.2 * 0.4, 0.2 * 0.001);  // the goal pans at the rate (within a tick)
  EXPECT_EQ(r.runtime.rate_timeouts(), 0u);
  r.steps(450);  // 550 ms after the last command (sent at 0.3 s)
  EXPECT_EQ(r.runtime.rate_timeouts(), 1u);
  const double h1 = heading();
  EXPECT_NEAR(h1 - h0, 0.2 * (0.3 + 0.5), 0.2 * 0.002);  // held until 500 ms after it, within two ticks
  r.steps(200);
  EXPECT_EQ(heading(), h1);  // stopped
  EXPECT_EQ(r.runtime.controller().outputs().mode, control::Mode::rate);
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
}

TEST(Runtime, ShutdownSendsZeroTorqueThenExitMotorMode) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(20);
  r.peer.clear();
  r.runtime.shutdown();
  r.peer.process();
  const std::vector<std::uint32_t> want{1, 2, 3, 0x101, 0x102, 0x103};
  EXPECT_EQ(r.peer.order, want);
  EXPECT_TRUE(all_zero(r.peer.last_torque));
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::inactive);
}

TEST(Runtime, RefusedConfigurationIsAnError) {
  host::CanConfig c = host::load_can_config(kConfig);
  c.controller.rate_natural_frequency_hz = 400;  // above rate_hz / 10
  Rig r(test_options(), c);
  EXPECT_NE(r.runtime.error().find("tuning.rate_natural_frequency_hz"), std::string::npos) << r.runtime.error();
}

TEST(Runtime, SummaryJsonHasTheFields) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  r.steps(30);
  const nlohmann::json s = nlohmann::json::parse(rt::summary_json(r.runtime, rt::LoopStats{}, {}));
  for (const char* k : {"ticks", "period_jitter", "lateness", "missed_deadlines", "imu_to_torque_latency",
                        "supervisor_events", "final_state", "backend", "bus", "bus_off", "realtime", "joints", "imu"})
    EXPECT_TRUE(s.contains(k)) << k;
  EXPECT_EQ(s["final_state"], "active");
  EXPECT_EQ(s["bus"]["state"], "error_active");
  EXPECT_GT(s["ticks"].get<int>(), 30);
  EXPECT_FALSE(rt::summary_text(r.runtime, rt::LoopStats{}, {}).empty());
}

// The compute part of IMU-in to torque-out on this host: Runtime::tick() (poll, the
// controller's tick, the torque frames) over the loopback bus, timed with CLOCK_MONOTONIC.
// Printed for docs/performance.md; the bound only catches a gross regression on a shared machine.
TEST(RuntimeTiming, TickDurationOnThisHost) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  rt::Histogram h;
  for (int i = 0; i < 5000; ++i) {
    r.peer.send_imu();
    const hal::TimeNs t0 = hal::posix::monotonic_now_ns();
    r.runtime.tick();
    h.record(hal::posix::monotonic_now_ns() - t0);
    r.peer.process();
    r.clock.advance_ms(1);
  }
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
  std::printf("Runtime::tick() on this host (test build, -O1 tests / -O2 library): p50 %.1f us, p99 %.1f us, max %.1f us\n",
              double(h.percentile(0.5)) * 1e-3, double(h.percentile(0.99)) * 1e-3, double(h.max()) * 1e-3);
  EXPECT_LT(h.percentile(0.5), 200'000);
}

// ---- the OS loop (run_loop) on the loopback bus and the real clock -----------------------------

using BigNet = hal::LoopbackNetwork<2, 4096, 16>;

/// run_loop for seconds with the given trigger; the peer stays silent (the controller stays
/// inactive), its queue keeps everything the runtime sent.
struct LoopRun {
  explicit LoopRun(rt::Trigger trigger, double seconds)
      : config(host::load_can_config(kConfig)), net(&clock), ours(net.attach(true)), peer(net.attach(true)),
        model(host::load_urdf_file(config.model).model<3>()), runtime(*ours, clock, config, model, options(trigger, seconds)) {
    rt::run_loop(runtime, *ours, stats);
    hal::ReceivedFrame rf;
    while (peer->receive(rf, 0) == hal::BusStatus::ok)
      if (!rf.frame.extended) sent.push_back(rf.frame);
  }
  static rt::Options options(rt::Trigger trigger, double seconds) {
    rt::Options o;
    o.trigger = trigger;
    o.duration_s = seconds;
    return o;
  }
  hal::posix::MonotonicClock clock;
  host::CanConfig config;
  BigNet net;
  BigNet::Node* ours;
  BigNet::Node* peer;
  Model<double, 3> model;
  rt::Runtime runtime;
  rt::LoopStats stats;
  std::vector<CanFrame> sent;
};

bool is_exit(const CanFrame& f) { return f.len == 8 && f.data[6] == 0xFF && f.data[7] == 0xFD && f.data[0] == 0xFF; }

TEST(RunLoop, TimerTicksAtTheRateAndEndsWithZeroTorqueThenExit) {
  LoopRun r(rt::Trigger::timer, 0.3);
  EXPECT_GE(r.runtime.ticks(), 100u);  // 300 at 1 kHz; a loaded machine misses many (the rate is measured in docs/performance.md, not here)
  EXPECT_LE(r.runtime.ticks(), 301u);
  EXPECT_EQ(r.stats.jitter.count() + 1, r.runtime.ticks());
  EXPECT_EQ(r.stats.stop_signal, 0);
  ASSERT_GE(r.sent.size(), 6u);
  const std::size_t n = r.sent.size();
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_FALSE(is_exit(r.sent[n - 6 + k])) << "the zero-torque frames first";
    EXPECT_TRUE(is_exit(r.sent[n - 3 + k])) << "then FF..FD";
  }
  const nlohmann::json s = nlohmann::json::parse(rt::summary_json(r.runtime, r.stats, {}));
  EXPECT_EQ(s["stopped_by"], "duration");
  EXPECT_EQ(s["trigger"], "timer");
}

TEST(RunLoop, ImuTriggerFallsBackToThePeriodWithoutRawImu) {
  LoopRun r(rt::Trigger::imu, 0.2);
  // No RawIMU at all: every tick is a fallback tick, 1.5 periods apart (133 in 0.2 s; a loaded
  // machine, other tests running beside this one, has given 52): never faster than that.
  EXPECT_EQ(r.stats.imu_ticks, 0u);
  EXPECT_EQ(r.stats.missed_deadlines, r.runtime.ticks());
  EXPECT_GE(r.runtime.ticks(), 30u);
  EXPECT_LE(r.runtime.ticks(), 135u);
}

// ---- no heap in the tick ----------------------------------------------------------------------

struct Counts {
  unsigned long news, mallocs;
  static Counts now() { return {alloc_hook::news.load(), alloc_hook::mallocs.load()}; }
};

void* volatile g_sink = nullptr;

TEST(RuntimeAllocation, HooksSeeAStdVector) {
  const Counts before = Counts::now();
  {
    std::vector<int> v(100, 1);
    g_sink = v.data();
  }
  EXPECT_EQ(Counts::now().news, before.news + 1);
}

TEST(RuntimeAllocation, TicksThroughEveryStateTouchNoHeap) {
  Rig r;
  ASSERT_GT(r.start_until_active(), 0);
  unsigned long news = 0, mallocs = 0, eigen = 0;
  auto measured_steps = [&](int n) {
    for (int i = 0; i < n; ++i) {
      r.peer.send_imu();
      const Counts before = Counts::now();
      const unsigned long e0 = alloc_hook::eigen_failures.load();
      Eigen::internal::set_is_malloc_allowed(false);
      r.runtime.tick();
      Eigen::internal::set_is_malloc_allowed(true);
      const Counts after = Counts::now();
      news += after.news - before.news;
      mallocs += after.mallocs - before.mallocs;
      eigen += alloc_hook::eigen_failures.load() - e0;
      r.peer.process();
      r.clock.advance_ms(1);
    }
  };
  measured_steps(1000);                 // active
  r.peer.imu_on = false;
  measured_steps(30);                   // imu_timeout: fault, disable
  r.peer.imu_on = true;
  measured_steps(200);                  // auto recovery
  r.ours->force_bus_off();
  measured_steps(100);                  // bus-off, recover()
  EXPECT_EQ(r.runtime.controller().state(), Lifecycle::active);
  EXPECT_GE(r.runtime.event_count(), 3u);
  EXPECT_EQ(news, 0u);
  EXPECT_EQ(mallocs, 0u);
  EXPECT_EQ(eigen, 0u);
}

}  // namespace
