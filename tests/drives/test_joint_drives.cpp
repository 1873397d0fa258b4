// CanJointDrives and the dispatcher over the loopback bus, against a peer that speaks like the
// devices (frames made with hal/protocols/ codecs): bit-exact command frames (MIT torque,
// GM6020 groups, ODrive Set_Input_Torque), enable/disable frames, replies mapped with
// direction, zero offset and gear, GM6020 unwrap, timeouts, faults, unknown and hostile
// frames, bus-off. float and double; tolerances per scalar.
#include "drives_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace {

using namespace drives_test;
using hal::BusStatus;
using hal::DriveFault;
using hal::drives::ConfigError;
using protocols::Reject;

template <typename S> class JointDrives : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(JointDrives, Scalars);

template <typename S> hal::VecN<S, 3> torques(double a, double b, double c) { return hal::VecN<S, 3>(S(a), S(b), S(c)); }

const CanFrame* find(const std::vector<CanFrame>& frames, std::uint32_t id) {
  for (const CanFrame& f : frames)
    if (f.id == id) return &f;
  return nullptr;
}
/// The drive frames (standard IDs) of a batch: the DroneCAN NodeStatus / Status are extended.
std::vector<CanFrame> standard(const std::vector<CanFrame>& frames) {
  std::vector<CanFrame> out;
  for (const CanFrame& f : frames)
    if (!f.extended) out.push_back(f);
  return out;
}
std::size_t count_id(const std::vector<CanFrame>& frames, std::uint32_t id) {
  std::size_t n = 0;
  for (const CanFrame& f : frames) n += f.id == id ? 1 : 0;
  return n;
}
using Bytes = std::vector<std::uint8_t>;

// ---- configuration -------------------------------------------------------------------------

TYPED_TEST(JointDrives, ReferenceConfigurationIsAccepted) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  EXPECT_EQ(rig.backend.config_error(), ConfigError::none);
}

TYPED_TEST(JointDrives, BadConfigurationsAreRefusedAndSendNothing) {
  using S = TypeParam;
  struct Case {
    const char* what;
    void (*edit)(hal::can::SystemConfig<S, 3>&);
    ConfigError expected;
  };
  const Case cases[] = {
      {"direction 0.5", [](auto& c) { c.joints[0].direction = S(0.5); }, ConfigError::bad_direction},
      {"gear 0", [](auto& c) { c.joints[1].gear_ratio = S(0); }, ConfigError::bad_gear_ratio},
      {"gear NaN", [](auto& c) { c.joints[1].gear_ratio = std::numeric_limits<S>::quiet_NaN(); }, ConfigError::bad_gear_ratio},
      {"kt -1", [](auto& c) { c.joints[2].torque_constant = S(-1); }, ConfigError::bad_torque_constant},
      {"timeout 0", [](auto& c) { c.joints[2].timeout_ns = 0; }, ConfigError::bad_timeout},
      {"MIT id = master", [](auto& c) { c.joints[0].mit_master_id = 1; }, ConfigError::bad_mit_id},
      {"GM6020 id 8", [](auto& c) { c.joints[1].gm6020_id = 8; }, ConfigError::bad_gm6020_id},
      {"GM6020 twice", [](auto& c) { c.joints[2] = c.joints[1]; }, ConfigError::gm6020_duplicate},
      {"GM6020 mixed modes in a group",
       [](auto& c) {
         c.joints[2] = c.joints[1];
         c.joints[2].gm6020_id = 3;
         c.joints[2].gm6020_mode = hal::can::Gm6020Mode::current;
       },
       ConfigError::gm6020_mixed_group},
      {"ODrive node 64", [](auto& c) { c.joints[2].odrive_node = 64; }, ConfigError::bad_odrive_node},
      {"ODrive twice", [](auto& c) { c.joints[1] = c.joints[2]; }, ConfigError::odrive_duplicate},
      {"MIT reply on a GM6020 feedback ID", [](auto& c) { c.joints[0].mit_master_id = 0x206; }, ConfigError::id_collision},
      {"MIT command on the GM6020 group ID", [](auto& c) { c.joints[0].mit_id = 0x1FF; }, ConfigError::id_collision},
      {"MIT reply inside the ODrive node's IDs", [](auto& c) { c.joints[0].mit_master_id = 0x61; }, ConfigError::id_collision},
      {"two Damiao motors one reply byte",
       [](auto& c) {
         c.joints[1] = c.joints[0];
         c.joints[1].mit_id = 0x21;  // low nibble 1, same as motor 1 on the same master ID
       },
       ConfigError::mit_ambiguous},
  };
  for (const Case& k : cases) {
    auto config = reference_config<S>();
    k.edit(config);
    Rig<S> rig(config);
    EXPECT_EQ(rig.backend.drives().config_error(), k.expected) << k.what;
    EXPECT_FALSE(rig.backend.drives().enable()) << k.what;
    rig.backend.drives().disable();
    rig.backend.drives().command_torque(torques<S>(1, 1, 1));
    rig.backend.drives().send_commands(rig.clock.t);
    EXPECT_TRUE(rig.sent().empty()) << k.what;
  }
}

