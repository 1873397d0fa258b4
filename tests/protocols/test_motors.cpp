// The motor-driver codecs (MIT mode, DJI GM6020, ODrive CANSimple) against the known-answer
// frames of tests/protocols/vectors/misc.txt (encode bit for bit, decode back), round trips
// for float and double, and every reject reason of the hostile-bus cases, counted.
#include "vectors.hpp"

#include "protocols/gm6020.hpp"
#include "protocols/mit.hpp"
#include "protocols/odrive.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using gimbal::hal::CanFrame;
using namespace gimbal::protocols;

std::vector<std::uint8_t> bytes_of(const CanFrame& f) { return {f.data.begin(), f.data.begin() + f.len}; }

CanFrame frame(std::uint32_t id, const std::vector<std::uint8_t>& data) {
  CanFrame f;
  f.id = id;
  f.len = static_cast<std::uint8_t>(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) f.data[i] = data[i];
  return f;
}

template <typename S> class Mit : public ::testing::Test {};
template <typename S> class Gm6020 : public ::testing::Test {};
template <typename S> class Odrive : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(Mit, Scalars);
TYPED_TEST_SUITE(Gm6020, Scalars);
TYPED_TEST_SUITE(Odrive, Scalars);

// Tolerance of values printed with 6 significant digits in misc.txt (absolute, the values are < 1).
constexpr double kPrinted = 5e-7;

// ---- MIT mode --------------------------------------------------------------------------------

template <typename S> mit::Limits<S> limits_named(const std::string& name) {
  if (name == "DM4310") return mit::dm4310_24v<S>();
  if (name.rfind("AK80-6", 0) == 0) return mit::ak80_6_v2<S>();
  throw std::runtime_error("no limits for " + name);
}

TYPED_TEST(Mit, CommandVectorsAreReproducedBitForBitAndDecodeBack) {
  using S = TypeParam;
  const auto m = vectors::misc_matches(
      R"(MIT cmd (\S+(?:\([^)]*\))?) p=(\S+) v=(\S+) kp=(\S+) kd=(\S+) t=(\S+): ([0-9A-F ]+))");
  ASSERT_EQ(m.size(), 3u);
  for (const auto& v : m) {
    const mit::Limits<S> l = limits_named<S>(v[1]);
    const mit::Command<S> c{S(std::stod(v[2])), S(std::stod(v[3])), S(std::stod(v[4])), S(std::stod(v[5])), S(std::stod(v[6]))};
    CanFrame f;
    ASSERT_EQ(mit::encode_command<S>(1, c, l, f), mit::EncodeStatus::ok);
    EXPECT_EQ(bytes_of(f), vectors::hex_bytes(v[7])) << v[0];
    EXPECT_EQ(f.id, 1u);
    EXPECT_FALSE(f.extended);

    mit::Command<S> back;
    mit::Special special = mit::Special::enter_motor_mode;
    ASSERT_EQ(mit::decode_command(f, l, back, special), Reject::none);
    EXPECT_EQ(special, mit::Special::none);
    // Truncating quantisation: the decoded value is below the sent one by less than a step.
    const S steps[5] = {2 * l.p_max / 65535, 2 * l.v_max / 4095, l.kp_max / 4095, l.kd_max / 4095, 2 * l.t_max / 4095};
    const S sent[5] = {c.p_des, c.v_des, c.kp, c.kd, c.t_ff};
    const S got[5] = {back.p_des, back.v_des, back.kp, back.kd, back.t_ff};
    for (int i = 0; i < 5; ++i) {
      EXPECT_LE(got[i], sent[i] + steps[i] * S(1e-3)) << v[0] << " field " << i;
      EXPECT_GT(got[i], sent[i] - steps[i] * S(1.001)) << v[0] << " field " << i;
    }
  }
}

