// libFuzzer target: the DroneCAN message decoders (hal/protocols/dronecan/messages.hpp) on
// raw payloads, with and without the tail array optimisation.
// Invariant: a decoded message encodes and decodes back to the same values (bit for bit).
#include "fuzz_input.hpp"
#include "protocols/dronecan/messages.hpp"

#include <cstring>

using namespace gimbal::protocols;
using namespace gimbal::protocols::dronecan;

namespace {

template <typename S> bool same_bits(S a, S b) { return std::memcmp(&a, &b, sizeof a) == 0 || (a != a && b != b); }
template <typename S, std::size_t N> bool same_bits(const std::array<S, N>& a, const std::array<S, N>& b, std::size_t n = N) {
  for (std::size_t i = 0; i < n; ++i)
    if (!same_bits(a[i], b[i])) return false;
  return true;
}

template <typename S> void check(const std::uint8_t* p, std::size_t n) {
  std::uint8_t buf[256];
  NodeStatus ns, ns2;
  if (decode_node_status(p, n, ns) == Reject::none) {
    const std::size_t m = encode_node_status(ns, buf, sizeof buf);
    FUZZ_CHECK(m == 7 && std::memcmp(buf, p, 7) == 0);
    FUZZ_CHECK(decode_node_status(buf, m, ns2) == Reject::none);
  }
  for (const bool tao : {true, false}) {
    RawImu<S> imu, imu2;
    if (decode_raw_imu(p, n, tao, imu) == Reject::none) {
      const std::size_t m = encode_raw_imu(imu, tao, buf, sizeof buf);
      FUZZ_CHECK(m > 0 && m <= n);
      FUZZ_CHECK(decode_raw_imu(buf, m, tao, imu2) == Reject::none);
      FUZZ_CHECK(imu2.timestamp_usec == imu.timestamp_usec && imu2.covariance_len == imu.covariance_len);
      FUZZ_CHECK(same_bits(imu.integration_interval, imu2.integration_interval));
      FUZZ_CHECK(same_bits(imu.rate_gyro_latest, imu2.rate_gyro_latest));
      FUZZ_CHECK(same_bits(imu.rate_gyro_integral, imu2.rate_gyro_integral));
      FUZZ_CHECK(same_bits(imu.accelerometer_latest, imu2.accelerometer_latest));
      FUZZ_CHECK(same_bits(imu.accelerometer_integral, imu2.accelerometer_integral));
      FUZZ_CHECK(same_bits(imu.covariance, imu2.covariance, imu.covariance_len));
    }
    GimbalStatus<S> st, st2;
    if (decode_gimbal_status(p, n, tao, st) == Reject::none) {
      const std::size_t m = encode_gimbal_status(st, tao, buf, sizeof buf);
      FUZZ_CHECK(m > 0 && m <= n);
      FUZZ_CHECK(decode_gimbal_status(buf, m, tao, st2) == Reject::none);
      FUZZ_CHECK(st2.gimbal_id == st.gimbal_id && st2.command_mode == st.command_mode &&
                 st2.covariance_len == st.covariance_len);
      FUZZ_CHECK(same_bits(st.camera_orientation_in_body_frame_xyzw, st2.camera_orientation_in_body_frame_xyzw));
      FUZZ_CHECK(same_bits(st.camera_orientation_in_body_frame_covariance,
                           st2.camera_orientation_in_body_frame_covariance, st.covariance_len));
    }
  }
  AngularCommand<S> ac, ac2;
  if (decode_angular_command(p, n, ac) == Reject::none) {
    const std::size_t m = encode_angular_command(ac, buf, sizeof buf);
    FUZZ_CHECK(m == 10 && std::memcmp(buf, p, 10) == 0);  // float16 values survive S exactly
    FUZZ_CHECK(decode_angular_command(buf, m, ac2) == Reject::none);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  check<float>(data, size);
  check<double>(data, size);
  return 0;
}