// ---- command frames, bit for bit -----------------------------------------------------------

TYPED_TEST(JointDrives, EnableSendsMotorModeAndOdriveClosedLoop) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  ASSERT_TRUE(rig.backend.drives().enable());
  const auto frames = rig.sent();
  ASSERT_EQ(frames.size(), 3u);  // MIT FC; ODrive mode + state; GM6020 has no enable frame
  EXPECT_EQ(frames[0].id, 1u);
  EXPECT_EQ(bytes_of(frames[0]), (Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC}));
  EXPECT_EQ(frames[1].id, 0x6Bu);  // 3 << 5 | Set_Controller_Mode
  EXPECT_EQ(bytes_of(frames[1]), (Bytes{1, 0, 0, 0, 1, 0, 0, 0}));  // torque, passthrough
  EXPECT_EQ(frames[2].id, 0x67u);  // Set_Axis_State
  EXPECT_EQ(bytes_of(frames[2]), (Bytes{8, 0, 0, 0, 0, 0, 0, 0}));  // CLOSED_LOOP_CONTROL
  EXPECT_TRUE(rig.backend.drives().enabled());
}

TYPED_TEST(JointDrives, DamiaoInErrorIsClearedBeforeEnable) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.peer_send(damiao_reply<S>(S(0), S(0), S(0), 0xA));
  rig.poll();
  ASSERT_TRUE(rig.backend.drives().enable());
  const auto frames = rig.sent();
  ASSERT_GE(frames.size(), 2u);
  EXPECT_EQ(bytes_of(frames[0]), (Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFB}));
  EXPECT_EQ(bytes_of(frames[1]), (Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC}));
}

TYPED_TEST(JointDrives, DisableSendsExitIdleAndZeroGroup) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  ASSERT_TRUE(rig.backend.drives().enable());
  rig.sent();
  rig.backend.drives().disable();
  const auto frames = rig.sent();
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(bytes_of(*find(frames, 1)), (Bytes{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFD}));
  EXPECT_EQ(bytes_of(*find(frames, 0x67)), (Bytes{1, 0, 0, 0, 0, 0, 0, 0}));  // IDLE
  EXPECT_EQ(bytes_of(*find(frames, 0x1FF)), (Bytes{0, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_FALSE(rig.backend.drives().enabled());
}

TYPED_TEST(JointDrives, TorqueFramesAreBitExact) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  ASSERT_TRUE(rig.backend.drives().enable());
  rig.sent();
  // Joint 2: 0.741 * 0.75 N m through gear 1.5 = 0.3705 N m at the motor = 0.5 A.
  rig.backend.drives().command_torque(torques<S>(1.5, 0.741 * 0.75, 2.0));
  rig.backend.send_commands(rig.clock.t);
  const auto frames = standard(rig.sent());
  ASSERT_EQ(frames.size(), 3u);
  // MIT: motor torque = -1 * 1.5 / 2 = -0.75 N m; t = (int)((-0.75 + 10) * 4095 / 20) = 1893
  // = 0x765; p = 0 -> 0x7FFF, v = 0 -> 0x7FF, kp = kd = 0.
  const CanFrame* m = find(frames, 1);
  ASSERT_NE(m, nullptr);
  EXPECT_EQ(bytes_of(*m), (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0x65}));
  // GM6020 voltage mode, no feedback yet (omega 0): V = 1.8 ohm * 0.5 A = 0.9 V = 1125 counts
  // of 24/30000 V = 0x0465 in slot 2 of group 0x1FF.
  const CanFrame* g = find(frames, 0x1FF);
  ASSERT_NE(g, nullptr);
  EXPECT_EQ(bytes_of(*g), (Bytes{0x00, 0x00, 0x04, 0x65, 0x00, 0x00, 0x00, 0x00}));
  // ODrive: -1 * 2 / 4 = -0.5 N m = float 0xBF000000, little-endian.
  const CanFrame* o = find(frames, 0x6E);
  ASSERT_NE(o, nullptr);
  EXPECT_EQ(bytes_of(*o), (Bytes{0x00, 0x00, 0x00, 0xBF, 0, 0, 0, 0}));
}

TYPED_TEST(JointDrives, Gm6020VoltageModelUsesTheFedBackSpeed) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.peer_send(gm6020_feedback<S>(2, 1000, 60));  // 60 rpm = 2 pi rad/s at the motor
  rig.poll();
  ASSERT_TRUE(rig.backend.drives().enable());
  rig.backend.drives().command_torque(torques<S>(0, 0.741 * 0.75, 0));
  rig.backend.send_commands(rig.clock.t);
  const auto frames = standard(rig.sent());
  const CanFrame* g = find(frames, 0x1FF);
  ASSERT_NE(g, nullptr);
  // V = R I + ke omega = 1.8 * 0.5 + 0.741 * 2 pi = 5.5558 V -> round(6944.8) = 6945 = 0x1B21.
  const long expected = std::lround((1.8 * 0.5 + 0.741 * 2 * kPi) / (24.0 / 30000.0));
  ASSERT_EQ(expected, 6945);
  EXPECT_EQ(bytes_of(*g), (Bytes{0x00, 0x00, 0x1B, 0x21, 0x00, 0x00, 0x00, 0x00}));
}