TYPED_TEST(Mit, DamiaoReplyVectorDecodes) {
  using S = TypeParam;
  const auto m = vectors::misc_matches(
      R"(DM reply ([0-9A-F ]+) -> id=(\d+) err=(\d+) p=(\S+) v=(\S+) t=(\S+) Tmos=(\d+) Trotor=(\d+))");
  ASSERT_EQ(m.size(), 1u);
  const auto& v = m[0];
  const CanFrame f = frame(0x11, vectors::hex_bytes(v[1]));
  mit::Reply<S> r;
  ASSERT_EQ(mit::decode_reply(f, mit::Variant::damiao, mit::dm4310_24v<S>(), r), Reject::none);
  EXPECT_EQ(r.motor_id, std::stoi(v[2]));
  EXPECT_EQ(r.error, std::stoi(v[3]));
  EXPECT_NEAR(double(r.position), std::stod(v[4]), kPrinted);
  EXPECT_NEAR(double(r.velocity), std::stod(v[5]), kPrinted);
  EXPECT_NEAR(double(r.torque), std::stod(v[6]), kPrinted);
  EXPECT_TRUE(r.has_temperature);
  EXPECT_EQ(r.temperature_mos, std::stoi(v[7]));
  EXPECT_EQ(r.temperature_rotor, std::stoi(v[8]));

  // Encoding the decoded reply gives the vector's frame back bit for bit (in general decode
  // then truncating encode may land one count lower: the fuzz target allows that, not this).
  CanFrame again;
  ASSERT_EQ(mit::encode_reply<S>(0x11, mit::Variant::damiao, r, mit::dm4310_24v<S>(), again), mit::EncodeStatus::ok);
  EXPECT_EQ(again.id, 0x11u);
  EXPECT_EQ(bytes_of(again), bytes_of(f));
}

TYPED_TEST(Mit, CommandsRoundTripWithinOneStepAndClampOutOfRange) {
  using S = TypeParam;
  const mit::Limits<S> l = mit::ak60_6<S>();
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < 2000; ++i) {
    const mit::Command<S> c{S(u(rng)) * l.p_max, S(u(rng)) * l.v_max, (S(u(rng)) + 1) / 2 * l.kp_max,
                            (S(u(rng)) + 1) / 2 * l.kd_max, S(u(rng)) * l.t_max};
    CanFrame f;
    ASSERT_EQ(mit::encode_command<S>(7, c, l, f), mit::EncodeStatus::ok);
    mit::Command<S> back;
    mit::Special special;
    ASSERT_EQ(mit::decode_command(f, l, back, special), Reject::none);
    ASSERT_EQ(special, mit::Special::none);  // a random command is never all-ones
    EXPECT_NEAR(double(back.p_des), double(c.p_des), double(2 * l.p_max / 65535) * 1.001);
    EXPECT_NEAR(double(back.v_des), double(c.v_des), double(2 * l.v_max / 4095) * 1.001);
    EXPECT_NEAR(double(back.t_ff), double(c.t_ff), double(2 * l.t_max / 4095) * 1.001);
  }
  CanFrame f;
  EXPECT_EQ(mit::encode_command<S>(7, {S(100), S(-1000), S(-1), S(9), S(20)}, l, f), mit::EncodeStatus::clamped);
  EXPECT_EQ(bytes_of(f), (std::vector<std::uint8_t>{0xFF, 0xFF, 0x00, 0x00, 0x00, 0xFF, 0xFF, 0xFF}));
  const S nan = std::numeric_limits<S>::quiet_NaN();
  f = frame(0x55, {1, 2, 3});
  EXPECT_EQ(mit::encode_command<S>(7, {S(0), nan, S(0), S(0), S(0)}, l, f), mit::EncodeStatus::not_finite);
  EXPECT_EQ(f.id, 0x55u);  // untouched
}

TYPED_TEST(Mit, SpecialFramesEncodeAndDecode) {
  using S = TypeParam;
  for (const auto s : {mit::Special::enter_motor_mode, mit::Special::exit_motor_mode, mit::Special::set_zero,
                       mit::Special::clear_error}) {
    CanFrame f;
    mit::encode_special(3, s, f);
    EXPECT_EQ(bytes_of(f), (std::vector<std::uint8_t>{0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, std::uint8_t(s)}));
    mit::Command<S> c;
    mit::Special got = mit::Special::none;
    ASSERT_EQ(mit::decode_command(f, mit::dm4310_24v<S>(), c, got), Reject::none);
    EXPECT_EQ(got, s);
  }
}

