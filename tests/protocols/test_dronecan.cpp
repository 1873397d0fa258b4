// DroneCAN: the transfers of libcanard and pydronecan (tests/protocols/vectors/) reproduced
// bit for bit from their field values, frame by frame, and reassembled and decoded back; the
// CAN FD single-frame RawIMU; and the hostile bus: missing, repeated and reordered frames, bad
// CRC, toggle errors, stale transfer IDs, timeouts, capacity, each reason counted.
#include "vectors.hpp"

#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {

using gimbal::hal::CanFrame;
using namespace gimbal::protocols;
using namespace gimbal::protocols::dronecan;

using Rx = Receiver<8, 128>;

std::vector<std::uint8_t> bytes_of(const CanFrame& f) { return {f.data.begin(), f.data.begin() + f.len}; }

/// Relative tolerance of a float16 field (half an ulp at 11 significant bits) and of a float32
/// field read as S (exact for float; the float32 rounding of the value for double).
constexpr double kF16 = 1.0 / 2048;
template <typename S> constexpr double f32_tolerance() { return std::is_same_v<S, float> ? 0.0 : 1.0 / (1 << 24); }

/// The field values of tests/protocols/vectors/dronecan_libcanard.txt.
NodeStatus vector_node_status() { return {1234, 1, 2, 0, 0xBEEF}; }
template <typename S> RawImu<S> vector_raw_imu() {
  RawImu<S> m;
  m.timestamp_usec = 1000000;
  m.integration_interval = S(0.005);
  m.rate_gyro_latest = {S(0.1), S(-0.2), S(0.5)};
  m.rate_gyro_integral = {S(0.0005), S(-0.001), S(0.0025)};
  m.accelerometer_latest = {S(0), S(0), S(-9.80665)};
  m.accelerometer_integral = {S(0), S(0), S(-0.049)};
  return m;
}
template <typename S> AngularCommand<S> vector_angular_command() {
  // 45 deg about z: (0, 0, sin 22.5 deg, cos 22.5 deg).
  return {0, 2, {S(0), S(0), S(0.38268343236508984), S(0.9238795325112867)}};
}

struct Expected {
  const DataType* type;
  std::uint8_t priority, source, transfer_id;
};
/// V1..V3 of both vector files: the type and the frame-ID / tail fields their headers give.
const Expected kVectors[3] = {{&kNodeStatus, 24, 42, 0}, {&kRawImu, 16, 42, 5}, {&kAngularCommand, 16, 42, 31}};

template <typename S> std::vector<std::uint8_t> encode_vector_payload(int k) {
  std::uint8_t buf[128];
  std::size_t n = 0;
  if (k == 0) n = encode_node_status(vector_node_status(), buf, sizeof buf);
  if (k == 1) n = encode_raw_imu(vector_raw_imu<S>(), true, buf, sizeof buf);
  if (k == 2) n = encode_angular_command(vector_angular_command<S>(), buf, sizeof buf);
  return {buf, buf + n};
}

template <typename S> class DroneCan : public ::testing::Test {};
using Scalars = ::testing::Types<float, double>;
TYPED_TEST_SUITE(DroneCan, Scalars);

TYPED_TEST(DroneCan, VectorsOfBothPeersAreReproducedBitForBit) {
  using S = TypeParam;
  for (const char* file : {"dronecan_libcanard.txt", "dronecan_pydronecan.txt"}) {
    const auto transfers = vectors::dronecan_transfers(file);
    ASSERT_EQ(transfers.size(), 3u) << file;
    for (int k = 0; k < 3; ++k) {
      const auto& t = transfers[std::size_t(k)];
      const Expected& e = kVectors[k];
      const auto payload = encode_vector_payload<S>(k);
      EXPECT_EQ(payload, t.payload) << file << " " << t.tag;
      CanFrame frames[8];
      const std::size_t n = encode_transfer(e.priority, *e.type, e.source, e.transfer_id, payload.data(), payload.size(),
                                            false, frames, 8);
      ASSERT_EQ(n, t.frames.size()) << file << " " << t.tag;
      for (std::size_t i = 0; i < n; ++i) {
        EXPECT_EQ(frames[i].id, t.frames[i].id) << file << " " << t.tag << " frame " << i;
        EXPECT_TRUE(frames[i].extended);
        EXPECT_EQ(bytes_of(frames[i]), bytes_of(t.frames[i])) << file << " " << t.tag << " frame " << i;
      }
    }
  }
}