TYPED_TEST(JointDrives, Gm6020CurrentModeAndSecondGroup) {
  using S = TypeParam;
  auto config = reference_config<S>();
  config.joints[1].gm6020_mode = hal::can::Gm6020Mode::current;
  config.joints[2] = config.joints[1];
  config.joints[2].gm6020_id = 6;
  config.joints[2].gm6020_mode = hal::can::Gm6020Mode::voltage;
  config.joints[2].gear_ratio = S(1);
  config.joints[2].zero_offset = S(0);
  Rig<S> rig(config);
  ASSERT_EQ(rig.backend.config_error(), ConfigError::none);
  ASSERT_TRUE(rig.backend.drives().enable());
  rig.sent();
  rig.backend.drives().command_torque(torques<S>(0, 0.741 * 0.75, -0.741 * 0.5));
  rig.backend.send_commands(rig.clock.t);
  const auto frames = standard(rig.sent());
  // Current: 0.5 A / (3/16384 A) = 2730.67 -> 2731 = 0x0AAB in slot 2 of 0x1FE.
  const CanFrame* c = find(frames, 0x1FE);
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(bytes_of(*c), (Bytes{0x00, 0x00, 0x0A, 0xAB, 0x00, 0x00, 0x00, 0x00}));
  // Voltage, motor 6 (slot 2 of 0x2FF): -0.5 A * 1.8 = -0.9 V = -1125 = 0xFB9B.
  const CanFrame* v = find(frames, 0x2FF);
  ASSERT_NE(v, nullptr);
  EXPECT_EQ(bytes_of(*v), (Bytes{0x00, 0x00, 0xFB, 0x9B, 0x00, 0x00, 0x00, 0x00}));
  EXPECT_EQ(find(frames, 0x1FF), nullptr);
}

TYPED_TEST(JointDrives, TorqueIsClampedAndNonFiniteSentAsZero) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  ASSERT_TRUE(rig.backend.drives().enable());
  rig.sent();
  const S nan = std::numeric_limits<S>::quiet_NaN();
  const S inf = std::numeric_limits<S>::infinity();
  rig.backend.drives().command_torque(hal::VecN<S, 3>(S(100), nan, inf));
  rig.backend.send_commands(rig.clock.t);
  const auto frames = standard(rig.sent());
  // Joint 1 limited to max_torque 5 (its range is 10 * 2 = 20): motor -2.5 N m -> 1535 = 0x5FF.
  EXPECT_EQ(bytes_of(*find(frames, 1)), (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x05, 0xFF}));
  EXPECT_EQ(bytes_of(*find(frames, 0x1FF)), (Bytes{0, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(bytes_of(*find(frames, 0x6E)), (Bytes{0, 0, 0, 0, 0, 0, 0, 0}));  // +0.0f
  EXPECT_EQ(rig.backend.drives().counters(0).torque_clamped, 1u);
  EXPECT_EQ(rig.backend.drives().counters(1).torque_not_finite, 1u);
  EXPECT_EQ(rig.backend.drives().counters(2).torque_not_finite, 1u);

  // The MIT range binds when it is below max_torque: t_max 10 through gear 0.25 = 2.5 N m.
  auto config = reference_config<S>();
  config.joints[0].gear_ratio = S(0.25);
  Rig<S> rig2(config);
  using Drives = hal::drives::CanJointDrives<S, 3>;
  EXPECT_EQ(Drives::joint_torque_limit(config.joints[0]), S(2.5));
  ASSERT_TRUE(rig2.backend.drives().enable());
  rig2.sent();
  rig2.backend.drives().command_torque(torques<S>(-4, 0, 0));
  rig2.backend.send_commands(rig2.clock.t);
  // motor = -1 * -2.5 / 0.25 = +10 = the top of the range: 4095 = 0xFFF.
  EXPECT_EQ(bytes_of(*find(rig2.sent(), 1)), (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x0F, 0xFF}));
  EXPECT_EQ(rig2.backend.drives().counters(0).torque_clamped, 1u);

  // A huge GM6020 voltage is clamped at 30000 counts.
  config = reference_config<S>();
  config.joints[1].max_torque = S(100);
  Rig<S> rig3(config);
  ASSERT_TRUE(rig3.backend.drives().enable());
  rig3.sent();
  rig3.backend.drives().command_torque(torques<S>(0, -100, 0));
  rig3.backend.send_commands(rig3.clock.t);
  EXPECT_EQ(bytes_of(*find(rig3.sent(), 0x1FF)), (Bytes{0, 0, 0x8A, 0xD0, 0, 0, 0, 0}));  // -30000
  EXPECT_EQ(rig3.backend.drives().counters(1).torque_clamped, 1u);
}

TYPED_TEST(JointDrives, DisabledDrivesPollMitWithZeroTorqueAndGateTheRest) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.backend.drives().command_torque(torques<S>(1, 1, 1));
  rig.backend.send_commands(rig.clock.t);
  const auto frames = standard(rig.sent());
  ASSERT_EQ(frames.size(), 2u);
  EXPECT_EQ(bytes_of(*find(frames, 1)), (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF}));  // t = 0
  EXPECT_EQ(bytes_of(*find(frames, 0x1FF)), (Bytes{0, 0, 0, 0, 0, 0, 0, 0}));
  EXPECT_EQ(find(frames, 0x6E), nullptr);
}

