// CanImu and CanCommandInput over the loopback bus: RawIMU from the configured node (classic
// multi-frame and CAN FD single frame), rotated into {t}, stamped at its instant by the node's
// clock (or at the last frame's receive time), refused from other nodes, hostile transfers (bad CRC, toggle errors, NaN) counted,
// timeouts; AngularCommand source and gimbal filtering, normalisation and norm check, rate
// limit; our Status and NodeStatus published at their rates. float and double.
#include "drives_support.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace {

using namespace drives_test;
using hal::drives::ConfigError;
using hal::drives::GimbalMode;
using protocols::Reject;

template <typename S> class DroneCanInputs : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(DroneCanInputs, Scalars);

/// A 90 degree turn about z: IMU x -> {t} y, IMU y -> {t} -x.
template <typename S> hal::can::SystemConfig<S, 3> rotated_config() {
  auto c = reference_config<S>();
  c.imu.rotation = {S(0), S(-1), S(0), S(1), S(0), S(0), S(0), S(0), S(1)};
  return c;
}

// float16-exact values, so the comparisons below are exact.
template <typename S> const std::array<S, 3> kGyro{S(0.5), S(-1.25), S(2)};
template <typename S> const std::array<S, 3> kAccel{S(0.25), S(-0.75), S(-9.8125)};

template <typename S> void expect_rotated_sample(const hal::ImuSample<S>& s) {
  EXPECT_TRUE(s.valid);
  EXPECT_EQ(s.gyro.x(), S(1.25));  // -(IMU y)
  EXPECT_EQ(s.gyro.y(), S(0.5));   // IMU x
  EXPECT_EQ(s.gyro.z(), S(2));
  EXPECT_EQ(s.accel.x(), S(0.75));
  EXPECT_EQ(s.accel.y(), S(0.25));
  EXPECT_EQ(s.accel.z(), S(-9.8125));
}

TYPED_TEST(DroneCanInputs, ClassicRawImuIsRotatedAndStampedWithItsLastFrame) {
  using S = TypeParam;
  Rig<S> rig(rotated_config<S>());
  ASSERT_EQ(rig.backend.config_error(), ConfigError::none);
  const auto frames = raw_imu_frames<S>(10, 0, kGyro<S>, kAccel<S>);
  ASSERT_EQ(frames.size(), 7u);
  for (const CanFrame& f : frames) {
    rig.peer_send(f);
    rig.clock.advance_ms(0.1);
  }
  const TimeNs last_frame_at = rig.clock.t - 100'000;
  rig.poll();
  hal::ImuSample<S> s;
  ASSERT_TRUE(rig.backend.imu().read(s));
  expect_rotated_sample(s);
  EXPECT_EQ(s.timestamp_ns, last_frame_at);
  EXPECT_FALSE(rig.backend.imu().read(s));  // nothing new
  EXPECT_EQ(rig.backend.counters().to_imu, 7u);
  EXPECT_EQ(rig.backend.imu().samples(), 1u);
}

TYPED_TEST(DroneCanInputs, CanFdRawImuInOneFrame) {
  using S = TypeParam;
  Rig<S> rig(rotated_config<S>(), true);
  const auto frames = raw_imu_frames<S>(10, 3, kGyro<S>, kAccel<S>, true);
  ASSERT_EQ(frames.size(), 1u);
  EXPECT_TRUE(frames[0].fd);
  rig.peer_send(frames[0]);
  rig.poll();
  hal::ImuSample<S> s;
  ASSERT_TRUE(rig.backend.imu().read(s));
  expect_rotated_sample(s);
}

TYPED_TEST(DroneCanInputs, RawImuFromAnotherNodeIsRefused) {
  using S = TypeParam;
  Rig<S> rig(rotated_config<S>());
  for (const CanFrame& f : raw_imu_frames<S>(11, 0, kGyro<S>, kAccel<S>)) rig.peer_send(f);
  rig.poll();
  hal::ImuSample<S> s;
  EXPECT_FALSE(rig.backend.imu().read(s));
  EXPECT_EQ(rig.backend.imu().counters()[Reject::unknown_node], 7u);
  EXPECT_EQ(rig.backend.imu().receiver_counters().accepted, 0u);
}

