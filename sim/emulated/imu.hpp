// An emulated DroneCAN IMU node: publishes uavcan.equipment.ahrs.RawIMU from an IMU source
// (the plant's sensor model) in the IMU's own axes (the inverse of the configured mount
// rotation applied), as a classic multi-frame transfer (CRC, toggles, transfer IDs) or one CAN FD
// frame, plus uavcan.protocol.NodeStatus at 1 Hz. It can be told to go silent (fault tests).
#pragma once

#include "common.hpp"
#include "hal/interfaces.hpp"
#include "hal/protocols/dronecan/messages.hpp"
#include "hal/protocols/dronecan/transport.hpp"

#include <array>
#include <cstdint>

namespace gimbal::sim::emulated {

template <typename S> struct ImuOptions {
  /// RawIMU publication rate [Hz]; 0: one transfer per new sample of the source.
  double rate_hz = 0;
  /// Period of the source's samples [s] (the integrals' time step); <= 0: the time between
  /// consecutive samples (the first one then adds nothing). EmulatedGimbal sets the plant's.
  double sample_period_s = 0;
  std::uint8_t raw_imu_priority = 16;
  std::uint8_t node_status_priority = 16;
  hal::TimeNs node_status_period_ns = 1'000'000'000;
  /// The node's own clock, which RawIMU's timestamp_usec reads: the plant's time times
  /// (1 + ppm 1e-6), plus the offset (a node booted before the plant's time 0, its crystal fast by
  /// 20 ppm): the firmware must not take it for its own (hal/drives/can_imu.hpp).
  hal::TimeNs node_clock_offset_ns = 3'210'987'000;
  double node_clock_ppm = 20;
};

template <typename S> class EmulatedImu {
 public:
  using RawImu = protocols::dronecan::RawImu<S>;

  EmulatedImu() = default;
  /// fd: publish RawIMU in one CAN FD frame (no tail array optimisation), else classic frames.
  EmulatedImu(const hal::can::ImuConfig<S>& c, bool fd, const ImuOptions<S>& o, hal::TimeNs now = 0) {
    configure(c, fd, o, now);
  }

  void configure(const hal::can::ImuConfig<S>& c, bool fd, const ImuOptions<S>& o, hal::TimeNs now = 0) {
    *this = EmulatedImu{};
    node_id_ = c.node_id;
    rotation_ = c.rotation;
    fd_ = fd;
    options_ = o;
    start_ns_ = now;
    node_status_.start(now, o.node_status_period_ns);
    if (o.rate_hz > 0) raw_imu_.start(now, hal::TimeNs(1e9 / o.rate_hz + 0.5));
  }

  /// Takes the newest sample of the source, if there is one (call after every plant advance).
  void poll(hal::ImuSource<S>& source) {
    hal::ImuSample<S> s;
    if (!source.read(s) || !s.valid) return;
    const S dt = options_.sample_period_s > 0 ? S(options_.sample_period_s)
                 : latest_.valid               ? S(double(s.timestamp_ns - latest_.timestamp_ns) * 1e-9)
                                               : S(0);
    latest_ = s;
    fresh_ = true;
    const Vec3<S> g = to_imu_axes(s.gyro), a = to_imu_axes(s.accel);
    for (int k = 0; k < 3; ++k) {
      gyro_integral_[std::size_t(k)] += g(k) * dt;
      accel_integral_[std::size_t(k)] += a(k) * dt;
    }
    interval_ += dt;
  }

  /// The RawIMU message of the newest sample, with the integrals since the previous one published.
  RawImu message() const {
    RawImu m;
    const double node_ns = double(latest_.timestamp_ns) * (1 + options_.node_clock_ppm * 1e-6) + double(options_.node_clock_offset_ns);
    m.timestamp_usec = std::uint64_t(node_ns > 0 ? node_ns * 1e-3 : 0) & ((std::uint64_t(1) << 56) - 1);
    m.integration_interval = interval_;
    const Vec3<S> g = to_imu_axes(latest_.gyro), a = to_imu_axes(latest_.accel);
    for (int k = 0; k < 3; ++k) {
      const auto i = std::size_t(k);
      m.rate_gyro_latest[i] = g(k);
      m.accelerometer_latest[i] = a(k);
      m.rate_gyro_integral[i] = gyro_integral_[i];
      m.accelerometer_integral[i] = accel_integral_[i];
    }
    return m;
  }

  /// v (in {t}) in the IMU's axes: R^T v, R the configured rotation (row-major, IMU -> {t}).
  Vec3<S> to_imu_axes(const Vec3<S>& v) const {
    Vec3<S> out;
    for (int c = 0; c < 3; ++c)
      out(c) = rotation_[std::size_t(c)] * v(0) + rotation_[std::size_t(3 + c)] * v(1) + rotation_[std::size_t(6 + c)] * v(2);
    return out;
  }

  hal::TimeNs next_event_ns() const { return earliest(node_status_.next(), raw_imu_.next()); }

  /// Publishes what is due at now: RawIMU (per its rate, or for a new sample), NodeStatus.
  void emit(hal::CanBus& bus, hal::TimeNs now) {
    const bool imu_due = options_.rate_hz > 0 ? raw_imu_.due(now) : true;
    const bool status_due = node_status_.due(now);
    if (silent_) return;
    if (imu_due && fresh_) publish_raw_imu(bus);
    if (status_due) publish_node_status(bus, now);
  }

  /// Silent: nothing is published (the node is gone); schedules keep running.
  void set_silent(bool s) { silent_ = s; }
  bool silent() const { return silent_; }

  const hal::ImuSample<S>& latest() const { return latest_; }
  std::uint32_t raw_imu_transfers() const { return raw_imu_transfers_; }
  std::uint32_t node_status_transfers() const { return node_status_transfers_; }
  std::uint8_t next_raw_imu_transfer_id() const { return raw_imu_tid_; }
  const DeviceCounters& counters() const { return counters_; }
  std::uint8_t node_id() const { return node_id_; }
  bool fd() const { return fd_; }

 private:
  void send_transfer(hal::CanBus& bus, std::uint8_t priority, const protocols::dronecan::DataType& type,
                     std::uint8_t& tid, const std::uint8_t* payload, std::size_t len, bool fd) {
    const std::size_t n =
        protocols::dronecan::encode_transfer(priority, type, node_id_, tid, payload, len, fd, frames_.data(), frames_.size());
    if (n == 0) {
      hal::count_up(counters_.tx_failed);
      return;
    }
    for (std::size_t k = 0; k < n; ++k) send_counted(bus, frames_[k], counters_);
    tid = static_cast<std::uint8_t>((tid + 1) & 0x1F);
  }

  void publish_raw_imu(hal::CanBus& bus) {
    std::array<std::uint8_t, 128> payload{};
    const std::size_t len = protocols::dronecan::encode_raw_imu(message(), !fd_, payload.data(), payload.size());
    if (len == 0) {
      hal::count_up(counters_.tx_failed);
      return;
    }
    send_transfer(bus, options_.raw_imu_priority, protocols::dronecan::kRawImu, raw_imu_tid_, payload.data(), len, fd_);
    hal::count_up(raw_imu_transfers_);
    fresh_ = false;
    interval_ = S(0);
    gyro_integral_ = {};
    accel_integral_ = {};
  }

  void publish_node_status(hal::CanBus& bus, hal::TimeNs now) {
    protocols::dronecan::NodeStatus st;
    st.uptime_sec = static_cast<std::uint32_t>((now - start_ns_) / 1'000'000'000);
    std::array<std::uint8_t, 8> payload{};
    const std::size_t len = protocols::dronecan::encode_node_status(st, payload.data(), payload.size());
    send_transfer(bus, options_.node_status_priority, protocols::dronecan::kNodeStatus, node_status_tid_, payload.data(),
                  len, false);
    hal::count_up(node_status_transfers_);
  }

  std::uint8_t node_id_ = 10;
  std::array<S, 9> rotation_{S(1), S(0), S(0), S(0), S(1), S(0), S(0), S(0), S(1)};
  bool fd_ = false;
  ImuOptions<S> options_{};
  hal::TimeNs start_ns_ = 0;

  hal::ImuSample<S> latest_{};
  bool fresh_ = false;
  S interval_ = S(0);
  std::array<S, 3> gyro_integral_{}, accel_integral_{};
  bool silent_ = false;
  std::uint8_t raw_imu_tid_ = 0, node_status_tid_ = 0;
  std::uint32_t raw_imu_transfers_ = 0, node_status_transfers_ = 0;
  Schedule raw_imu_{}, node_status_{};
  std::array<hal::CanFrame, 8> frames_{};
  DeviceCounters counters_{};
};

}  // namespace gimbal::sim::emulated
