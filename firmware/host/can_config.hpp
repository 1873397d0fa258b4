// gimbal.toml: the CAN-wired gimbal's configuration file (docs/configuration.md). Loads it
// into the plain-data hal::can::SystemConfig, validates it (ranges, ID collisions between every
// user of the bus, timeouts against the feedback rates) collecting every error with its key
// path, and estimates the bus load with worst-case bit stuffing.
#pragma once

#include "hal/can_config.hpp"  // the plain-data contract
#include "host/controller_config.hpp"

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <cmath>
#include <string>
#include <vector>

namespace gimbal::host {

/// The configuration cannot be used: what() holds every error, one "FILE:LINE: key: reason" a line.
class CanConfigError : public std::runtime_error {
 public:
  explicit CanConfigError(std::vector<std::string> errors);
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  std::vector<std::string> errors_;
};

/// Another user of the bus ([[other_device]]): its IDs are reserved, its frames count in the load.
struct OtherDevice {
  std::string name;
  std::string type;  ///< c610, c620 (DJI ESCs), raw (arbitration IDs), dronecan (node IDs)
  std::vector<std::uint32_t> ids;  ///< ESC IDs 1..8, raw arbitration IDs, or DroneCAN node IDs
  bool extended = false;           ///< raw: 29-bit IDs
  bool fd = false;                 ///< raw, dronecan: CAN FD frames
  int dlc = 8;                     ///< raw, dronecan: data bytes per frame
  double rate_hz = 0;              ///< frames per second per ID (c6x0: feedback, 1 kHz)
  double command_rate_hz = 0;      ///< c6x0: group command frames per second (0x200 / 0x1FF)
};

/// gimbal.toml's [runtime] table: how gimbal-fw runs the loop (docs/runtime.md).
struct RuntimeSettings {
  std::string trigger = "timer";  ///< "timer": every period; "imu": on each complete RawIMU, the period as fallback
  int realtime_priority = 80;     ///< SCHED_FIFO priority 1..99, 0: normal scheduling
  bool lock_memory = true;        ///< mlockall
  bool bus_auto_recover = true;   ///< bus-off: ask the controller to restart (CanBus::recover())
  double bus_recover_interval_ms = 100;  ///< ... at most this often
};

/// Everything gimbal.toml says: the plain-data system (N joints, double) and what only the host
/// needs (names, the model, the other bus users).
struct CanConfig {
  std::string file;
  std::string name;
  std::string model;  ///< URDF path (resolved against the file's directory), empty: none given
  hal::can::BusConfig bus;
  bool fd_devices_ok = false;  ///< bus.fd_devices_ok: every node on the bus takes CAN FD frames
  double control_rate_hz = 1000;
  std::vector<std::string> joint_names;
  std::vector<hal::can::JointDriveConfig<double>> joints;  ///< from the base
  std::vector<std::string> joint_motors;  ///< MIT: the motor preset or "custom"; others: ""
  hal::can::ImuConfig<double> imu;
  hal::can::CommandInputConfig commands;
  double command_rate_hz = 100;  ///< commands.max_rate_hz (min_interval_ns = 1e9 / this)
  /// bus.status_rate_hz: camera_gimbal.Status while commands are enabled, 0: not sent
  /// (to_system_config turns it into commands.status_interval_ns).
  double status_rate_hz = 50;
  /// bus.node_status_rate_hz: uavcan.protocol.NodeStatus, 1..500 Hz (every 2..1000 ms)
  /// (to_system_config turns it into bus.node_status_interval_ns).
  double node_status_rate_hz = 1;
  std::vector<OtherDevice> other_devices;
  /// [controller]: the same keys as a scenario's (docs/scenarios.md); torque_limit defaults to
  /// each joint's max_torque.
  ControllerSettings controller;
  std::string start_mode = "lock";  ///< controller.start_mode: lock, follow or fpv after start-up
  bool recenter_on_start = true;    ///< controller.recenter_on_start
  RuntimeSettings runtime;
  std::vector<std::string> warnings;  ///< "FILE:LINE: key: reason" (bus load, timeouts, ...)
};

// ---- bus load --------------------------------------------------------------------------------

/// Worst-case length of one frame in seconds at the given bit rates (data_bitrate: FD data
/// phase; ignored for classic frames), counting the 3-bit interframe space.
double frame_time_s(bool extended, bool fd, std::size_t len, std::uint32_t bitrate, std::uint32_t data_bitrate);
/// Worst-case bits of a classic frame with n data bytes (Davis et al. 2007): 55 + 10 n
/// standard, 80 + 10 n extended.
int classic_frame_bits(bool extended, std::size_t n);

/// One periodic message of one device (a DroneCAN transfer may take several frames).
struct LoadItem {
  std::string device;   ///< e.g. "joint[0] pitch", "imu (node 10)", "gimbal (node 20)"
  std::string message;  ///< e.g. "MIT command 0x001", "RawIMU"
  bool extended = false;
  bool fd = false;
  std::size_t frames = 1;  ///< frames per message
  std::size_t bytes = 0;   ///< data bytes of all its frames (tail bytes, CRC and FD padding included)
  double rate_hz = 0;      ///< messages per second
  double bits = 0;         ///< worst-case length of one message, in nominal bit times (FD data phase scaled)
  double fraction = 0;     ///< of the bus time: rate_hz * bits / bitrate
};

enum class LoadVerdict { ok, warning, overload };
constexpr double kLoadWarning = 0.70;   ///< above: warning
constexpr double kLoadLimit = 1.00;     ///< above: error

struct BusLoad {
  std::vector<LoadItem> items;
  double frames_per_s = 0;
  double fraction = 0;  ///< sum of the items
  LoadVerdict verdict = LoadVerdict::ok;
  /// Sum over the items of one device.
  double device_fraction(const std::string& device) const;
};

/// The bus load of c: every periodic frame at its rate, worst-case stuffed.
BusLoad bus_load(const CanConfig& c);

// ---- loading ---------------------------------------------------------------------------------

/// What check_can_config found. config holds what could be read (defaults where a value was
/// bad) once the text parsed as TOML; load is its bus load (also when there are errors).
struct CanCheck {
  bool parsed = false;  ///< the file was read and is TOML
  CanConfig config;
  BusLoad load;
  std::vector<std::string> errors;  ///< "FILE:LINE: key: reason", in file order where possible
};
/// Reads and validates text (named file in messages). Never throws.
/// Why name is not a Linux network interface name (1 to 15 characters, none of them '/', ':' or
/// white space, not "." or ".."), or "" when it is one.
std::string interface_name_problem(const std::string& name);

CanCheck check_can_config(const std::string& text, const std::string& file);
/// The same from a file; a missing or unreadable file is an error "PATH: cannot open ...".
CanCheck check_can_config_file(const std::string& path);

/// Reads and validates text (named file in messages). Throws CanConfigError with every error.
CanConfig parse_can_config(const std::string& text, const std::string& file);
/// The same from a file (a missing or unreadable file is a CanConfigError too).
CanConfig load_can_config(const std::string& path);

/// The plain-data system for the runtime: S = double or float; N must equal the number of
/// [[joint]] tables (CanConfigError otherwise).
template <typename S, int N> hal::can::SystemConfig<S, N> to_system_config(const CanConfig& c) {
  if (c.joints.size() != std::size_t(N))
    throw CanConfigError({c.file + ": the file has " + std::to_string(c.joints.size()) + " [[joint]] tables, the model " +
                          std::to_string(N) + " joints"});
  hal::can::SystemConfig<S, N> s;
  s.bus = c.bus;
  s.control_rate_hz = c.control_rate_hz;
  for (std::size_t i = 0; i < std::size_t(N); ++i) s.joints[i] = c.joints[i].template cast<S>();
  s.imu = c.imu.template cast<S>();
  s.commands = c.commands;
  s.commands.status_interval_ns = c.status_rate_hz > 0 ? std::int64_t(std::llround(1e9 / c.status_rate_hz)) : 0;
  s.bus.node_status_interval_ns = std::int64_t(std::llround(1e9 / c.node_status_rate_hz));
  return s;
}

/// load_can_config + to_system_config.
template <typename S, int N> hal::can::SystemConfig<S, N> load_system_config(const std::string& path) {
  return to_system_config<S, N>(load_can_config(path));
}

}  // namespace gimbal::host
