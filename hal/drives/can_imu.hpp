// The tool-frame IMU over DroneCAN: uavcan.equipment.ahrs.RawIMU from one configured node,
// classic multi-frame or CAN FD single-frame (dronecan::Receiver reassembles both), its
// integrals' mean (or latest sample) rotated into {t}, stamped by the node's clock through the
// tracked offset (docs/drives.md). Freestanding, fixed size, no heap.
#pragma once

#include "../can_config.hpp"
#include "../interfaces.hpp"
#include "../protocols/dronecan/messages.hpp"
#include "../protocols/dronecan/transport.hpp"
#include "common.hpp"

#include <Eigen/Core>

#include <array>
#include <cstddef>
#include <cstdint>

namespace gimbal::hal::drives {

template <typename S> class CanImu final : public ImuSource<S> {
 public:
  CanImu(const Clock& clock, const can::ImuConfig<S>& config)
      : clock_(clock), cfg_(config), rx_(&protocols::dronecan::kRawImu, 1) {
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) rotation_(r, c) = cfg_.rotation[static_cast<std::size_t>(3 * r + c)];
    error_ = validate();
  }
  CanImu(const CanImu&) = delete;
  CanImu& operator=(const CanImu&) = delete;

  ConfigError config_error() const { return error_; }

  /// The newest sample; true when it is new since the previous call. When the last sample
  /// grows older than timeout_ns, one call returns true with that sample flagged valid =
  /// false (the estimator skips it, the supervisor's own IMU timeout runs on); later calls
  /// return false until a new sample arrives.
  bool read(ImuSample<S>& out) override {
    if (fresh_) {
      fresh_ = false;
      out = sample_;
      out.valid = elapsed_ns(sample_.timestamp_ns, clock_.now_ns()) <= cfg_.timeout_ns;
      stale_reported_ = !out.valid;
      return true;
    }
    if (have_ && !stale_reported_ && elapsed_ns(sample_.timestamp_ns, clock_.now_ns()) > cfg_.timeout_ns) {
      stale_reported_ = true;
      out = sample_;
      out.valid = false;
      return true;
    }
    return false;
  }

  /// Takes a received frame. False when it is not a RawIMU message frame (not ours); true
  /// when it is, whether it came from the configured node (fed to the reassembly) or not
  /// (refused, counted unknown_node). The sample's timestamp is its instant by the node's own
  /// stamp on our clock (sample_instant), or the receive time of the frame that completes the
  /// transfer when the node's stamp is unusable.
  bool handle(const ReceivedFrame& rf) {
    if (error_ != ConfigError::none) return false;
    const CanFrame& f = rf.frame;
    if (!f.extended || f.id > kMaxExtendedId) return false;
    const protocols::dronecan::FrameId id = protocols::dronecan::parse_frame_id(f.id);
    if (id.service || id.anonymous() || id.data_type_id != protocols::dronecan::kRawImu.id) return false;
    if (id.source != cfg_.node_id) {
      counters_.count(protocols::Reject::unknown_node);
      return true;
    }
    if (rx_.accept(f, to_us(rf.timestamp_ns)) != protocols::dronecan::RxResult::complete) return true;
    const protocols::dronecan::Transfer& t = rx_.transfer();
    protocols::dronecan::RawImu<S> m;
    if (counters_.count(protocols::dronecan::decode_raw_imu(t.payload, t.len, !t.fd, m)) != protocols::Reject::none)
      return true;
    // The means over the integration interval where the node sends it (every sample of a sensor
    // faster than this loop counts, and in float32 rather than the latest's float16), else the
    // latest sample. Stamped at the node's instant, the interval's end (the supervisor's IMU
    // timeout then runs from the newest sensor sample; the mean is of half the interval before,
    // which imu_latency may add: docs/drives.md).
    const S T = m.integration_interval;
    const bool means = T > S(0) && T <= kMaxIntervalS;
    Vec3<S> gyro, accel;
    for (int k = 0; k < 3; ++k) {
      const std::size_t i = static_cast<std::size_t>(k);
      gyro(k) = means ? m.rate_gyro_integral[i] / T : m.rate_gyro_latest[i];
      accel(k) = means ? m.accelerometer_integral[i] / T : m.accelerometer_latest[i];
    }
    sample_.gyro = rotation_ * gyro;
    sample_.accel = rotation_ * accel;
    sample_.timestamp_ns = sample_instant(m.timestamp_usec, rf.timestamp_ns);
    sample_.valid = true;
    have_ = true;
    fresh_ = true;
    count_up(samples_);
    return true;
  }