TYPED_TEST(JointDrives, OdriveEstimatesAreRequestedAtTheConfiguredRate) {
  using S = TypeParam;
  auto config = reference_config<S>();
  config.joints[2].odrive_request_interval_ns = 5'000'000;
  Rig<S> rig(config);
  std::size_t requests = 0;
  for (int ms = 0; ms <= 10; ++ms) {
    rig.backend.send_commands(rig.clock.t);
    for (const CanFrame& f : rig.sent())
      if (f.id == 0x69) {
        EXPECT_TRUE(f.rtr);
        EXPECT_EQ(f.len, 8);
        ++requests;
      }
    rig.clock.advance_ms(1);
  }
  EXPECT_EQ(requests, 3u);  // at 0, 5 and 10 ms
  // Without an interval nothing is requested (the ODrive sends them cyclically).
  Rig<S> quiet(reference_config<S>());
  quiet.backend.send_commands(quiet.clock.t);
  EXPECT_EQ(count_id(quiet.sent(), 0x69), 0u);
}

// ---- replies mapped into joint states ------------------------------------------------------

TYPED_TEST(JointDrives, MitReplyWithDirectionOffsetAndGear) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.clock.advance_ms(3);
  const TimeNs sent_at = rig.clock.t;
  rig.peer_send(damiao_reply<S>(S(1), S(2), S(0.5)));
  rig.clock.advance_ms(1);
  rig.poll();
  const auto s = rig.states();
  const mit::Limits<S> l = mit::dm4310_24v<S>();
  const double p_step = 2 * double(l.p_max) / 65535, v_step = 2 * double(l.v_max) / 4095, t_step = 2 * double(l.t_max) / 4095;
  // joint = -1 * (motor - 0.3) / 2; the codec truncates, so within one step of the motor value.
  EXPECT_NEAR(double(s[0].position), -(1.0 - 0.3) / 2, p_step / 2 + 1e-6);
  EXPECT_NEAR(double(s[0].velocity), -2.0 / 2, v_step / 2 + 1e-6);
  EXPECT_NEAR(double(s[0].torque), -0.5 * 2, t_step * 2 + 1e-6);
  EXPECT_EQ(double(s[0].temperature), 35.0);  // the hotter of MOSFET 30 and rotor 35
  EXPECT_TRUE(s[0].valid);
  EXPECT_EQ(s[0].fault, DriveFault::none);
  EXPECT_EQ(s[0].timestamp_ns, sent_at);  // receive time, not poll time
  EXPECT_EQ(rig.backend.drives().counters(0).rx.accepted, 1u);
  EXPECT_FALSE(s[1].valid);
  EXPECT_EQ(s[1].fault, DriveFault::communication);
}