TEST(DroneCanFrameId, FieldsOfTheVectorFrames) {
  const auto transfers = vectors::dronecan_transfers("dronecan_libcanard.txt");
  for (int k = 0; k < 3; ++k) {
    const FrameId id = parse_frame_id(transfers[std::size_t(k)].frames[0].id);
    EXPECT_FALSE(id.service);
    EXPECT_EQ(id.priority, kVectors[k].priority);
    EXPECT_EQ(id.data_type_id, kVectors[k].type->id);
    EXPECT_EQ(id.source, kVectors[k].source);
    EXPECT_EQ(message_frame_id(id.priority, id.data_type_id, id.source), transfers[std::size_t(k)].frames[0].id);
  }
  const FrameId s = parse_frame_id(service_frame_id(30, 1, true, 10, 42));  // GetNodeInfo request
  EXPECT_TRUE(s.service);
  EXPECT_TRUE(s.request);
  EXPECT_EQ(s.data_type_id, 1);
  EXPECT_EQ(s.destination, 10);
  EXPECT_EQ(s.source, 42);
  EXPECT_EQ(s.priority, 30);
  for (int b = 0; b < 256; ++b) EXPECT_EQ(tail_byte(parse_tail(std::uint8_t(b))), b);
}

template <typename S> void expect_vector_fields(int k, const Transfer& t) {
  if (k == 0) {
    NodeStatus m;
    ASSERT_EQ(decode_node_status(t.payload, t.len, m), Reject::none);
    EXPECT_EQ(m.uptime_sec, 1234u);  // libcanard's receiver: uptime=1234 health=1 mode=2 sub_mode=0 vssc=0xBEEF
    EXPECT_EQ(m.health, 1);
    EXPECT_EQ(m.mode, 2);
    EXPECT_EQ(m.sub_mode, 0);
    EXPECT_EQ(m.vendor_specific_status_code, 0xBEEF);
  } else if (k == 1) {
    RawImu<S> m;
    ASSERT_EQ(decode_raw_imu(t.payload, t.len, !t.fd, m), Reject::none);
    const RawImu<S> e = vector_raw_imu<S>();
    EXPECT_EQ(m.timestamp_usec, 1000000u);
    EXPECT_NEAR(double(m.integration_interval), double(S(0.005)), 0.005 * f32_tolerance<S>());
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(double(m.rate_gyro_latest[i]), double(e.rate_gyro_latest[i]), std::abs(double(e.rate_gyro_latest[i])) * kF16);
      EXPECT_NEAR(double(m.rate_gyro_integral[i]), double(e.rate_gyro_integral[i]),
                  std::abs(double(e.rate_gyro_integral[i])) * f32_tolerance<S>());
      EXPECT_NEAR(double(m.accelerometer_latest[i]), double(e.accelerometer_latest[i]),
                  std::abs(double(e.accelerometer_latest[i])) * kF16);
      EXPECT_NEAR(double(m.accelerometer_integral[i]), double(e.accelerometer_integral[i]),
                  std::abs(double(e.accelerometer_integral[i])) * f32_tolerance<S>());
    }
    // libcanard printed gyro=(0.0999756,-0.199951,0.5) acc=(0,0,-9.80469): the float16 values.
    EXPECT_EQ(float(m.rate_gyro_latest[0]), 0.0999755859375f);
    EXPECT_EQ(float(m.accelerometer_latest[2]), -9.8046875f);
    EXPECT_EQ(m.covariance_len, 0);
  } else {
    AngularCommand<S> m;
    ASSERT_EQ(decode_angular_command(t.payload, t.len, m), Reject::none);
    EXPECT_EQ(m.gimbal_id, 0);
    EXPECT_EQ(m.command_mode, 2);
    EXPECT_EQ(float(m.quaternion_xyzw[2]), 0.3825683593750f);  // libcanard: q=(0,0,0.382568,0.923828)
    EXPECT_EQ(float(m.quaternion_xyzw[3]), 0.923828125f);
  }
}