  /// Ends reassemblies that stalled (counted timed_out in receiver_counters()).
  void expire(TimeNs now) { rx_.expire(to_us(now)); }

  /// Transfers from the configured node: accepted (decoded samples) and refused by the message
  /// decoder (truncated, not_finite, ...); frames from other nodes (unknown_node).
  const protocols::RejectCounters& counters() const { return counters_; }
  /// Frame-level reassembly of the configured node's frames (bad_crc, toggle_error, ...).
  const protocols::RejectCounters& receiver_counters() const { return rx_.counters(); }
  std::uint32_t samples() const { return samples_; }
  const Eigen::Matrix<S, 3, 3>& rotation() const { return rotation_; }

 private:
  /// The sample's instant on our clock, from the node's own stamp (RawIMU's timestamp_usec: the
  /// sample's instant on the node's clock) and the clocks' offset, tracked as the least (receipt
  /// - node time) seen: the fastest delivery's. The stamp is then the sample's instant plus the
  /// bus's least delay (what imu_latency configures), not plus the age at which the node happened
  /// to publish it (a sensor not synchronised with the publication: up to a sample period, which
  /// the latency compensation would not see). The least rises by at most 244 ppm (1/4096) of the
  /// time between samples, so a node clock up to that much slower than ours is followed; a sample that
  /// would be stamped more than kReanchorNs before its receipt restarts the tracking. A node that
  /// sends 0 (unknown), a stamp that does not advance (a node that rebooted, or never fills it)
  /// or one past 2^53 us is stamped at its receipt, as before session 19.
  TimeNs sample_instant(std::uint64_t node_us, TimeNs received_ns) {
    const bool usable = node_us != 0 && node_us < (std::uint64_t(1) << 53) && (!have_offset_ || node_us > last_node_us_);
    last_node_us_ = node_us;
    if (!usable) {
      have_offset_ = false;
      return received_ns;
    }
    const TimeNs node_ns = static_cast<TimeNs>(node_us) * 1000;
    const TimeNs lag = received_ns - node_ns;  // the offset plus this delivery's delay
    if (!have_offset_ || lag > offset_ns_ + kReanchorNs) {
      offset_ns_ = lag;
    } else {
      const TimeNs dt = received_ns - last_received_ns_;
      const TimeNs risen = offset_ns_ + (dt > 0 ? dt >> 12 : 0);  // 1/4096: 244 ppm, by a shift (no 64-bit division)
      offset_ns_ = lag < risen ? lag : risen;
    }
    have_offset_ = true;
    last_received_ns_ = received_ns;
    return node_ns + offset_ns_;
  }

  ConfigError validate() const {
    if (cfg_.node_id < 1 || cfg_.node_id > 127) return ConfigError::bad_node_id;
    if (cfg_.timeout_ns <= 0) return ConfigError::bad_timeout;
    for (const S x : cfg_.rotation)
      if (!finite(x)) return ConfigError::bad_rotation;
    // Orthonormal with det +1, to a tolerance that float configuration files meet.
    const S tol = sizeof(S) == sizeof(float) ? S(1e-4) : S(1e-6);
    const Eigen::Matrix<S, 3, 3> e = rotation_ * rotation_.transpose() - Eigen::Matrix<S, 3, 3>::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c)
        if (abs_of(e(r, c)) > tol) return ConfigError::bad_rotation;
    const Eigen::Matrix<S, 3, 3>& m = rotation_;
    const S det = m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1)) - m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0)) +
                  m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0));
    if (det < S(0)) return ConfigError::bad_rotation;
    return ConfigError::none;
  }

  const Clock& clock_;
  can::ImuConfig<S> cfg_;
  Eigen::Matrix<S, 3, 3> rotation_ = Eigen::Matrix<S, 3, 3>::Identity();
  /// One session: one (RawIMU, node) pair; other nodes never reach it.
  protocols::dronecan::Receiver<1, 136> rx_;
  ConfigError error_ = ConfigError::none;
  ImuSample<S> sample_{};
  bool have_ = false;
  bool fresh_ = false;
  // sample_instant's clock offset tracking.
  static constexpr TimeNs kReanchorNs = 100'000'000;
  static constexpr S kMaxIntervalS = S(0.1);  ///< longer integration intervals are not taken as means
  bool have_offset_ = false;
  TimeNs offset_ns_ = 0, last_received_ns_ = 0;
  std::uint64_t last_node_us_ = 0;
  bool stale_reported_ = false;
  protocols::RejectCounters counters_{};
  std::uint32_t samples_ = 0;
};

}  // namespace gimbal::hal::drives