TYPED_TEST(DroneCanInputs, HostileTransfersNeverGiveASample) {
  using S = TypeParam;
  Rig<S> rig(rotated_config<S>());
  hal::ImuSample<S> s;
  // Corrupted payload byte: bad CRC.
  auto frames = raw_imu_frames<S>(10, 1, kGyro<S>, kAccel<S>);
  frames[3].data[2] ^= 0x10;
  for (const CanFrame& f : frames) rig.peer_send(f);
  rig.poll();
  EXPECT_FALSE(rig.backend.imu().read(s));
  EXPECT_EQ(rig.backend.imu().receiver_counters()[Reject::bad_crc], 1u);
  // A lost frame: the next one has the wrong toggle (dropped), the transfer then fails its CRC
  // or stays incomplete; never a sample.
  frames = raw_imu_frames<S>(10, 2, kGyro<S>, kAccel<S>);
  for (std::size_t i = 0; i < frames.size(); ++i)
    if (i != 2) rig.peer_send(frames[i]);
  rig.poll();
  EXPECT_FALSE(rig.backend.imu().read(s));
  EXPECT_GE(rig.backend.imu().receiver_counters()[Reject::toggle_error], 1u);
  // A repeated frame is harmless: toggle_error, and the transfer completes.
  frames = raw_imu_frames<S>(10, 3, kGyro<S>, kAccel<S>);
  for (std::size_t i = 0; i < frames.size(); ++i) {
    rig.peer_send(frames[i]);
    if (i == 1) rig.peer_send(frames[i]);
  }
  rig.poll();
  ASSERT_TRUE(rig.backend.imu().read(s));
  expect_rotated_sample(s);
  // NaN gyro (float16 NaN): the decoder refuses the transfer.
  const S nan = std::numeric_limits<S>::quiet_NaN();
  for (const CanFrame& f : raw_imu_frames<S>(10, 4, {nan, S(0), S(0)}, kAccel<S>)) rig.peer_send(f);
  rig.poll();
  EXPECT_FALSE(rig.backend.imu().read(s));
  EXPECT_EQ(rig.backend.imu().counters()[Reject::not_finite], 1u);
  // A standard-ID frame and a truncated single frame of the RawIMU type.
  rig.peer_send(raw_frame(dc::message_frame_id(16, 1003, 10), {1, 2, 3, 0xC5}, true));
  rig.poll();
  EXPECT_FALSE(rig.backend.imu().read(s));
  EXPECT_EQ(rig.backend.imu().counters()[Reject::truncated], 1u);
  EXPECT_EQ(rig.backend.imu().samples(), 1u);
}

TYPED_TEST(DroneCanInputs, ImuSampleGoesInvalidAfterItsTimeout) {
  using S = TypeParam;
  Rig<S> rig(rotated_config<S>());  // imu timeout 20 ms
  for (const CanFrame& f : raw_imu_frames<S>(10, 0, kGyro<S>, kAccel<S>)) rig.peer_send(f);
  rig.poll();
  hal::ImuSample<S> s;
  ASSERT_TRUE(rig.backend.imu().read(s));
  EXPECT_TRUE(s.valid);
  rig.clock.advance_ms(19);
  EXPECT_FALSE(rig.backend.imu().read(s));
  rig.clock.advance_ms(2);
  ASSERT_TRUE(rig.backend.imu().read(s));  // once, flagged bad
  EXPECT_FALSE(s.valid);
  EXPECT_FALSE(rig.backend.imu().read(s));
  for (const CanFrame& f : raw_imu_frames<S>(10, 1, kGyro<S>, kAccel<S>)) rig.peer_send(f);
  rig.poll();
  ASSERT_TRUE(rig.backend.imu().read(s));
  EXPECT_TRUE(s.valid);
}