TYPED_TEST(JointDrives, MitPositionIsUnwrappedPastItsRange) {
  using S = TypeParam;
  // The reply's position holds +-12.5 rad (DM4310 24 V): a motor that turns on reappears at the
  // other end. Motor angles as the motor sends them, and as the unwrapped sequence reads them;
  // joint = -1 * (motor - 0.3) / 2 (the reference joint 1).
  const double span = 25.0, p_step = span / 65535;
  const double sent[] = {12.0, 12.4, -12.4, -11.0, 0.0, 12.4, -12.4, 12.4, 0.0, -12.4, 12.4};
  const double unwrapped[] = {12.0, 12.4, 12.6, 14.0, 25.0, 37.4, 37.6, 37.4, 25.0, 12.6, 12.4};
  const auto joint = [](double motor) { return -(motor - 0.3) / 2; };
  Rig<S> rig(reference_config<S>());
  for (std::size_t i = 0; i < std::size(sent); ++i) {
    rig.peer_send(damiao_reply<S>(S(sent[i]), S(0), S(0)));
    rig.poll();
    EXPECT_NEAR(double(rig.states()[0].position), joint(unwrapped[i]), p_step) << i;
  }
  // Backwards below the range from a fresh rig: -12 then 12.4 is one span down.
  Rig<S> back(reference_config<S>());
  back.peer_send(damiao_reply<S>(S(-12.0), S(0), S(0)));
  back.peer_send(damiao_reply<S>(S(12.4), S(0), S(0)));
  back.poll();
  EXPECT_NEAR(double(back.states()[0].position), joint(-12.6), p_step);
  // Many turns in steps of 2 rad (a continuous yaw): each reply is absolute within the range, so
  // the error stays one code step, in float too.
  Rig<S> spin(reference_config<S>());
  double motor = 0;
  for (int k = 0; k < 1000; ++k) {
    motor += 2.0;
    const double in_range = motor - span * std::floor((motor + 12.5) / span);
    spin.peer_send(damiao_reply<S>(S(in_range), S(0), S(0)));
    spin.poll();
  }
  EXPECT_NEAR(double(spin.states()[0].position), joint(motor), p_step + std::abs(joint(motor)) * (sizeof(S) == 4 ? 2e-7 : 1e-15));
  // The first reply is put in the span nearest the zero offset: with the zero at 12 rad, a motor
  // just past the range's end (sent as -12.4) is 0.6 rad past the zero, not 24.4 rad before it.
  auto c = reference_config<S>();
  c.joints[0].zero_offset = S(12);
  Rig<S> near_end(c);
  near_end.peer_send(damiao_reply<S>(S(-12.4), S(0), S(0)));
  near_end.poll();
  EXPECT_NEAR(double(near_end.states()[0].position), -(12.6 - 12) / 2, p_step);
}

TYPED_TEST(JointDrives, Gm6020FeedbackMapping) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.peer_send(gm6020_feedback<S>(2, 2048, -120, 1000, 41));
  rig.poll();
  const auto s = rig.states()[1];
  ASSERT_TRUE(s.valid);
  const double tol = tight<S>() * 10;
  EXPECT_NEAR(double(s.position), (2048 * 2 * kPi / 8192 - 1) / 1.5, tol);
  EXPECT_NEAR(double(s.velocity), -120 * 2 * kPi / 60 / 1.5, tol * 10);
  EXPECT_NEAR(double(s.torque), 1000 * 3.0 / 16384 * 0.741 * 1.5, tol);
  EXPECT_EQ(double(s.temperature), 41.0);
}

TYPED_TEST(JointDrives, Gm6020AngleIsUnwrappedAcrossTheTurn) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  // Motor counts as the unwrapped sequence should read them. The first reading is put in the
  // turn nearest the zero offset (1 rad = 1304 counts): 8100 is -92 counts, not +8100, so a
  // joint resting just below its zero does not read a turn away (and trip its limit).
  const std::uint16_t raw[] = {8100, 50, 8150, 100, 4000, 7000, 8191, 0, 8191, 10};
  const long unwrapped[] = {8100 - 8192, 50, 8150 - 8192, 100, 4000, 7000, 8191, 8192, 8191, 8192 + 10};
  const double tol = (sizeof(S) == 4 ? 2e-6 : 1e-13) * 20;
  for (std::size_t i = 0; i < std::size(raw); ++i) {
    rig.peer_send(gm6020_feedback<S>(2, raw[i], 0));
    rig.poll();
    const double expected = (double(unwrapped[i]) * 2 * kPi / 8192 - 1) / 1.5;
    EXPECT_NEAR(double(rig.states()[1].position), expected, tol) << i;
  }
  // Backwards below zero from the start of a fresh rig: 50 then 8100 is -1 turn.
  Rig<S> back(reference_config<S>());
  back.peer_send(gm6020_feedback<S>(2, 50, 0));
  back.peer_send(gm6020_feedback<S>(2, 8100, 0));
  back.poll();
  EXPECT_NEAR(double(back.states()[1].position), ((8100.0 - 8192) * 2 * kPi / 8192 - 1) / 1.5, tol);
  // Many turns in steps of a quarter turn: continuous and within float resolution.
  Rig<S> spin(reference_config<S>());
  long counts = 0;
  for (int k = 0; k < 4000; ++k) {
    counts += 2048;
    spin.peer_send(gm6020_feedback<S>(2, static_cast<std::uint16_t>(counts % 8192), 0));
    spin.poll();
  }
  const double expected = (double(counts) * 2 * kPi / 8192 - 1) / 1.5;
  EXPECT_NEAR(double(spin.states()[1].position), expected, expected * (sizeof(S) == 4 ? 1e-6 : 1e-14));
}