TYPED_TEST(DroneCan, VectorFramesReassembleAndDecodeToTheirFieldValues) {
  using S = TypeParam;
  for (const char* file : {"dronecan_libcanard.txt", "dronecan_pydronecan.txt"}) {
    Rx rx(kGimbalTypes.data(), kGimbalTypes.size());
    const auto transfers = vectors::dronecan_transfers(file);
    std::uint64_t now = 1000;
    for (int k = 0; k < 3; ++k) {
      const auto& v = transfers[std::size_t(k)];
      for (std::size_t i = 0; i < v.frames.size(); ++i) {
        const RxResult r = rx.accept(v.frames[i], now += 100);
        ASSERT_EQ(r, i + 1 == v.frames.size() ? RxResult::complete : RxResult::in_progress) << file << v.tag << i;
      }
      const Transfer& t = rx.transfer();
      EXPECT_EQ(std::vector<std::uint8_t>(t.payload, t.payload + t.len), v.payload) << file << " " << v.tag;
      EXPECT_EQ(t.data_type_id, kVectors[k].type->id);
      EXPECT_EQ(t.source, kVectors[k].source);
      EXPECT_EQ(t.transfer_id, kVectors[k].transfer_id);
      EXPECT_EQ(t.priority, kVectors[k].priority);
      expect_vector_fields<S>(k, t);
    }
    EXPECT_EQ(rx.counters().accepted, 3u);  // "rx transfers decoded: 3"
    EXPECT_EQ(rx.counters().total_rejected(), 0u);
  }
}

TYPED_TEST(DroneCan, RawImuFitsOneCanFdFrameWithoutTailArrayOptimisation) {
  using S = TypeParam;
  RawImu<S> m = vector_raw_imu<S>();
  m.covariance_len = 6;
  for (int i = 0; i < 6; ++i) m.covariance[std::size_t(i)] = S(0.25) * S(i + 1);
  std::uint8_t buf[128];
  const std::size_t n = encode_raw_imu(m, false, buf, sizeof buf);
  EXPECT_EQ(n, 60u);  // 376 bits + 6-bit length + 6 x 16 bits = 478 bits
  const std::size_t n_classic = encode_raw_imu(m, true, buf + 64, 64);
  EXPECT_EQ(n_classic, 59u);
  EXPECT_EQ(frames_needed(n, true), 1u);
  EXPECT_EQ(frames_needed(n_classic, false), 9u);
  CanFrame f;
  ASSERT_EQ(encode_transfer(16, kRawImu, 42, 9, buf, n, true, &f, 1), 1u);
  EXPECT_TRUE(f.fd);
  EXPECT_EQ(f.len, 64);  // 60 + tail = 61, padded to the FD length 64
  EXPECT_EQ(f.data[63], 0xC9);  // start, end, toggle 0, transfer ID 9
  Rx rx(kGimbalTypes.data(), kGimbalTypes.size());
  ASSERT_EQ(rx.accept(f, 10), RxResult::complete);
  EXPECT_TRUE(rx.transfer().fd);
  EXPECT_EQ(rx.transfer().len, 63u);  // the padding is part of the payload; the decoder ignores it
  RawImu<S> back;
  ASSERT_EQ(decode_raw_imu(rx.transfer().payload, rx.transfer().len, false, back), Reject::none);
  EXPECT_EQ(back.covariance_len, 6);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(back.covariance[std::size_t(i)], S(0.25) * S(i + 1));
  // Read with the classic rule (TAO), the same bytes would be a different message: the receiver
  // must know which bus a transfer came from (Transfer::fd).
  RawImu<S> wrong;
  EXPECT_NE(decode_raw_imu(rx.transfer().payload, rx.transfer().len, true, wrong) == Reject::none &&
                wrong.covariance_len == 6,
            true);
}

