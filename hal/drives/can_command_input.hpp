// The autopilot side of the DroneCAN bus: uavcan.equipment.camera_gimbal.AngularCommand from
// the configured sources only, and what this gimbal publishes back (camera_gimbal.Status and
// uavcan.protocol.NodeStatus at configured rates). Freestanding, fixed size, no heap.
#pragma once

#include "../can_config.hpp"
#include "../interfaces.hpp"
#include "../protocols/dronecan/messages.hpp"
#include "../protocols/dronecan/transport.hpp"
#include "common.hpp"

#include <Eigen/Core>

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>

namespace gimbal::hal::drives {

using protocols::dronecan::GimbalMode;

/// An accepted AngularCommand, quaternions as w, x, y, z (DroneCAN sends x, y, z, w), in the
/// loop's own axes (x forward, y left, z up) whatever `CommandInputConfig::frame` the bus uses.
template <typename S> struct GimbalCommand {
  GimbalMode mode = GimbalMode::orientation_body_frame;
  /// Orientation modes: the commanded orientation, normalised. ANGULAR_VELOCITY mode: the
  /// quaternion as sent (a rate quaternion, not unit; its meaning is the autopilot's), its axes
  /// converted as an orientation's.
  Eigen::Matrix<S, 4, 1> quaternion_wxyz = Eigen::Matrix<S, 4, 1>(S(1), S(0), S(0), S(0));
  std::uint8_t source = 0;  ///< DroneCAN node it came from
  TimeNs timestamp_ns = 0;  ///< receive time of the transfer's last frame
  bool valid = false;       ///< false until the first accepted command
};

/// Why AngularCommands were refused, beyond the frame-level reasons.
struct CommandCounters {
  /// Transfers (and frames from unlisted sources: unknown_node): accepted, or refused by the
  /// decoder (truncated, out_of_range mode, not_finite) or by the norm check (out_of_range).
  protocols::RejectCounters rx;
  std::uint32_t wrong_gimbal = 0;   ///< for another gimbal_id
  std::uint32_t rate_limited = 0;   ///< closer than min_interval_ns to the previous accepted one
};

template <typename S> class CanCommandInput {
 public:
  /// Orientation quaternions whose norm is further than this from 1 are refused (float16
  /// rounding leaves about 1e-3).
  static constexpr S kNormTolerance = S(0.05);

  CanCommandInput(CanBus& bus, const Clock& clock, const can::BusConfig& bus_config, const can::CommandInputConfig& config)
      : bus_(bus), bus_cfg_(bus_config), cfg_(config),
        rx_(&protocols::dronecan::kAngularCommand, 1), start_ns_(clock.now_ns()) {
    error_ = validate();
  }
  CanCommandInput(const CanCommandInput&) = delete;
  CanCommandInput& operator=(const CanCommandInput&) = delete;

  ConfigError config_error() const { return error_; }

  /// Takes a received frame. False when it is not an AngularCommand message frame (or
  /// commands are disabled); true when it is, whether accepted or refused (counted).
  bool handle(const ReceivedFrame& rf) {
    if (error_ != ConfigError::none || !cfg_.enabled) return false;
    const CanFrame& f = rf.frame;
    if (!f.extended || f.id > kMaxExtendedId) return false;
    const protocols::dronecan::FrameId id = protocols::dronecan::parse_frame_id(f.id);
    if (id.service || id.anonymous() || id.data_type_id != protocols::dronecan::kAngularCommand.id) return false;
    if (!listed(id.source)) {
      counters_.rx.count(protocols::Reject::unknown_node);
      return true;
    }
    if (rx_.accept(f, to_us(rf.timestamp_ns)) != protocols::dronecan::RxResult::complete) return true;
    const protocols::dronecan::Transfer& t = rx_.transfer();
    protocols::dronecan::AngularCommand<S> m;
    protocols::Reject r = protocols::dronecan::decode_angular_command(t.payload, t.len, m);
    if (r != protocols::Reject::none) {
      counters_.rx.count(r);
      return true;
    }
    if (m.gimbal_id != cfg_.gimbal_id) {
      count_up(counters_.wrong_gimbal);
      return true;
    }
    const Eigen::Matrix<S, 4, 1> q_bus(m.quaternion_xyzw[3], m.quaternion_xyzw[0], m.quaternion_xyzw[1],
                                       m.quaternion_xyzw[2]);
    Eigen::Matrix<S, 4, 1> q = to_other_axes(q_bus);
    const GimbalMode mode = static_cast<GimbalMode>(m.command_mode);
    if (mode != GimbalMode::angular_velocity) {
      const S norm = std::sqrt(q.squaredNorm());  // finite: float16 inputs, checked by the decoder
      if (!(abs_of(norm - S(1)) <= kNormTolerance)) {
        counters_.rx.count(protocols::Reject::out_of_range);
        return true;
      }
      q /= norm;
    }
    if (latest_.valid && elapsed_ns(latest_.timestamp_ns, rf.timestamp_ns) < cfg_.min_interval_ns) {
      count_up(counters_.rate_limited);
      return true;
    }
    counters_.rx.count(protocols::Reject::none);
    latest_.mode = mode;
    latest_.quaternion_wxyz = q;
    latest_.source = id.source;
    latest_.timestamp_ns = rf.timestamp_ns;
    latest_.valid = true;
    fresh_ = true;
    return true;
  }

  /// The newest accepted command; true when it is new since the previous call.
  bool read(GimbalCommand<S>& out) {
    if (!fresh_) return false;
    fresh_ = false;
    out = latest_;
    return true;
  }
  const GimbalCommand<S>& latest() const { return latest_; }

  // ---- what we publish ------------------------------------------------------------------

  /// What the next camera_gimbal.Status says: our mode and the camera orientation in the
  /// vehicle's body frame (w, x, y, z in the loop's axes, sent in the bus's; a non-finite one is
  /// sent as identity).
  void set_status(GimbalMode mode, const Eigen::Matrix<S, 4, 1>& camera_in_body_wxyz) {
    status_mode_ = mode;
    status_q_ = camera_in_body_wxyz.allFinite() ? camera_in_body_wxyz : Eigen::Matrix<S, 4, 1>(S(1), S(0), S(0), S(0));
  }
  /// What the next NodeStatus says (health: OK 0 .. CRITICAL 3; mode: OPERATIONAL 0,
  /// INITIALIZATION 1, MAINTENANCE 2, SOFTWARE_UPDATE 3, OFFLINE 7).
  void set_node_status(std::uint8_t health, std::uint8_t mode, std::uint16_t vendor_code = 0) {
    node_.health = static_cast<std::uint8_t>(health & 0x3u);
    node_.mode = static_cast<std::uint8_t>(mode & 0x7u);
    node_.vendor_specific_status_code = vendor_code;
  }

  /// Sends NodeStatus (every node_status_interval_ns) and, when commands are enabled, Status
  /// (every status_interval_ns) once each is due; the first ones go on the first call.
  void publish(TimeNs now) {
    if (error_ != ConfigError::none) return;
    if (bus_cfg_.node_status_interval_ns > 0 && due(node_last_ns_, node_sent_, bus_cfg_.node_status_interval_ns, now)) {
      const TimeNs up = elapsed_ns(start_ns_, now);
      node_.uptime_sec = static_cast<std::uint32_t>((up > 0 ? up : 0) / 1'000'000'000);
      std::uint8_t payload[8];
      const std::size_t n = protocols::dronecan::encode_node_status(node_, payload, sizeof payload);
      send_transfer(kNodeStatusPriority, protocols::dronecan::kNodeStatus, node_tid_, payload, n);
      node_last_ns_ = now;
      node_sent_ = true;
    }
    if (cfg_.enabled && cfg_.status_interval_ns > 0 && due(status_last_ns_, status_sent_, cfg_.status_interval_ns, now)) {
      protocols::dronecan::GimbalStatus<S> m;
      m.gimbal_id = cfg_.gimbal_id;
      m.command_mode = static_cast<std::uint8_t>(status_mode_);
      const Eigen::Matrix<S, 4, 1> q = to_other_axes(status_q_);
      m.camera_orientation_in_body_frame_xyzw = {q(1), q(2), q(3), q(0)};
      std::uint8_t payload[32];
      const std::size_t n = protocols::dronecan::encode_gimbal_status(m, !bus_.fd_enabled(), payload, sizeof payload);
      send_transfer(kStatusPriority, protocols::dronecan::kGimbalStatus, status_tid_, payload, n);
      status_last_ns_ = now;
      status_sent_ = true;
    }
  }

  const CommandCounters& counters() const { return counters_; }
  const protocols::RejectCounters& receiver_counters() const { return rx_.counters(); }
  const TxCounters& tx_counters() const { return tx_; }
  void expire(TimeNs now) { rx_.expire(to_us(now)); }

  /// DroneCAN priorities of what we send (libcanard's MEDIUM 16 and LOW 24).
  static constexpr std::uint8_t kStatusPriority = 16;
  static constexpr std::uint8_t kNodeStatusPriority = 24;

 private:
  /// A rotation between the loop's axes (flu) and frd's: both frames of it turned by half a turn
  /// about x, F R F with F = diag(1, -1, -1), the quaternion (w, x, -y, -z). Its own inverse;
  /// world z up becomes down and y left right, so frd's north is the loop's world x.
  Eigen::Matrix<S, 4, 1> to_other_axes(const Eigen::Matrix<S, 4, 1>& q) const {
    if (cfg_.frame == can::CommandFrame::flu) return q;
    return Eigen::Matrix<S, 4, 1>(q(0), q(1), -q(2), -q(3));
  }

  static bool due(TimeNs last, bool sent, TimeNs interval, TimeNs now) { return !sent || elapsed_ns(last, now) >= interval; }

  bool listed(std::uint8_t source) const {
    for (std::size_t i = 0; i < cfg_.source_count && i < cfg_.sources.size(); ++i)
      if (cfg_.sources[i] == source) return true;
    return false;
  }

  void send_transfer(std::uint8_t priority, const protocols::dronecan::DataType& type, std::uint8_t& tid,
                     const std::uint8_t* payload, std::size_t n) {
    if (n == 0) return;
    std::array<CanFrame, 4> frames;
    const std::size_t k = protocols::dronecan::encode_transfer(priority, type, bus_cfg_.node_id, tid, payload, n,
                                                              bus_.fd_enabled(), frames.data(), frames.size());
    tid = static_cast<std::uint8_t>((tid + 1u) & 0x1Fu);
    for (std::size_t i = 0; i < k; ++i)
      if (tx_.send(bus_, frames[i]) != BusStatus::ok) return;  // the rest of a broken transfer is useless
  }

  ConfigError validate() const {
    if (bus_cfg_.node_id < 1 || bus_cfg_.node_id > 127) return ConfigError::bad_node_id;
    if (bus_cfg_.node_status_interval_ns < 0 || cfg_.status_interval_ns < 0 || cfg_.min_interval_ns < 0)
      return ConfigError::bad_interval;
    if (cfg_.source_count > cfg_.sources.size()) return ConfigError::bad_sources;
    for (std::size_t i = 0; i < cfg_.source_count; ++i)
      if (cfg_.sources[i] < 1 || cfg_.sources[i] > 127) return ConfigError::bad_sources;
    return ConfigError::none;
  }

  CanBus& bus_;
  can::BusConfig bus_cfg_;
  can::CommandInputConfig cfg_;
  /// One (AngularCommand, source) session per listed source.
  protocols::dronecan::Receiver<8, 16> rx_;
  ConfigError error_ = ConfigError::none;
  GimbalCommand<S> latest_{};
  bool fresh_ = false;
  CommandCounters counters_{};
  TxCounters tx_{};
  TimeNs start_ns_ = 0;
  // publishing
  protocols::dronecan::NodeStatus node_{};
  GimbalMode status_mode_ = GimbalMode::orientation_body_frame;
  Eigen::Matrix<S, 4, 1> status_q_ = Eigen::Matrix<S, 4, 1>(S(1), S(0), S(0), S(0));
  std::uint8_t node_tid_ = 0;
  std::uint8_t status_tid_ = 0;
  TimeNs node_last_ns_ = 0;
  TimeNs status_last_ns_ = 0;
  bool node_sent_ = false;
  bool status_sent_ = false;
};

}  // namespace gimbal::hal::drives