TYPED_TEST(JointDrives, OdriveEstimatesHeartbeatAndTemperature) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.peer_send(odrive_heartbeat(3, 0, 8));
  rig.peer_send(odrive_estimates<S>(3, S(0.25), S(1)));
  od::Message<S> t;
  t.node = 3;
  t.cmd = od::Cmd::get_temperature;
  t.fet_temperature = S(45);
  t.motor_temperature = S(52.5);
  CanFrame tf;
  od::encode(t, tf);
  rig.peer_send(tf);
  rig.poll();
  auto s = rig.states()[2];
  ASSERT_TRUE(s.valid);
  const double tol = tight<S>() * 4;
  EXPECT_NEAR(double(s.position), -(0.25 * 2 * kPi) / 4, tol);  // turns -> rad, direction -1, gear 4
  EXPECT_NEAR(double(s.velocity), -(2 * kPi) / 4, tol);
  EXPECT_EQ(double(s.temperature), 52.5);
  EXPECT_EQ(s.fault, DriveFault::none);
  EXPECT_EQ(rig.backend.drives().odrive_axis_state(2), 8);
  rig.peer_send(odrive_heartbeat(3, 0x100, 1));
  rig.poll();
  s = rig.states()[2];
  EXPECT_EQ(s.fault, DriveFault::other);
  EXPECT_EQ(s.fault_code, 0x100u);
  EXPECT_EQ(rig.backend.drives().odrive_axis_state(2), 1);
}

TYPED_TEST(JointDrives, JointsTimeOutAndRecover) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());  // timeout 20 ms
  rig.peer_send(damiao_reply<S>(S(0), S(0), S(0)));
  rig.poll();
  rig.clock.advance_ms(19.9);
  EXPECT_TRUE(rig.states()[0].valid);
  rig.clock.advance_ms(0.2);
  auto s = rig.states()[0];
  EXPECT_FALSE(s.valid);
  EXPECT_EQ(s.fault, DriveFault::communication);
  EXPECT_EQ(rig.backend.drives().counters(0).timeouts, 1u);
  rig.peer_send(damiao_reply<S>(S(0), S(0), S(0)));
  rig.poll();
  s = rig.states()[0];
  EXPECT_TRUE(s.valid);
  EXPECT_EQ(s.fault, DriveFault::none);
}

TYPED_TEST(JointDrives, DriveFaultsAreMappedAndKeepTheRawCode) {
  using S = TypeParam;
  struct Case {
    std::uint8_t nibble;
    DriveFault fault;
  };
  const Case damiao[] = {{0x0, DriveFault::none},          {0x1, DriveFault::none},
                         {0x8, DriveFault::over_voltage},  {0x9, DriveFault::under_voltage},
                         {0xA, DriveFault::over_current},  {0xB, DriveFault::over_temperature},
                         {0xC, DriveFault::over_temperature}, {0xD, DriveFault::communication},
                         {0xE, DriveFault::other},         {0x5, DriveFault::other}};
  Rig<S> rig(reference_config<S>());
  for (const Case& c : damiao) {
    rig.peer_send(damiao_reply<S>(S(0), S(0), S(0), c.nibble));
    rig.poll();
    const auto s = rig.states()[0];
    EXPECT_TRUE(s.valid);
    EXPECT_EQ(s.fault, c.fault) << int(c.nibble);
    EXPECT_EQ(s.fault_code, c.fault == DriveFault::none ? 0u : c.nibble) << int(c.nibble);
  }
  // CubeMars, 8-byte reply: byte 6 temperature, byte 7 error code.
  auto config = reference_config<S>();
  config.joints[0].mit_variant = mit::Variant::cubemars;
  config.joints[0].mit_limits = mit::ak60_6<S>();
  Rig<S> cm(config);
  mit::Reply<S> r;
  r.motor_id = 1;
  r.has_temperature = true;
  r.temperature_mos = 50;
  r.error = 5;
  CanFrame f;
  mit::encode_reply<S>(0x11, mit::Variant::cubemars, r, mit::ak60_6<S>(), f);
  cm.peer_send(f);
  cm.poll();
  auto s = cm.states()[0];
  EXPECT_EQ(s.fault, DriveFault::encoder);
  EXPECT_EQ(s.fault_code, 5u);
  EXPECT_EQ(double(s.temperature), 50.0);
  r.error = 0;
  mit::encode_reply<S>(0x11, mit::Variant::cubemars, r, mit::ak60_6<S>(), f);
  cm.peer_send(f);
  cm.poll();
  EXPECT_EQ(cm.states()[0].fault, DriveFault::none);
}

// ---- unknown and hostile frames ------------------------------------------------------------

TYPED_TEST(JointDrives, UnconfiguredIdsAreRefusedAndCounted) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.peer_send(raw_frame(0x123, {1, 2, 3}));
  rig.peer_send(gm6020_feedback<S>(3, 100, 0));   // 0x207: GM6020 3 is not configured
  rig.peer_send(odrive_heartbeat(4, 0, 8));       // ODrive node 4 is not configured
  rig.peer_send(raw_frame(0x00FF0107, {0, 0, 0, 0, 0, 0, 0, 0xC0}, true));  // some DroneCAN message
  mit::Reply<S> other;
  other.motor_id = 2;  // on our reply ID, for a motor we do not have
  other.has_temperature = true;
  CanFrame f;
  mit::encode_reply<S>(0x11, mit::Variant::damiao, other, mit::dm4310_24v<S>(), f);
  rig.peer_send(f);
  rig.poll();
  const auto& c = rig.backend.counters();
  EXPECT_EQ(c.frames, 5u);
  EXPECT_EQ(c.unrouted[Reject::unknown_id], 3u);
  EXPECT_EQ(c.unrouted[Reject::unknown_type], 1u);
  EXPECT_EQ(rig.backend.drives().counters(0).rx[Reject::unknown_node], 1u);
  for (const auto& s : rig.states()) EXPECT_FALSE(s.valid);
}