TYPED_TEST(DroneCan, MultiFrameCanFdTransferReassembles) {
  using S = TypeParam;
  RawImu<S> m = vector_raw_imu<S>();
  m.covariance_len = 36;
  for (std::size_t i = 0; i < 36; ++i) m.covariance[i] = S(i) / S(8);
  std::uint8_t buf[128];
  const std::size_t n = encode_raw_imu(m, false, buf, sizeof buf);
  EXPECT_EQ(n, 120u);
  CanFrame f[3];
  ASSERT_EQ(encode_transfer(16, kRawImu, 42, 3, buf, n, true, f, 3), 2u);
  EXPECT_EQ(f[0].len, 64);  // CRC + 61 payload bytes + tail
  EXPECT_EQ(f[1].len, 64);  // 59 payload bytes, 4 of padding, tail
  Rx rx(kGimbalTypes.data(), kGimbalTypes.size());
  EXPECT_EQ(rx.accept(f[0], 1), RxResult::in_progress);
  ASSERT_EQ(rx.accept(f[1], 2), RxResult::complete) << reject_name(rx.last_reject());
  EXPECT_EQ(rx.transfer().len, 124u);
  RawImu<S> back;
  ASSERT_EQ(decode_raw_imu(rx.transfer().payload, rx.transfer().len, false, back), Reject::none);
  EXPECT_EQ(back.covariance_len, 36);
  for (std::size_t i = 0; i < 36; ++i) EXPECT_EQ(back.covariance[i], S(i) / S(8));
  // A non-final CAN FD frame shorter than 64 bytes is refused.
  CanFrame short_first = f[0];
  short_first.len = 48;
  short_first.data[47] = f[0].data[63];
  Rx rx2(kGimbalTypes.data(), kGimbalTypes.size());
  EXPECT_EQ(rx2.accept(short_first, 1), RxResult::rejected);
  EXPECT_EQ(rx2.last_reject(), Reject::wrong_length);
}