// With its integrals (integration_interval > 0) RawIMU's sample is their mean over the interval:
// every sensor sample behind it counts, in float32, where the latest alone is one sample in
// float16. Without (0), or over an interval longer than 0.1 s, the latest.
TYPED_TEST(DroneCanInputs, RawImuIntegralsGiveTheMeanOverTheInterval) {
  using S = TypeParam;
  Rig<S> rig(rotated_config<S>());
  const std::array<S, 3> mean_gyro{S(0.3), S(-0.7), S(1.1)}, mean_accel{S(0.1), S(-0.2), S(-9.7)};
  for (const CanFrame& f : raw_imu_frames<S>(10, 0, kGyro<S>, kAccel<S>, false, 123456, S(0.003), mean_gyro, mean_accel))
    rig.peer_send(f);
  rig.poll();
  hal::ImuSample<S> s;
  ASSERT_TRUE(rig.backend.imu().read(s));
  const double tol = sizeof(S) == 4 ? 1e-6 : 1e-6;  // the integrals travel as float32
  EXPECT_NEAR(double(s.gyro.x()), 0.7, tol);  // rotated: -(IMU y)
  EXPECT_NEAR(double(s.gyro.y()), 0.3, tol);
  EXPECT_NEAR(double(s.gyro.z()), 1.1, tol);
  EXPECT_NEAR(double(s.accel.x()), 0.2, tol);
  EXPECT_NEAR(double(s.accel.y()), 0.1, tol);
  EXPECT_NEAR(double(s.accel.z()), -9.7, 1e-5);
  // An interval of 0.2 s is not taken as one: the latest sample.
  for (const CanFrame& f : raw_imu_frames<S>(10, 1, kGyro<S>, kAccel<S>, false, 126456, S(0.2), mean_gyro, mean_accel))
    rig.peer_send(f);
  rig.poll();
  ASSERT_TRUE(rig.backend.imu().read(s));
  expect_rotated_sample(s);
}