TYPED_TEST(JointDrives, HostileFramesAreRefusedByReason) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.peer_send(raw_frame(0x11, {0x11, 1, 2, 3, 4}));  // Damiao reply of 5 bytes
  CanFrame rtr = raw_frame(0x11, {});
  rtr.rtr = true;
  rtr.len = 8;
  rig.peer_send(rtr);
  rig.peer_send(raw_frame(0x206, {0, 0, 0, 0, 0, 0}));              // GM6020 feedback of 6 bytes
  rig.peer_send(raw_frame(0x206, {0x23, 0x28, 0, 0, 0, 0, 0, 0}));  // angle 9000 > 8191
  rig.peer_send(raw_frame(0x69, {0x00, 0x00, 0xC0, 0x7F, 0, 0, 0, 0}));  // NaN position
  rig.peer_send(raw_frame(0x69, {0, 0, 0, 0}));                     // estimates of 4 bytes
  rig.peer_send(raw_frame(0x6E, {0, 0, 0x80, 0x3F, 0, 0, 0, 0}));   // another master's Set_Input_Torque
  CanFrame req = raw_frame(0x69, {});
  req.rtr = true;
  req.len = 8;
  rig.peer_send(req);  // another master's request
  rig.poll();
  const auto& d = rig.backend.drives();
  EXPECT_EQ(d.counters(0).rx[Reject::wrong_length], 1u);
  EXPECT_EQ(d.counters(0).rx[Reject::remote_frame], 1u);
  EXPECT_EQ(d.counters(1).rx[Reject::wrong_length], 1u);
  EXPECT_EQ(d.counters(1).rx[Reject::out_of_range], 1u);
  EXPECT_EQ(d.counters(2).rx[Reject::not_finite], 1u);
  EXPECT_EQ(d.counters(2).rx[Reject::wrong_length], 1u);
  EXPECT_EQ(d.counters(2).rx[Reject::unknown_id], 1u);
  EXPECT_EQ(d.counters(2).rx[Reject::remote_frame], 1u);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(d.counters(std::size_t(i)).rx.accepted, 0u);
  for (const auto& s : rig.states()) EXPECT_FALSE(s.valid);
}

TYPED_TEST(JointDrives, RandomFramesNeverGiveANonFiniteState) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  std::mt19937 rng(4);
  const std::uint32_t ids[] = {0x11, 0x206, 0x61, 0x69, 0x75, 0x7F, 0x1FF, 0x001, 0x205, 0x0};
  std::uint32_t sent = 0;
  for (int k = 0; k < 20000; ++k) {
    CanFrame f;
    f.extended = rng() % 16 == 0;
    f.id = f.extended ? static_cast<std::uint32_t>(rng()) & 0x1FFFFFFF : ids[rng() % std::size(ids)];
    f.rtr = rng() % 16 == 0;
    f.len = static_cast<std::uint8_t>(rng() % 9);
    for (std::size_t i = 0; i < f.len; ++i) f.data[i] = static_cast<std::uint8_t>(rng());
    rig.peer_send(f);
    ++sent;
    if (k % 50 == 0) {
      rig.poll();
      rig.backend.drives().command_torque(torques<S>(double(rng() % 200) - 100, 0.5, -0.5));
      rig.backend.send_commands(rig.clock.t);
      rig.sent();
      for (const auto& s : rig.states()) {
        ASSERT_TRUE(std::isfinite(s.position) && std::isfinite(s.velocity) && std::isfinite(s.torque) &&
                    std::isfinite(s.temperature));
      }
      if (k % 500 == 0) rig.backend.drives().enable();
      rig.clock.advance_ms(0.1);
    }
  }
  rig.poll();
  const auto& c = rig.backend.counters();
  EXPECT_EQ(c.frames, sent);
  EXPECT_EQ(c.to_drives + c.to_imu + c.to_commands + c.unrouted.accepted + c.unrouted.total_rejected(), c.frames);
  std::uint32_t per_joint = rig.backend.drives().shared_counters().accepted + rig.backend.drives().shared_counters().total_rejected();
  for (std::size_t j = 0; j < 3; ++j)
    per_joint += rig.backend.drives().counters(j).rx.accepted + rig.backend.drives().counters(j).rx.total_rejected();
  EXPECT_EQ(per_joint, c.to_drives);
  EXPECT_GT(rig.backend.drives().counters(0).rx.accepted, 0u);
  EXPECT_GT(rig.backend.drives().counters(1).rx.accepted, 0u);
  EXPECT_GT(rig.backend.drives().counters(2).rx.accepted, 0u);
}