TYPED_TEST(DroneCan, MessagesRoundTripForBothEncodings) {
  using S = TypeParam;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  for (int trial = 0; trial < 300; ++trial) {
    for (const bool tao : {true, false}) {
      GimbalStatus<S> st;
      st.gimbal_id = static_cast<std::uint8_t>(rng());
      st.command_mode = static_cast<std::uint8_t>(rng() % 4);
      for (S& q : st.camera_orientation_in_body_frame_xyzw) q = S(u(rng));
      st.covariance_len = static_cast<std::uint8_t>(rng() % 10);
      for (S& c : st.camera_orientation_in_body_frame_covariance) c = S(u(rng));
      std::uint8_t buf[128];
      const std::size_t n = encode_gimbal_status(st, tao, buf, sizeof buf);
      ASSERT_GT(n, 0u);
      GimbalStatus<S> b;
      ASSERT_EQ(decode_gimbal_status(buf, n, tao, b), Reject::none);
      EXPECT_EQ(b.gimbal_id, st.gimbal_id);
      EXPECT_EQ(b.command_mode, st.command_mode);
      ASSERT_EQ(b.covariance_len, st.covariance_len);
      for (int i = 0; i < 4; ++i)
        EXPECT_NEAR(double(b.camera_orientation_in_body_frame_xyzw[std::size_t(i)]),
                    double(st.camera_orientation_in_body_frame_xyzw[std::size_t(i)]), 4 * kF16);
      for (int i = 0; i < st.covariance_len; ++i)
        EXPECT_NEAR(double(b.camera_orientation_in_body_frame_covariance[std::size_t(i)]),
                    double(st.camera_orientation_in_body_frame_covariance[std::size_t(i)]), 4 * kF16);

      RawImu<S> imu;
      imu.timestamp_usec = (std::uint64_t(rng()) << 24 ^ rng()) & ((std::uint64_t(1) << 56) - 1);
      imu.integration_interval = S(u(rng));
      for (S& x : imu.rate_gyro_integral) x = S(u(rng));
      for (S& x : imu.accelerometer_latest) x = S(u(rng));
      imu.covariance_len = static_cast<std::uint8_t>(rng() % 37);
      const std::size_t m = encode_raw_imu(imu, tao, buf, sizeof buf);
      ASSERT_GT(m, 0u);
      RawImu<S> ib;
      ASSERT_EQ(decode_raw_imu(buf, m, tao, ib), Reject::none);
      EXPECT_EQ(ib.timestamp_usec, imu.timestamp_usec);
      EXPECT_EQ(ib.covariance_len, imu.covariance_len);
      EXPECT_NEAR(double(ib.integration_interval), double(imu.integration_interval),
                  4 * f32_tolerance<S>());
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(double(ib.rate_gyro_integral[std::size_t(i)]), double(imu.rate_gyro_integral[std::size_t(i)]),
                    4 * f32_tolerance<S>());
        EXPECT_NEAR(double(ib.accelerometer_latest[std::size_t(i)]), double(imu.accelerometer_latest[std::size_t(i)]),
                    4 * kF16);
      }
    }
  }
}

TEST(DroneCanMessages, MalformedPayloadsAreRefusedWithTheirReason) {
  std::uint8_t p[128] = {0xD2, 0x04, 0x00, 0x00, 0x50, 0xEF, 0xBE};
  NodeStatus ns;
  EXPECT_EQ(decode_node_status(p, 6, ns), Reject::truncated);
  p[4] = 0x28;  // health 0, mode 5, sub_mode 0
  EXPECT_EQ(decode_node_status(p, 7, ns), Reject::out_of_range);

  RawImu<float> imu = vector_raw_imu<float>();
  std::uint8_t b[128];
  std::size_t n = encode_raw_imu(imu, true, b, sizeof b);
  RawImu<float> out;
  EXPECT_EQ(decode_raw_imu(b, n - 1, true, out), Reject::truncated);
  imu.rate_gyro_latest[1] = std::numeric_limits<float>::quiet_NaN();
  n = encode_raw_imu(imu, true, b, sizeof b);
  EXPECT_EQ(decode_raw_imu(b, n, true, out), Reject::not_finite);
  imu = vector_raw_imu<float>();
  n = encode_raw_imu(imu, false, b, sizeof b);
  b[47] = 0xFC;  // covariance length prefix 63 > 36 (its 6 bits lead byte 47)
  EXPECT_EQ(decode_raw_imu(b, 128, false, out), Reject::out_of_range);

  AngularCommand<float> cmd = vector_angular_command<float>();
  cmd.command_mode = 3;  // GEO_POI: not valid for this message
  n = encode_angular_command(cmd, b, sizeof b);
  AngularCommand<float> cb;
  EXPECT_EQ(decode_angular_command(b, n, cb), Reject::out_of_range);
  cmd.command_mode = 1;
  cmd.quaternion_xyzw[0] = 1e6f;  // beyond float16: infinity
  n = encode_angular_command(cmd, b, sizeof b);
  EXPECT_EQ(decode_angular_command(b, n, cb), Reject::not_finite);
  EXPECT_EQ(decode_angular_command(b, 9, cb), Reject::truncated);

  GimbalStatus<float> st;
  st.command_mode = 4;
  n = encode_gimbal_status(st, true, b, sizeof b);
  GimbalStatus<float> sb;
  EXPECT_EQ(decode_gimbal_status(b, n, true, sb), Reject::out_of_range);
  st.command_mode = 0;
  st.covariance_len = 9;
  n = encode_gimbal_status(st, false, b, sizeof b);
  b[10] = 0xF0;  // length prefix 15 > 9
  EXPECT_EQ(decode_gimbal_status(b, n, false, sb), Reject::out_of_range);
  EXPECT_EQ(decode_gimbal_status(b, 11, true, sb), Reject::none);  // TAO: 1 byte left, no item
  st.covariance_len = 10;
  EXPECT_EQ(encode_gimbal_status(st, true, b, sizeof b), 0u);
}