// A node whose sensor is not synchronised with its publication sends each sample some time after
// its instant (here 0 to 2.9 ms, plus the transfer's 0.8 ms): stamped at receipt, the samples
// jitter by that much. RawIMU carries the node's own stamp; CanImu tracks the clocks' offset as
// the fastest delivery's and stamps each sample at its instant plus that least delay. Node clocks
// 50 ppm fast and 150 ppm slow against ours are followed; a node that reboots (its clock going
// back) or sends 0 is stamped at receipt.
TYPED_TEST(DroneCanInputs, RawImuIsStampedAtItsInstantByTheNodesClock) {
  using S = TypeParam;
  for (const double ppm : {50.0, -150.0}) {
    Rig<S> rig(rotated_config<S>());
    std::uint32_t lcg = 12345;
    double worst = 0, worst_receipt = 0;
    const std::int64_t least = 800'000;  // the transfer [ns]: the least delay of every sample
    for (int k = 1; k <= 3000; ++k) {
      const std::int64_t instant = std::int64_t(k) * 3'000'000;  // our clock [ns]
      lcg = lcg * 1103515245u + 12345u;
      const std::int64_t age = k % 7 == 0 ? 0 : std::int64_t((lcg >> 8) % 2'900'000);
      const double node_ns = double(instant) * (1 + ppm * 1e-6) + 5e9;
      rig.clock.t = instant + age + least;
      for (const CanFrame& f : raw_imu_frames<S>(10, std::uint8_t(k & 31), kGyro<S>, kAccel<S>, false,
                                                 std::uint64_t(node_ns * 1e-3)))
        rig.peer_send(f);
      rig.poll();
      hal::ImuSample<S> s;
      ASSERT_TRUE(rig.backend.imu().read(s)) << k;
      if (k > 7) worst = std::max(worst, std::abs(double(s.timestamp_ns - (instant + least))));
      worst_receipt = std::max(worst_receipt, double(rig.clock.t - (instant + least)));
    }
    // Within 10 us (measured 5.2): the node's whole microseconds, and the offset's rise of up to
    // 244 ppm of 3 ms per sample between the fastest deliveries (every 7th sample).
    EXPECT_LT(worst, 10'000.0) << ppm << " ppm";
    EXPECT_GT(worst_receipt, 2'800'000.0);  // what receipt stamping would leave
    // The node reboots: its clock restarts near 0. Stamped at receipt, then tracked again.
    rig.clock.t += 3'000'000;
    for (const CanFrame& f : raw_imu_frames<S>(10, 0, kGyro<S>, kAccel<S>, false, 1000)) rig.peer_send(f);
    rig.poll();
    hal::ImuSample<S> s;
    ASSERT_TRUE(rig.backend.imu().read(s));
    EXPECT_EQ(s.timestamp_ns, rig.clock.t);
    EXPECT_TRUE(s.valid);
    // A node that does not stamp (0): receipt.
    rig.clock.t += 3'000'000;
    for (const CanFrame& f : raw_imu_frames<S>(10, 1, kGyro<S>, kAccel<S>, false, 0)) rig.peer_send(f);
    rig.poll();
    ASSERT_TRUE(rig.backend.imu().read(s));
    EXPECT_EQ(s.timestamp_ns, rig.clock.t);
  }
}

TYPED_TEST(DroneCanInputs, BadImuConfigurationIsRefused) {
  using S = TypeParam;
  auto c = reference_config<S>();
  c.imu.rotation = {S(1), S(0), S(0), S(0), S(1), S(0), S(0), S(0), S(-1)};  // a reflection
  EXPECT_EQ(Rig<S>(c).backend.imu().config_error(), ConfigError::bad_rotation);
  c.imu.rotation = {S(1.1), S(0), S(0), S(0), S(1), S(0), S(0), S(0), S(1)};
  EXPECT_EQ(Rig<S>(c).backend.imu().config_error(), ConfigError::bad_rotation);
  c = reference_config<S>();
  c.imu.node_id = 0;
  EXPECT_EQ(Rig<S>(c).backend.imu().config_error(), ConfigError::bad_node_id);
}

// ---- commands ------------------------------------------------------------------------------

TYPED_TEST(DroneCanInputs, CommandFromAConfiguredSourceIsNormalisedAndReordered) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  // x, y, z, w = 0, 0, 0.5, 0.875 (float16-exact; norm 1.0078): normalised on acceptance.
  for (const CanFrame& f : angular_command_frames<S>(5, 0, 0, 1, {S(0), S(0), S(0.5), S(0.875)})) rig.peer_send(f);
  const TimeNs at = rig.clock.t;
  rig.poll();
  hal::drives::GimbalCommand<S> c;
  ASSERT_TRUE(rig.backend.commands().read(c));
  EXPECT_TRUE(c.valid);
  EXPECT_EQ(c.mode, GimbalMode::orientation_fixed_frame);
  EXPECT_EQ(c.source, 5);
  EXPECT_EQ(c.timestamp_ns, at);
  const double n = std::sqrt(0.25 + 0.875 * 0.875);
  const double tol = tight<S>() * 4;
  // DroneCAN's axes (x forward, y right, z down) into the loop's (y left, z up): (w, x, -y, -z).
  EXPECT_NEAR(double(c.quaternion_wxyz(0)), 0.875 / n, tol);
  EXPECT_EQ(double(c.quaternion_wxyz(1)), 0.0);
  EXPECT_EQ(double(c.quaternion_wxyz(2)), 0.0);
  EXPECT_NEAR(double(c.quaternion_wxyz(3)), -0.5 / n, tol);
  EXPECT_FALSE(rig.backend.commands().read(c));
  EXPECT_EQ(rig.backend.commands().counters().rx.accepted, 1u);
  // commands.frame = "flu": taken as sent.
  auto flu = reference_config<S>();
  flu.commands.frame = hal::can::CommandFrame::flu;
  Rig<S> same(flu);
  for (const CanFrame& f : angular_command_frames<S>(5, 0, 0, 1, {S(0.25), S(-0.25), S(0.5), S(0.75)})) same.peer_send(f);
  same.poll();
  ASSERT_TRUE(same.backend.commands().read(c));
  const double m = std::sqrt(0.0625 * 2 + 0.25 + 0.5625);
  EXPECT_NEAR(double(c.quaternion_wxyz(0)), 0.75 / m, tol);
  EXPECT_NEAR(double(c.quaternion_wxyz(1)), 0.25 / m, tol);
  EXPECT_NEAR(double(c.quaternion_wxyz(2)), -0.25 / m, tol);
  EXPECT_NEAR(double(c.quaternion_wxyz(3)), 0.5 / m, tol);
}