// ---- the dispatcher and the bus ------------------------------------------------------------

TYPED_TEST(JointDrives, PollIsBounded) {
  using S = TypeParam;
  typename Rig<S>::Backend::Options options;
  options.max_frames_per_poll = 64;
  Rig<S> rig(reference_config<S>(), false, options);
  for (int i = 0; i < 100; ++i) rig.peer_send(gm6020_feedback<S>(2, 100, 0));
  rig.poll();
  EXPECT_EQ(rig.backend.counters().frames, 64u);
  EXPECT_EQ(rig.backend.counters().budget_exhausted, 1u);
  EXPECT_EQ(rig.ours->pending(), 36u);
  rig.poll();
  EXPECT_EQ(rig.backend.counters().frames, 100u);
  EXPECT_EQ(rig.backend.counters().to_drives, 100u);
}

TYPED_TEST(JointDrives, BusOffDropsCommandsAndJointsTimeOut) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  rig.peer_send(damiao_reply<S>(S(0), S(0), S(0)));
  rig.peer_send(gm6020_feedback<S>(2, 0, 0));
  rig.peer_send(odrive_estimates<S>(3, S(0), S(0)));
  rig.poll();
  ASSERT_TRUE(rig.backend.drives().enable());
  rig.sent();
  for (const auto& s : rig.states()) EXPECT_TRUE(s.valid);
  rig.ours->force_bus_off();
  rig.backend.drives().command_torque(torques<S>(1, 1, 1));
  rig.backend.send_commands(rig.clock.t);
  EXPECT_TRUE(rig.sent().empty());
  EXPECT_EQ(rig.backend.drives().tx_counters()[BusStatus::bus_off], 3u);  // MIT, GM6020 group, ODrive
  EXPECT_GE(rig.backend.tx_counters()[BusStatus::bus_off], 4u);  // and NodeStatus, Status
  EXPECT_FALSE(rig.backend.drives().enable());
  EXPECT_FALSE(rig.backend.drives().enabled());
  rig.poll();
  EXPECT_EQ(rig.backend.counters().polls_bus_off, 1u);
  EXPECT_EQ(rig.backend.bus_state(), hal::BusState::bus_off);  // no auto recovery by default
  rig.clock.advance_ms(21);
  for (const auto& s : rig.states()) {
    EXPECT_FALSE(s.valid);
    EXPECT_EQ(s.fault, DriveFault::communication);
  }
  // With auto_recover the dispatcher asks the bus to recover.
  typename Rig<S>::Backend::Options options;
  options.auto_recover = true;
  Rig<S> auto_rig(reference_config<S>(), false, options);
  auto_rig.ours->force_bus_off();
  auto_rig.poll();
  EXPECT_EQ(auto_rig.backend.counters().recover_requests, 1u);
  EXPECT_EQ(auto_rig.backend.bus_state(), hal::BusState::error_active);
}

TYPED_TEST(JointDrives, SingleJointBenKatzChain) {
  using S = TypeParam;
  hal::can::SystemConfig<S, 1> config;
  config.joints[0].type = hal::can::DriverType::mit;
  config.joints[0].mit_id = 5;
  config.joints[0].mit_master_id = 0;
  config.joints[0].mit_variant = mit::Variant::ben_katz;
  config.joints[0].mit_limits = mit::ak80_6_v2<S>();
  config.joints[0].gear_ratio = S(6);
  config.joints[0].max_torque = S(50);
  Rig<S, 1> rig(config);
  ASSERT_EQ(rig.backend.config_error(), ConfigError::none);
  mit::Reply<S> r;
  r.motor_id = 5;
  r.position = S(3);
  r.has_vbus = true;
  CanFrame f;
  mit::encode_reply<S>(0, mit::Variant::ben_katz, r, mit::ak80_6_v2<S>(), f);
  rig.peer_send(f);
  rig.poll();
  const auto s = rig.states()[0];
  EXPECT_TRUE(s.valid);
  EXPECT_NEAR(double(s.position), 3.0 / 6, 25.0 / 65535 / 6 + 1e-6);
  ASSERT_TRUE(rig.backend.drives().enable());
  rig.sent();
  rig.backend.drives().command_torque(hal::VecN<S, 1>(S(36)));  // 6 N m at the motor
  rig.backend.send_commands(rig.clock.t);
  const auto frames = standard(rig.sent());
  ASSERT_EQ(frames.size(), 1u);
  // t = (int)((6 + 12) * 4095 / 24) = 3071 = 0xBFF.
  EXPECT_EQ(bytes_of(frames[0]), (Bytes{0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x0B, 0xFF}));
}

}  // namespace