// ---- the hostile bus -------------------------------------------------------------------------

/// The RawIMU transfer of the vectors (7 frames), transfer ID tid, from source src.
std::vector<CanFrame> raw_imu_frames(std::uint8_t tid, std::uint8_t src = 42) {
  std::uint8_t buf[128];
  const std::size_t n = encode_raw_imu(vector_raw_imu<float>(), true, buf, sizeof buf);
  std::vector<CanFrame> f(8);
  f.resize(encode_transfer(16, kRawImu, src, tid, buf, n, false, f.data(), f.size()));
  return f;
}

struct Feed {
  Rx rx{kGimbalTypes.data(), kGimbalTypes.size()};
  std::uint64_t now = 1'000'000;
  int complete = 0;
  void frames(const std::vector<CanFrame>& fs, std::uint64_t step = 100) {
    for (const CanFrame& f : fs) one(f, step);
  }
  RxResult one(const CanFrame& f, std::uint64_t step = 100) {
    const RxResult r = rx.accept(f, now += step);
    if (r == RxResult::complete) ++complete;
    return r;
  }
  std::uint32_t operator[](Reject r) const { return rx.counters()[r]; }
};

TEST(DroneCanReceiver, MissingFrameIsAToggleErrorThenABadCrc) {
  Feed feed;
  auto f = raw_imu_frames(5);
  f.erase(f.begin() + 3);
  feed.frames(f);
  EXPECT_EQ(feed.complete, 0);
  EXPECT_EQ(feed[Reject::toggle_error], 1u);
  EXPECT_EQ(feed[Reject::bad_crc], 1u);
  feed.frames(raw_imu_frames(6));  // the next transfer is whole again
  EXPECT_EQ(feed.complete, 1);
}

TEST(DroneCanReceiver, RepeatedFrameIsDroppedAndTheTransferCompletes) {
  Feed feed;
  auto f = raw_imu_frames(5);
  f.insert(f.begin() + 2, f[2]);
  feed.frames(f);
  EXPECT_EQ(feed.complete, 1);
  EXPECT_EQ(feed[Reject::toggle_error], 1u);
  EXPECT_EQ(feed.rx.counters().total_rejected(), 1u);
}

TEST(DroneCanReceiver, CorruptedPayloadIsABadCrc) {
  Feed feed;
  auto f = raw_imu_frames(5);
  f[4].data[2] ^= 0x10;
  feed.frames(f);
  EXPECT_EQ(feed.complete, 0);
  EXPECT_EQ(feed[Reject::bad_crc], 1u);
}

TEST(DroneCanReceiver, MissingStartAndForeignTransferIdsAreRefused) {
  Feed feed;
  auto f = raw_imu_frames(5);
  feed.frames({f.begin() + 1, f.end()});  // no start frame
  EXPECT_EQ(feed[Reject::missed_start], 6u);
  feed.frames({f.begin(), f.begin() + 3});
  auto other = raw_imu_frames(6);
  EXPECT_EQ(feed.one(other[3]), RxResult::rejected);  // a continuation of another transfer
  EXPECT_EQ(feed[Reject::unexpected_transfer_id], 1u);
  feed.frames({f.begin() + 3, f.end()});
  EXPECT_EQ(feed.complete, 1);
}