TYPED_TEST(Mit, RepliesOfEachVariantRoundTrip) {
  using S = TypeParam;
  const mit::Limits<S> l = mit::ak80_6_v2<S>();
  for (const auto variant : {mit::Variant::ben_katz, mit::Variant::cubemars, mit::Variant::damiao}) {
    mit::Reply<S> r;
    r.motor_id = 5;
    r.position = S(1.25);
    r.velocity = S(-3.5);
    r.torque = S(0.75);
    r.has_temperature = variant != mit::Variant::ben_katz;
    r.temperature_mos = 41;
    r.temperature_rotor = variant == mit::Variant::damiao ? 45 : 0;
    r.error = variant == mit::Variant::damiao ? 1 : 0;
    CanFrame f;
    ASSERT_EQ(mit::encode_reply<S>(0, variant, r, l, f), mit::EncodeStatus::ok);
    EXPECT_EQ(f.len, variant == mit::Variant::ben_katz ? 6 : 8);
    mit::Reply<S> back;
    ASSERT_EQ(mit::decode_reply(f, variant, l, back), Reject::none);
    EXPECT_EQ(back.motor_id, 5);
    EXPECT_NEAR(double(back.position), 1.25, double(2 * l.p_max / 65535) * 1.001);
    EXPECT_NEAR(double(back.velocity), -3.5, double(2 * l.v_max / 4095) * 1.001);
    EXPECT_NEAR(double(back.torque), 0.75, double(2 * l.t_max / 4095) * 1.001);
    EXPECT_EQ(back.has_temperature, r.has_temperature);
    EXPECT_EQ(back.temperature_mos, r.has_temperature ? 41 : 0);
    EXPECT_EQ(back.temperature_rotor, r.temperature_rotor);
    EXPECT_EQ(back.error, r.error);
  }
}