TYPED_TEST(DroneCanInputs, CommandsAreFilteredByReason) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());
  const std::array<S, 4> unit{S(0), S(0), S(0), S(1)};
  for (const CanFrame& f : angular_command_frames<S>(6, 0, 0, 1, unit)) rig.peer_send(f);  // unlisted source
  for (const CanFrame& f : angular_command_frames<S>(5, 0, 1, 1, unit)) rig.peer_send(f);  // gimbal 1
  rig.clock.advance_ms(20);
  for (const CanFrame& f : angular_command_frames<S>(5, 1, 0, 1, {S(0), S(0), S(0), S(2)})) rig.peer_send(f);  // |q| = 2
  const S nan = std::numeric_limits<S>::quiet_NaN();
  for (const CanFrame& f : angular_command_frames<S>(5, 2, 0, 1, {nan, S(0), S(0), S(1)})) rig.peer_send(f);
  for (const CanFrame& f : angular_command_frames<S>(5, 3, 0, 3, unit)) rig.peer_send(f);  // GEO_POI
  rig.poll();
  hal::drives::GimbalCommand<S> c;
  EXPECT_FALSE(rig.backend.commands().read(c));
  const auto& k = rig.backend.commands().counters();
  EXPECT_EQ(k.rx[Reject::unknown_node], 2u);  // both frames of the 2-frame transfer
  EXPECT_EQ(k.wrong_gimbal, 1u);
  EXPECT_EQ(k.rx[Reject::out_of_range], 2u);  // the norm, GEO_POI
  EXPECT_EQ(k.rx[Reject::not_finite], 1u);
  EXPECT_EQ(k.rx.accepted, 0u);
  // Commands disabled: AngularCommand frames are not claimed at all.
  auto off = reference_config<S>();
  off.commands.enabled = false;
  Rig<S> quiet(off);
  for (const CanFrame& f : angular_command_frames<S>(5, 0, 0, 1, unit)) quiet.peer_send(f);
  quiet.poll();
  EXPECT_EQ(quiet.backend.counters().to_commands, 0u);
  EXPECT_EQ(quiet.backend.counters().unrouted[Reject::unknown_type], 2u);
}

TYPED_TEST(DroneCanInputs, CommandsAreRateLimited) {
  using S = TypeParam;
  Rig<S> rig(reference_config<S>());  // min_interval 10 ms
  hal::drives::GimbalCommand<S> c;
  std::uint8_t tid = 0;
  auto command = [&](S z) {
    const S w = std::sqrt(S(1) - z * z);
    for (const CanFrame& f : angular_command_frames<S>(5, tid++, 0, 2, {S(0), S(0), z, w})) rig.peer_send(f);
    rig.poll();
  };
  command(S(0));
  ASSERT_TRUE(rig.backend.commands().read(c));
  rig.clock.advance_ms(5);
  command(S(0.5));
  EXPECT_FALSE(rig.backend.commands().read(c));
  EXPECT_EQ(rig.backend.commands().counters().rate_limited, 1u);
  rig.clock.advance_ms(6);
  command(S(0.5));
  ASSERT_TRUE(rig.backend.commands().read(c));
  EXPECT_EQ(c.mode, GimbalMode::orientation_body_frame);
  EXPECT_NEAR(double(c.quaternion_wxyz(3)), -0.5, 1e-3);  // float16 of sqrt(0.75), renormalised, z down to up
  // A flood at 1 kHz for 100 ms: about one in ten accepted.
  const std::uint32_t before = rig.backend.commands().counters().rx.accepted;
  for (int i = 0; i < 100; ++i) {
    rig.clock.advance_ms(1);
    command(S(0.25));
  }
  const std::uint32_t accepted = rig.backend.commands().counters().rx.accepted - before;
  EXPECT_GE(accepted, 9u);
  EXPECT_LE(accepted, 10u);
}