TEST(DroneCanReceiver, RepeatedAndOlderTransferIdsAreStale) {
  Feed feed;
  feed.frames(raw_imu_frames(5));
  ASSERT_EQ(feed.complete, 1);
  const auto again = raw_imu_frames(5);  // a replay of the same transfer
  EXPECT_EQ(feed.one(again[0]), RxResult::rejected);
  EXPECT_EQ(feed[Reject::stale_transfer_id], 1u);
  feed.frames({again.begin() + 1, again.end()});
  EXPECT_EQ(feed[Reject::missed_start], 6u);
  EXPECT_EQ(feed.one(raw_imu_frames(3)[0]), RxResult::rejected);  // older
  EXPECT_EQ(feed.one(raw_imu_frames(22)[0]), RxResult::rejected);  // 17 ahead: treated as older
  EXPECT_EQ(feed[Reject::stale_transfer_id], 3u);
  feed.frames(raw_imu_frames(21));  // 16 ahead (transfers lost in between): accepted
  EXPECT_EQ(feed.complete, 2);
  // Transfer IDs wrap: 31 -> 0.
  feed.frames(raw_imu_frames(31));
  feed.frames(raw_imu_frames(0));
  EXPECT_EQ(feed.complete, 4);
}

TEST(DroneCanReceiver, NewerStartAbandonsTheOpenTransfer) {
  Feed feed;
  const auto a = raw_imu_frames(5);
  feed.frames({a.begin(), a.begin() + 4});
  feed.frames(raw_imu_frames(6));
  EXPECT_EQ(feed.complete, 1);
  EXPECT_EQ(feed[Reject::incomplete_transfer], 1u);
  EXPECT_EQ(feed.rx.transfer().transfer_id, 6);
}

TEST(DroneCanReceiver, TimeoutsEndTransfersAndForgetTransferIds) {
  Feed feed;
  const auto a = raw_imu_frames(5);
  feed.frames({a.begin(), a.begin() + 3});
  EXPECT_EQ(feed.one(a[3], Rx::kDefaultTimeoutUs + 1), RxResult::rejected);  // too late
  EXPECT_EQ(feed[Reject::missed_start], 1u);
  EXPECT_EQ(feed[Reject::timed_out], 1u);
  // Silent for longer than the timeout, the same source may restart with any transfer ID.
  feed.now += Rx::kDefaultTimeoutUs + 1;
  feed.frames(raw_imu_frames(5));
  EXPECT_EQ(feed.complete, 1);
  // expire() ends an open transfer whose frames stopped coming.
  const auto b = raw_imu_frames(6);
  feed.frames({b.begin(), b.begin() + 2});
  EXPECT_EQ(feed.rx.sessions_in_use(), 1u);
  feed.rx.expire(feed.now + Rx::kDefaultTimeoutUs + 1);
  EXPECT_EQ(feed[Reject::timed_out], 2u);
  EXPECT_EQ(feed.rx.sessions_in_use(), 0u);
}

TEST(DroneCanReceiver, FixedCapacityRefusesAndThenReusesSilentSessions) {
  Receiver<2, 128> rx(kGimbalTypes.data(), kGimbalTypes.size());
  std::uint64_t now = 10;
  const auto a = raw_imu_frames(1, 10), b = raw_imu_frames(1, 11), c = raw_imu_frames(1, 12);
  EXPECT_EQ(rx.accept(a[0], now), RxResult::in_progress);
  EXPECT_EQ(rx.accept(b[0], now), RxResult::in_progress);
  EXPECT_EQ(rx.accept(c[0], now), RxResult::rejected);
  EXPECT_EQ(rx.counters()[Reject::no_session], 1u);
  now += Receiver<2, 128>::kDefaultTimeoutUs + 1;
  EXPECT_EQ(rx.accept(c[0], now), RxResult::in_progress);  // a timed-out session was reused
  EXPECT_EQ(rx.counters()[Reject::timed_out], 1u);
  for (std::size_t i = 1; i < c.size(); ++i) rx.accept(c[i], now);
  EXPECT_EQ(rx.counters().accepted, 1u);
}