TYPED_TEST(Mit, BusRejectsAndCountsHostileFrames) {
  using S = TypeParam;
  mit::Bus<S, 3> bus;
  ASSERT_TRUE(bus.add({1, 0x11, mit::Variant::damiao, mit::dm4310_24v<S>()}));
  ASSERT_TRUE(bus.add({2, 0x11, mit::Variant::damiao, mit::dm4310_48v<S>()}));
  EXPECT_FALSE(bus.add({2, 0x12, mit::Variant::damiao, mit::dm4310_48v<S>()}));  // command ID taken
  EXPECT_FALSE(bus.add({0x11, 0x20, mit::Variant::damiao, mit::dm4310_48v<S>()}));  // a reply ID
  EXPECT_FALSE(bus.add({3, 0x11, mit::Variant::cubemars, mit::ak60_6<S>()}));  // mixed variants on one reply ID
  EXPECT_FALSE(bus.add({0x12, 0x12, mit::Variant::damiao, mit::ak60_6<S>()}));  // command ID = reply ID

  mit::Message<S> m;
  const CanFrame good = frame(0x11, {0x12, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20});  // motor 2, enabled
  ASSERT_EQ(bus.decode(good, m), Reject::none);
  EXPECT_EQ(m.kind, mit::Message<S>::Kind::reply);
  EXPECT_EQ(m.motor, 1u);
  EXPECT_EQ(m.reply.motor_id, 2);

  CanFrame special;
  mit::encode_special(1, mit::Special::enter_motor_mode, special);
  ASSERT_EQ(bus.decode(special, m), Reject::none);
  EXPECT_EQ(m.kind, mit::Message<S>::Kind::special);
  EXPECT_EQ(m.motor, 0u);

  CanFrame seven = good;
  seven.len = 7;
  CanFrame extended = good;
  extended.extended = true;
  CanFrame fd = good;
  fd.fd = true;
  CanFrame rtr = good;
  rtr.rtr = true;
  CanFrame bad_len = good;
  bad_len.len = 9;
  CanFrame short_command = special;
  short_command.len = 4;
  const CanFrame stranger = frame(0x11, {0x13, 0x80, 0x00, 0x80, 0x08, 0x00, 0x1E, 0x20});  // motor 3
  const CanFrame unknown = frame(0x300, {0, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(bus.decode(seven, m), Reject::wrong_length);
  EXPECT_EQ(bus.decode(short_command, m), Reject::wrong_length);
  EXPECT_EQ(bus.decode(extended, m), Reject::wrong_format);
  EXPECT_EQ(bus.decode(fd, m), Reject::wrong_format);
  EXPECT_EQ(bus.decode(rtr, m), Reject::remote_frame);
  EXPECT_EQ(bus.decode(bad_len, m), Reject::malformed_frame);
  EXPECT_EQ(bus.decode(stranger, m), Reject::unknown_node);
  EXPECT_EQ(bus.decode(unknown, m), Reject::unknown_id);

  const RejectCounters& c = bus.counters();
  EXPECT_EQ(c.accepted, 2u);
  EXPECT_EQ(c[Reject::wrong_length], 2u);
  EXPECT_EQ(c[Reject::wrong_format], 2u);
  EXPECT_EQ(c[Reject::remote_frame], 1u);
  EXPECT_EQ(c[Reject::malformed_frame], 1u);
  EXPECT_EQ(c[Reject::unknown_node], 1u);
  EXPECT_EQ(c[Reject::unknown_id], 1u);
  EXPECT_EQ(c.total_rejected(), 8u);
}

// ---- GM6020 ----------------------------------------------------------------------------------

TYPED_TEST(Gm6020, VoltageVectorIsReproducedAndDecodesBack) {
  using S = TypeParam;
  const auto m = vectors::misc_matches(R"(GM6020 id=0x([0-9A-F]+) ID1=(-?\d+) ID2=(-?\d+): ([0-9A-F ]+))");
  ASSERT_EQ(m.size(), 1u);
  gm6020::GroupCommand c;
  c.value = {static_cast<std::int16_t>(std::stoi(m[0][2])), static_cast<std::int16_t>(std::stoi(m[0][3])), 0, 0};
  CanFrame f;
  EXPECT_FALSE(gm6020::encode_group(c, f));
  EXPECT_EQ(f.id, std::stoul(m[0][1], nullptr, 16));
  EXPECT_EQ(bytes_of(f), vectors::hex_bytes(m[0][4]));
  gm6020::Message<S> back;
  ASSERT_EQ(gm6020::decode(f, back), Reject::none);
  EXPECT_EQ(back.kind, gm6020::Message<S>::Kind::command);
  EXPECT_EQ(back.command.mode, gm6020::Mode::voltage);
  EXPECT_EQ(back.command.first_motor, 1);
  EXPECT_EQ(back.command.value, c.value);
}

TYPED_TEST(Gm6020, GroupsClampAndFeedbackRoundTrips) {
  using S = TypeParam;
  gm6020::GroupCommand c{gm6020::Mode::current, 5, {20000, -20000, 5, 1234}};
  CanFrame f;
  EXPECT_TRUE(gm6020::encode_group(c, f));
  EXPECT_EQ(f.id, 0x2FEu);
  EXPECT_EQ(bytes_of(f), (std::vector<std::uint8_t>{0x40, 0x00, 0xC0, 0x00, 0x00, 0x05, 0x00, 0x00}));
  c = {gm6020::Mode::voltage, 5, {26000, 0, 0, 0}};
  EXPECT_TRUE(gm6020::encode_group(c, f, 25000));
  EXPECT_EQ(f.id, 0x2FFu);
  EXPECT_EQ(f.data[0] << 8 | f.data[1], 25000);

  for (int id = 1; id <= 7; ++id) {
    gm6020::Feedback<S> fb;
    fb.motor_id = id;
    fb.angle_raw = static_cast<std::uint16_t>(1170 * id);
    fb.speed_rpm = static_cast<std::int16_t>(-37 * id);
    fb.torque_current = static_cast<std::int16_t>(1000 - 500 * id);
    fb.temperature = static_cast<std::uint8_t>(30 + id);
    gm6020::encode_feedback(fb, f);
    EXPECT_EQ(f.id, 0x204u + unsigned(id));
    gm6020::Message<S> back;
    ASSERT_EQ(gm6020::decode(f, back), Reject::none);
    EXPECT_EQ(back.kind, gm6020::Message<S>::Kind::feedback);
    EXPECT_EQ(back.feedback.motor_id, id);
    EXPECT_EQ(back.feedback.angle_raw, fb.angle_raw);
    EXPECT_EQ(back.feedback.speed_rpm, fb.speed_rpm);
    EXPECT_EQ(back.feedback.torque_current, fb.torque_current);
    EXPECT_EQ(back.feedback.temperature, fb.temperature);
    const double tol = std::is_same_v<S, float> ? 1e-6 : 1e-14;
    EXPECT_NEAR(double(back.feedback.angle), fb.angle_raw * 2 * M_PI / 8192, tol * 8);
    EXPECT_NEAR(double(back.feedback.velocity), fb.speed_rpm * 2 * M_PI / 60, tol * 100);
  }
}

TYPED_TEST(Gm6020, HostileFramesAreRejectedWithTheirReason) {
  using S = TypeParam;
  gm6020::Message<S> m;
  CanFrame f = frame(0x205, {0x20, 0x00, 0, 0, 0, 0, 30, 0});  // angle 8192
  EXPECT_EQ(gm6020::decode(f, m), Reject::out_of_range);
  f = frame(0x205, {0x1F, 0xFF, 0, 0, 0, 0, 30});
  EXPECT_EQ(gm6020::decode(f, m), Reject::wrong_length);
  f = frame(0x1FF, {0x75, 0x31, 0, 0, 0, 0, 0, 0});  // 30001
  EXPECT_EQ(gm6020::decode(f, m), Reject::out_of_range);
  f = frame(0x1FE, {0x40, 0x01, 0, 0, 0, 0, 0, 0});  // 16385 in current mode
  EXPECT_EQ(gm6020::decode(f, m), Reject::out_of_range);
  f = frame(0x2FF, {0, 0, 0, 0, 0, 0, 0, 1});  // slot of a motor 8
  EXPECT_EQ(gm6020::decode(f, m), Reject::out_of_range);
  f = frame(0x204, {0, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(gm6020::decode(f, m), Reject::unknown_id);
  f = frame(0x20C, {0, 0, 0, 0, 0, 0, 0, 0});
  EXPECT_EQ(gm6020::decode(f, m), Reject::unknown_id);
  f = frame(0x205, {0, 0, 0, 0, 0, 0, 0, 0});
  f.extended = true;
  EXPECT_EQ(gm6020::decode(f, m), Reject::wrong_format);
  f.extended = false;
  f.rtr = true;
  EXPECT_EQ(gm6020::decode(f, m), Reject::remote_frame);
}

// ---- ODrive ----------------------------------------------------------------------------------

TYPED_TEST(Odrive, VectorsAreReproducedAndDecodeBack) {
  using S = TypeParam;
  const auto m = vectors::misc_matches(R"(ODrive id=0x([0-9A-F]+) (\S+) (\S+?)(?:\(\d+\))?: ([0-9A-F ]+))");
  ASSERT_EQ(m.size(), 2u);
  for (const auto& v : m) {
    const auto id = static_cast<std::uint32_t>(std::stoul(v[1], nullptr, 16));
    odrive::Message<S> msg;
    msg.node = odrive::node_of(id);
    if (v[2] == "Set_Input_Torque") {
      msg.cmd = odrive::Cmd::set_input_torque;
      msg.input_torque = S(std::stod(v[3]));
    } else {
      ASSERT_EQ(v[2], "Set_Axis_State");
      ASSERT_EQ(v[3], "CLOSED_LOOP");
      msg.cmd = odrive::Cmd::set_axis_state;
      msg.axis_requested_state = static_cast<std::uint32_t>(odrive::AxisState::closed_loop_control);
    }
    CanFrame f;
    ASSERT_TRUE(odrive::encode(msg, f));
    EXPECT_EQ(f.id, id) << v[0];
    EXPECT_EQ(bytes_of(f), vectors::hex_bytes(v[4])) << v[0];
    odrive::Message<S> back;
    ASSERT_EQ(odrive::decode(f, back), Reject::none);
    EXPECT_EQ(back.node, 1);
    EXPECT_EQ(back.cmd, msg.cmd);
    EXPECT_EQ(back.input_torque, msg.input_torque);
    EXPECT_EQ(back.axis_requested_state, msg.axis_requested_state);
  }
}

TYPED_TEST(Odrive, EveryMessageRoundTrips) {
  using S = TypeParam;
  odrive::Message<S> m;
  m.node = 63;
  m.axis_error = 0x800;
  m.axis_state = 8;
  m.procedure_result = 2;
  m.trajectory_done = true;
  m.active_errors = 0x1001;
  m.disarm_reason = 0x40;
  m.axis_requested_state = 1;
  m.pos_estimate = S(-12.25);
  m.vel_estimate = S(0.125);
  m.control_mode = 1;
  m.input_mode = odrive::kInputPassthrough;
  m.input_torque = S(-0.5);
  m.fet_temperature = S(41.5);
  m.motor_temperature = S(55.25);
  m.identify = 0;
  for (const auto cmd : {odrive::Cmd::heartbeat, odrive::Cmd::get_error, odrive::Cmd::set_axis_state,
                         odrive::Cmd::get_encoder_estimates, odrive::Cmd::set_controller_mode,
                         odrive::Cmd::set_input_torque, odrive::Cmd::get_temperature, odrive::Cmd::clear_errors}) {
    m.cmd = cmd;
    CanFrame f;
    ASSERT_TRUE(odrive::encode(m, f));
    EXPECT_EQ(f.id, 63u << 5 | unsigned(cmd));
    odrive::Message<S> b;
    ASSERT_EQ(odrive::decode(f, b), Reject::none) << int(cmd);
    EXPECT_EQ(b.cmd, cmd);
    EXPECT_EQ(b.node, 63);
    switch (cmd) {
      case odrive::Cmd::heartbeat:
        EXPECT_EQ(b.axis_error, m.axis_error);
        EXPECT_EQ(b.axis_state, m.axis_state);
        EXPECT_EQ(b.procedure_result, m.procedure_result);
        EXPECT_TRUE(b.trajectory_done);
        break;
      case odrive::Cmd::get_error:
        EXPECT_EQ(b.active_errors, m.active_errors);
        EXPECT_EQ(b.disarm_reason, m.disarm_reason);
        break;
      case odrive::Cmd::get_encoder_estimates:
        EXPECT_EQ(b.pos_estimate, m.pos_estimate);  // exact in float32
        EXPECT_EQ(b.vel_estimate, m.vel_estimate);
        break;
      case odrive::Cmd::set_controller_mode:
        EXPECT_EQ(b.control_mode, m.control_mode);
        EXPECT_EQ(b.input_mode, m.input_mode);
        break;
      case odrive::Cmd::get_temperature:
        EXPECT_EQ(b.fet_temperature, m.fet_temperature);
        EXPECT_EQ(b.motor_temperature, m.motor_temperature);
        break;
      default: break;
    }
  }
  m.request = true;
  m.cmd = odrive::Cmd::get_encoder_estimates;
  CanFrame f;
  ASSERT_TRUE(odrive::encode(m, f));
  EXPECT_TRUE(f.rtr);
  odrive::Message<S> b;
  ASSERT_EQ(odrive::decode(f, b), Reject::none);
  EXPECT_TRUE(b.request);
}

TYPED_TEST(Odrive, HostileFramesAreRejectedWithTheirReason) {
  using S = TypeParam;
  odrive::Message<S> m;
  EXPECT_EQ(odrive::decode(frame(0x029, {0, 0, 0xC0, 0x7F, 0, 0, 0, 0}), m), Reject::not_finite);  // NaN pos
  EXPECT_EQ(odrive::decode(frame(0x02E, {0, 0, 0x80, 0x7F}), m), Reject::not_finite);  // +inf torque
  EXPECT_EQ(odrive::decode(frame(0x021, {0, 0, 0, 0, 15, 0, 0, 0}), m), Reject::out_of_range);  // axis state 15
  EXPECT_EQ(odrive::decode(frame(0x027, {99, 0, 0, 0}), m), Reject::out_of_range);
  EXPECT_EQ(odrive::decode(frame(0x02B, {4, 0, 0, 0, 1, 0, 0, 0}), m), Reject::out_of_range);  // control mode 4
  EXPECT_EQ(odrive::decode(frame(0x02B, {1, 0, 0, 0, 9, 0, 0, 0}), m), Reject::out_of_range);  // input mode 9
  EXPECT_EQ(odrive::decode(frame(0x029, {0, 0, 0, 0}), m), Reject::wrong_length);
  EXPECT_EQ(odrive::decode(frame(0x02C, {0, 0, 0, 0, 0, 0, 0, 0}), m), Reject::unknown_id);  // Set_Input_Pos
  CanFrame ext = frame(0x029, {0, 0, 0, 0, 0, 0, 0, 0});
  ext.extended = true;
  EXPECT_EQ(odrive::decode(ext, m), Reject::wrong_format);
  odrive::Message<S> nan;
  nan.cmd = odrive::Cmd::set_input_torque;
  nan.input_torque = std::numeric_limits<S>::infinity();
  CanFrame f;
  EXPECT_FALSE(odrive::encode(nan, f));
}

}  // namespace