TYPED_TEST(DroneCanInputs, StatusAndNodeStatusArePublishedAtTheirRates) {
  using S = TypeParam;
  auto config = reference_config<S>();
  config.commands.status_interval_ns = 100'000'000;
  config.bus.node_status_interval_ns = 500'000'000;
  Rig<S> rig(config);
  rig.backend.commands().set_status(GimbalMode::orientation_body_frame, Eigen::Matrix<S, 4, 1>(S(0.5), S(0.5), S(-0.5), S(0.5)));
  rig.backend.commands().set_node_status(1, 0, 0x1234);
  dc::Receiver<4, 64> rx(dc::kGimbalTypes.data(), dc::kGimbalTypes.size());
  int status = 0, node = 0;
  dc::NodeStatus last_node{};
  for (int ms = 0; ms <= 1000; ms += 10) {
    rig.backend.send_commands(rig.clock.t);
    for (const CanFrame& f : rig.sent()) {
      if (f.id < 0x800) continue;  // drive frames
      EXPECT_EQ(dc::parse_frame_id(f.id).source, 20);
      if (rx.accept(f, std::uint64_t(rig.clock.t / 1000)) != dc::RxResult::complete) continue;
      const dc::Transfer& t = rx.transfer();
      if (t.data_type_id == dc::kGimbalStatus.id) {
        dc::GimbalStatus<S> m;
        ASSERT_EQ(dc::decode_gimbal_status(t.payload, t.len, !t.fd, m), Reject::none);
        EXPECT_EQ(m.gimbal_id, 0);
        EXPECT_EQ(m.command_mode, 2);
        // xyzw on the wire from our wxyz (w, x, y, z) = (0.5, 0.5, -0.5, 0.5), in DroneCAN's axes
        // (w, x, -y, -z).
        EXPECT_EQ(m.camera_orientation_in_body_frame_xyzw, (std::array<S, 4>{S(0.5), S(0.5), S(-0.5), S(0.5)}));
        ++status;
      } else if (t.data_type_id == dc::kNodeStatus.id) {
        ASSERT_EQ(dc::decode_node_status(t.payload, t.len, last_node), Reject::none);
        ++node;
      }
    }
    rig.clock.advance_ms(10);
  }
  EXPECT_EQ(status, 11);  // 0, 100, ..., 1000 ms
  EXPECT_EQ(node, 3);     // 0, 500, 1000 ms
  EXPECT_EQ(last_node.health, 1);
  EXPECT_EQ(last_node.vendor_specific_status_code, 0x1234);
  EXPECT_EQ(last_node.uptime_sec, 1u);
  EXPECT_EQ(rx.counters().total_rejected(), 0u);  // transfer IDs advance, CRCs right
}

TYPED_TEST(DroneCanInputs, BadCommandConfigurationIsRefused) {
  using S = TypeParam;
  auto c = reference_config<S>();
  c.commands.source_count = 9;
  EXPECT_EQ(Rig<S>(c).backend.commands().config_error(), ConfigError::bad_sources);
  c = reference_config<S>();
  c.commands.sources[0] = 200;
  EXPECT_EQ(Rig<S>(c).backend.commands().config_error(), ConfigError::bad_sources);
  c = reference_config<S>();
  c.bus.node_id = 0;
  EXPECT_EQ(Rig<S>(c).backend.config_error(), ConfigError::bad_node_id);
}

}  // namespace