TEST(DroneCanReceiver, FramesOfTheWrongShapeAreRefused) {
  Feed feed;
  auto f = raw_imu_frames(5);
  CanFrame standard = f[0];
  standard.extended = false;
  standard.id &= 0x7FF;
  EXPECT_EQ(feed.one(standard), RxResult::rejected);
  EXPECT_EQ(feed[Reject::wrong_format], 1u);
  CanFrame empty = f[0];
  empty.len = 0;
  EXPECT_EQ(feed.one(empty), RxResult::rejected);
  CanFrame short_start = f[0];
  short_start.len = 5;
  short_start.data[4] = f[0].data[7];
  EXPECT_EQ(feed.one(short_start), RxResult::rejected);
  EXPECT_EQ(feed[Reject::wrong_length], 2u);
  CanFrame rtr = f[0];
  rtr.rtr = true;
  EXPECT_EQ(feed.one(rtr), RxResult::rejected);
  EXPECT_EQ(feed[Reject::remote_frame], 1u);
  CanFrame wide = f[0];
  wide.id = 0x20000000;
  EXPECT_EQ(feed.one(wide), RxResult::rejected);
  EXPECT_EQ(feed[Reject::malformed_frame], 1u);
  CanFrame unknown = f[0];
  unknown.id = message_frame_id(16, 1001, 42);
  EXPECT_EQ(feed.one(unknown), RxResult::rejected);
  EXPECT_EQ(feed[Reject::unknown_type], 1u);
  CanFrame service = f[0];
  service.id = service_frame_id(16, 1, true, 10, 42);
  CanFrame anonymous = f[0];
  anonymous.id = message_frame_id(16, 341, 0);
  EXPECT_EQ(feed.one(service), RxResult::rejected);
  EXPECT_EQ(feed.one(anonymous), RxResult::rejected);
  EXPECT_EQ(feed[Reject::unsupported], 2u);
  CanFrame toggled = f[0];
  toggled.data[7] |= 0x20;  // start frame with toggle 1
  EXPECT_EQ(feed.one(toggled), RxResult::rejected);
  EXPECT_EQ(feed[Reject::toggle_error], 1u);
  // NodeStatus is 7 bytes at most: a 3-frame "NodeStatus" is too long.
  std::uint8_t big[20] = {};
  CanFrame ns[4];
  ASSERT_EQ(encode_transfer(24, kNodeStatus, 42, 1, big, sizeof big, false, ns, 4), 4u);
  for (const CanFrame& x : ns) feed.one(x);
  EXPECT_EQ(feed[Reject::too_long], 1u);
  EXPECT_EQ(feed[Reject::missed_start], 2u);  // the frames after it
  EXPECT_EQ(feed.complete, 0);
  EXPECT_EQ(feed.rx.counters().accepted, 0u);
}

TEST(DroneCanReceiver, SourcesAndTypesAreTrackedSeparately) {
  Feed feed;
  const auto a = raw_imu_frames(5, 10), b = raw_imu_frames(9, 11);
  std::uint8_t p[8];
  CanFrame ns;
  ASSERT_EQ(encode_transfer(24, kNodeStatus, 10, 5, p, encode_node_status(vector_node_status(), p, 8), false, &ns, 1), 1u);
  for (std::size_t i = 0; i < a.size(); ++i) {  // interleaved sources, a NodeStatus in the middle
    feed.one(a[i]);
    feed.one(b[i]);
    if (i == 3) {
      EXPECT_EQ(feed.one(ns), RxResult::complete);
    }
  }
  EXPECT_EQ(feed.complete, 3);
  EXPECT_EQ(feed.rx.counters().total_rejected(), 0u);
}

}  // namespace
