// gimbal.toml reader, validator and bus-load estimate (can_config.hpp, docs/configuration.md).
#include "host/can_config.hpp"

#include "host/toml_reader.hpp"
#include "host/urdf_model.hpp"
#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"
#include "protocols/gm6020.hpp"
#include "protocols/odrive.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <sstream>

namespace gimbal::host {
namespace {

using hal::can::DriverType;
using toml_read::Diagnostics;
using toml_read::Reader;
namespace mit = protocols::mit;
namespace dc = protocols::dronecan;

constexpr double kPi = 3.14159265358979323846;

std::string join(const std::vector<std::string>& lines) {
  std::string s;
  for (const std::string& l : lines) s += (s.empty() ? "" : "\n") + l;
  return s;
}

std::string hex(std::uint32_t id, bool extended) {
  char b[16];
  std::snprintf(b, sizeof b, extended ? "0x%08X" : "0x%03X", id);
  return b;
}

std::string fmt(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

std::string where(const std::string& file, int line, const std::string& key, const std::string& why) {
  return file + ":" + std::to_string(line) + ": " + key + ": " + why;
}

// ---- ID bookkeeping --------------------------------------------------------------------------

/// One range of arbitration IDs a device uses.
struct Claim {
  std::uint32_t lo = 0, hi = 0;
  bool extended = false;
  std::string key;    ///< the key that set it, e.g. joint[1].id
  std::string what;   ///< e.g. "MIT command ID of joint[1] \"pitch\""
  std::string share;  ///< claims with the same non-empty share may overlap (a group frame, MIT reply IDs)
  int line = 0;
};

/// A DroneCAN node ID in use.
struct NodeClaim {
  int node = 0;
  std::string key, what;
  int line = 0;
};

const char* variant_name(mit::Variant v) {
  switch (v) {
    case mit::Variant::ben_katz: return "ben_katz";
    case mit::Variant::cubemars: return "cubemars";
    case mit::Variant::damiao: return "damiao";
  }
  return "?";
}

/// Data bytes of an MIT reply (the longest form of the variant).
std::size_t mit_reply_len(mit::Variant v) { return v == mit::Variant::ben_katz ? 7 : 8; }

bool standard_bitrate(std::int64_t b) {
  static constexpr std::int64_t kRates[] = {10'000, 20'000, 50'000, 83'333, 100'000, 125'000, 250'000, 500'000, 800'000, 1'000'000};
  return std::find(std::begin(kRates), std::end(kRates), b) != std::end(kRates);
}
bool standard_data_bitrate(std::int64_t b) {
  static constexpr std::int64_t kRates[] = {500'000, 1'000'000, 2'000'000, 4'000'000, 5'000'000, 8'000'000};
  return std::find(std::begin(kRates), std::end(kRates), b) != std::end(kRates);
}

// ---- the reader --------------------------------------------------------------------------------

class Loader {
 public:
  Loader(const std::string& file, Diagnostics& d) : file_(file), diag_(d) {}

  void read(const toml::table& root);
  CanConfig& config() { return c_; }

 private:
  void err(int line, const std::string& key, const std::string& why) { diag_.errors.push_back(where(file_, line, key, why)); }
  void warn(int line, const std::string& key, const std::string& why) { c_.warnings.push_back(where(file_, line, key, why)); }

  void read_bus(Reader& r);
  void read_joint(Reader& j, std::size_t index);
  void read_imu(Reader& r);
  void read_commands(Reader& r);
  void read_other(Reader& r, std::size_t index);
  void read_model(Reader& r);
  void read_controller(Reader& r);
  void read_runtime(Reader& r);
  int read_direction(Reader& j);
  void check_timeout(int line, const std::string& key, std::int64_t timeout_ns, double feedback_hz, const std::string& feedback);
  void check_ids();
  void check_nodes();

  const std::string& file_;
  Diagnostics& diag_;
  CanConfig c_;
  bool bitrate_ok_ = true;
  std::vector<Claim> claims_;
  std::vector<NodeClaim> nodes_;
  struct MitReply {
    std::size_t joint;
    int line;
  };
  std::vector<MitReply> mit_replies_;
};

void Loader::read(const toml::table& root) {
  Reader r(root, "", file_, &diag_);
  c_.file = file_;
  c_.name = r.string("name", std::filesystem::path(file_).stem().string());
  c_.control_rate_hz = r.number("control_rate_hz", c_.control_rate_hz, 50, 100'000);
  if (auto b = r.table("bus")) {
    read_bus(*b);
  } else if (!r.has("bus")) {
    err(r.line(), "bus", "is required: the [bus] table (interface, bitrate)");
  }
  std::vector<Reader> joints = r.tables("joint");
  if (joints.empty() && !r.has("joint")) err(r.line(), "joint", "is required: one [[joint]] table per joint, from the base");
  if (joints.size() > 7) err(joints[7].line(), "joint", "at most 7 joints (got " + std::to_string(joints.size()) + ")");
  for (std::size_t i = 0; i < joints.size(); ++i) read_joint(joints[i], i);
  if (auto t = r.table("imu")) {
    read_imu(*t);
  } else {
    c_.imu.enabled = false;  // no DroneCAN IMU on this bus
  }
  if (auto t = r.table("commands")) read_commands(*t);
  std::vector<Reader> others = r.tables("other_device");
  for (std::size_t i = 0; i < others.size(); ++i) read_other(others[i], i);
  read_model(r);
  read_controller(r);
  if (auto t = r.table("runtime")) read_runtime(*t);
  r.finish("top-level keys: name, model, control_rate_hz, [bus], [[joint]], [imu], [commands], [[other_device]], "
           "[controller], [runtime]");

  // This controller's own DroneCAN traffic.
  nodes_.insert(nodes_.begin(), NodeClaim{c_.bus.node_id, "bus.node_id", "this controller", 0});
  check_ids();
  check_nodes();

  // Joint names are unique (they name the joints in logs and messages).
  for (std::size_t i = 0; i < c_.joint_names.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (!c_.joint_names[i].empty() && c_.joint_names[i] == c_.joint_names[k])
        err(joints[i].line_of("name"), "joint[" + std::to_string(i) + "].name",
            "\"" + c_.joint_names[i] + "\" is also the name of joint[" + std::to_string(k) + "]");

  if (c_.bus.fd && !c_.fd_devices_ok) {
    for (std::size_t i = 0; i < c_.joints.size(); ++i)
      warn(joints[i].line_of("driver"), "joint[" + std::to_string(i) + "].driver",
           std::string(driver_type_name(c_.joints[i].type)) +
               " drives are classic CAN devices: a CAN FD frame on their bus makes them signal errors unless "
               "they are FD-capable or FD-tolerant (say so with bus.fd_devices_ok = true)");
  }
}

void Loader::read_bus(Reader& b) {
  hal::can::BusConfig& bus = c_.bus;
  const std::string iface = b.string("interface", "can0");
  if (const std::string why = interface_name_problem(iface); !why.empty()) {
    b.error(b.node("interface"), "interface", why);
  } else {
    bus.interface.fill('\0');
    std::copy(iface.begin(), iface.end(), bus.interface.begin());
  }
  if (!b.has("bitrate")) err(b.line(), "bus.bitrate", "is required: the nominal bit rate [bit/s], e.g. 1000000");
  const std::size_t before = diag_.errors.size();
  const std::int64_t bitrate = b.integer("bitrate", 1'000'000, 1, 10'000'000);
  if (diag_.errors.size() == before && !standard_bitrate(bitrate)) {
    b.error(b.node("bitrate"), "bitrate",
            "must be a standard CAN bit rate: 10000, 20000, 50000, 83333, 100000, 125000, 250000, 500000, 800000 or "
            "1000000 (got " + std::to_string(bitrate) + ")");
    bitrate_ok_ = false;
  }
  bitrate_ok_ = bitrate_ok_ && diag_.errors.size() == before;
  bus.bitrate = std::uint32_t(bitrate_ok_ ? bitrate : 1'000'000);
  bus.fd = b.boolean("fd", false);
  c_.fd_devices_ok = b.boolean("fd_devices_ok", false);
  if (c_.fd_devices_ok && !bus.fd) b.error(b.node("fd_devices_ok"), "fd_devices_ok", "only means something with fd = true");
  if (b.has("data_bitrate") && !bus.fd) {
    b.error(b.node("data_bitrate"), "data_bitrate", "needs fd = true (a classic bus has one bit rate)");
    b.take("data_bitrate");
  } else if (bus.fd) {
    if (!b.has("data_bitrate")) {
      b.error(nullptr, "data_bitrate", "is required with fd = true: the data-phase bit rate [bit/s], at least bitrate");
      bus.data_bitrate = bus.bitrate;
    } else {
      const std::size_t e0 = diag_.errors.size();
      const std::int64_t d = b.integer("data_bitrate", bus.bitrate, 1, 20'000'000);
      if (diag_.errors.size() == e0) {
        if (d < std::int64_t(bus.bitrate))
          b.error(b.node("data_bitrate"), "data_bitrate",
                  "must be at least bitrate (" + std::to_string(bus.bitrate) + "), got " + std::to_string(d));
        else if (!standard_data_bitrate(d))
          b.error(b.node("data_bitrate"), "data_bitrate",
                  "must be a usual CAN FD data bit rate: 500000, 1000000, 2000000, 4000000, 5000000 or 8000000 (got " +
                      std::to_string(d) + ")");
      }
      bus.data_bitrate = std::uint32_t(std::max<std::int64_t>(d, bus.bitrate));
    }
  }
  bus.node_id = std::uint8_t(b.integer("node_id", bus.node_id, 1, 127));
  c_.status_rate_hz = b.number("status_rate_hz", c_.status_rate_hz, 0, 1000);
  c_.node_status_rate_hz = b.number("node_status_rate_hz", c_.node_status_rate_hz, 1, 500);
  b.finish("keys of [bus]: interface, bitrate, fd, data_bitrate, fd_devices_ok, node_id, status_rate_hz, node_status_rate_hz");
}

int Loader::read_direction(Reader& j) {
  const toml::node* n = j.take("direction");
  if (n == nullptr) {
    j.error(nullptr, "direction", "is required: +1 or -1 (sign of the joint angle against the motor's)");
    return 1;
  }
  const auto v = n->value<double>();
  if (!(n->is_integer() || n->is_floating_point()) || !v || (*v != 1.0 && *v != -1.0)) {
    j.error(n, "direction", "must be +1 or -1");
    return 1;
  }
  return *v > 0 ? 1 : -1;
}

void Loader::check_timeout(int line, const std::string& key, std::int64_t timeout_ns, double feedback_hz,
                           const std::string& feedback) {
  if (!(feedback_hz > 0)) return;
  const double period_ms = 1e3 / feedback_hz;
  const double timeout_ms = double(timeout_ns) * 1e-6;
  if (timeout_ms < period_ms)
    err(line, key,
        fmt(timeout_ms) + " ms is shorter than the period of its " + feedback + " (" + fmt(period_ms) +
            " ms): it would time out between two frames");
  else if (timeout_ms < 2 * period_ms)
    warn(line, key,
         fmt(timeout_ms) + " ms is less than two periods of its " + feedback + " (" + fmt(period_ms) +
             " ms): one lost frame trips it");
}

void Loader::read_joint(Reader& j, std::size_t index) {
  const std::string p = j.prefix();  // joint[i]
  hal::can::JointDriveConfig<double> d;
  std::string motor;
  const std::string name = j.string("name", "");
  if (name.empty()) j.error(j.node("name"), "name", "is required: a non-empty name (e.g. \"yaw\")");
  const std::string label = p + " \"" + name + "\"";
  std::string driver;
  if (!j.has("driver")) j.error(nullptr, "driver", "is required: mit, gm6020 or odrive");
  else driver = j.choice("driver", "", {"mit", "gm6020", "odrive"});
  d.direction = read_direction(j);
  d.zero_offset = j.number("zero_offset_deg", 0, -360, 360) * kPi / 180;
  d.gear_ratio = j.number("gear_ratio", 1, 0, 1000, true);
  if (!j.has("max_torque")) j.error(nullptr, "max_torque", "is required: the joint torque command limit [N m]");
  d.max_torque = j.number("max_torque", 1, 0, 1000, true);
  d.timeout_ns = std::int64_t(std::llround(j.number("timeout_ms", 20, 0, 10'000, true) * 1e6));
  const int line = j.line();
  auto need = [&](const char* key, const std::string& why) {
    if (!j.has(key)) j.error(nullptr, key, "is required for driver " + driver + ": " + why);
  };
  double motor_torque_limit = 0;  // the drive's torque range at the motor [N m], 0: unknown
  std::string limit_why;
  double feedback_hz = 0;
  std::string feedback;

  if (driver == "mit") {
    d.type = DriverType::mit;
    need("id", "the motor's CAN ID (commands go to it)");
    std::size_t e0 = diag_.errors.size();
    d.mit_id = std::uint16_t(j.integer("id", 1, 0, 0x7FF));
    const bool id_ok = diag_.errors.size() == e0;
    e0 = diag_.errors.size();
    d.mit_master_id = std::uint16_t(j.integer("master_id", 0, 0, 0x7FF));
    const bool master_ok = diag_.errors.size() == e0;
    const bool custom = j.has("p_max") || j.has("v_max") || j.has("t_max") || j.has("kp_max") || j.has("kd_max");
    if (j.has("motor") && custom) {
      j.error(j.node("motor"), "motor", "give either motor or the explicit ranges (p_max, v_max, t_max, kp_max, kd_max), not both");
    }
    std::string family;
    if (j.has("motor") || !custom) {
      if (!j.has("motor"))
        j.error(nullptr, "motor", "is required for driver mit: dm4310_24v, dm4310_48v, ak80_6_v2, ak60_6, or explicit p_max, v_max, t_max");
      motor = j.choice("motor", "dm4310_24v", {"dm4310_24v", "dm4310_48v", "ak80_6_v2", "ak60_6"});
      if (motor == "dm4310_24v") d.mit_limits = mit::dm4310_24v<double>();
      if (motor == "dm4310_48v") d.mit_limits = mit::dm4310_48v<double>();
      if (motor == "ak80_6_v2") d.mit_limits = mit::ak80_6_v2<double>();
      if (motor == "ak60_6") d.mit_limits = mit::ak60_6<double>();
      family = motor.rfind("dm", 0) == 0 ? "damiao" : "cubemars";
    } else {
      motor = "custom";
      need("p_max", "the position range [rad] of the motor's mapping");
      need("v_max", "the velocity range [rad/s]");
      need("t_max", "the torque range [N m]");
      d.mit_limits.p_max = j.number("p_max", d.mit_limits.p_max, 0, 1e4, true);
      d.mit_limits.v_max = j.number("v_max", d.mit_limits.v_max, 0, 1e4, true);
      d.mit_limits.t_max = j.number("t_max", d.mit_limits.t_max, 0, 1e4, true);
      d.mit_limits.kp_max = j.number("kp_max", 500, 0, 1e5, true);
      d.mit_limits.kd_max = j.number("kd_max", 5, 0, 1e4, true);
    }
    if (family.empty()) need("variant", "ben_katz, cubemars or damiao (the reply format)");
    const std::string variant = j.choice("variant", family.empty() ? "damiao" : family, {"ben_katz", "cubemars", "damiao"});
    d.mit_variant = variant == "ben_katz" ? mit::Variant::ben_katz : variant == "cubemars" ? mit::Variant::cubemars : mit::Variant::damiao;
    if (!family.empty() && variant != family)
      warn(j.line_of("variant"), p + ".variant", "\"" + variant + "\" replies, but motor " + motor + " is a " + family + " motor");
    motor_torque_limit = d.mit_limits.t_max;
    limit_why = "the torque range t_max of the MIT mapping";
    feedback_hz = c_.control_rate_hz;
    feedback = "replies (one per command, at control_rate_hz)";
    // (a bad ID was reported already: no claims, so no collisions made of defaults)
    if (id_ok) claims_.push_back({d.mit_id, d.mit_id, false, p + ".id", "MIT command ID of " + label, "", j.line_of("id")});
    if (master_ok) {
      claims_.push_back({d.mit_master_id, d.mit_master_id, false, p + (j.has("master_id") ? ".master_id" : ".master_id (default 0)"),
                         "MIT reply ID of " + label, "mit-reply", j.line_of("master_id")});
      if (id_ok) mit_replies_.push_back({index, j.line_of("master_id")});
    }
  } else if (driver == "gm6020") {
    d.type = DriverType::gm6020;
    need("id", "the motor ID 1..7 (feedback on 0x204 + id)");
    const std::size_t e0 = diag_.errors.size();
    d.gm6020_id = std::uint8_t(j.integer("id", 1, 1, protocols::gm6020::kMaxMotors));
    const bool id_ok = diag_.errors.size() == e0;
    const std::string mode = j.choice("mode", "voltage", {"voltage", "current"});
    d.gm6020_mode = mode == "current" ? hal::can::Gm6020Mode::current : hal::can::Gm6020Mode::voltage;
    d.gm6020_volts_per_count = j.number("volts_per_count", d.gm6020_volts_per_count, 0, 1, true);
    d.gm6020_amps_per_count = j.number("amps_per_count", d.gm6020_amps_per_count, 0, 1, true);
    d.resistance = j.number("resistance", d.resistance, 0, 100, true);
    d.back_emf = j.number("back_emf", d.back_emf, 0, 100, true);
    d.torque_constant = j.number("torque_constant", d.torque_constant, 0, 100, true);
    if (d.gm6020_mode == hal::can::Gm6020Mode::current) {
      motor_torque_limit = protocols::gm6020::kCurrentLimit * d.gm6020_amps_per_count * d.torque_constant;
      limit_why = "the current command range (16384 counts * amps_per_count * torque_constant)";
    } else {
      motor_torque_limit = protocols::gm6020::kVoltageLimit * d.gm6020_volts_per_count / d.resistance * d.torque_constant;
      limit_why = "the stall torque of the voltage range (30000 counts * volts_per_count / resistance * torque_constant)";
    }
    feedback_hz = 1000;
    feedback = "feedback (fixed 1 kHz)";
    const std::uint32_t fb = protocols::gm6020::kFeedbackBase + d.gm6020_id;
    if (id_ok) claims_.push_back({fb, fb, false, p + ".id", "GM6020 feedback ID of " + label, "", j.line_of("id")});
    const std::uint16_t group = protocols::gm6020::group_id(
        d.gm6020_mode == hal::can::Gm6020Mode::current ? protocols::gm6020::Mode::current : protocols::gm6020::Mode::voltage,
        d.gm6020_id);
    if (id_ok)
      claims_.push_back({group, group, false, p + ".id", "GM6020 " + mode + " group command ID (" + label + ")",
                       "gm6020-group", j.line_of("id")});
  } else if (driver == "odrive") {
    d.type = DriverType::odrive;
    need("node", "the ODrive's CANSimple node ID 0..63");
    const std::size_t e0 = diag_.errors.size();
    d.odrive_node = std::uint8_t(j.integer("node", 0, 0, protocols::odrive::kMaxNode));
    const bool node_ok = diag_.errors.size() == e0;
    need("torque_constant", "the motor's torque constant [N m/A] (8.27 / KV)");
    d.torque_constant = j.number("torque_constant", d.torque_constant, 0, 100, true);
    d.odrive_encoder_rate_hz = j.number("encoder_rate_hz", c_.control_rate_hz, 0, 10'000, true);
    d.odrive_heartbeat_rate_hz = j.number("heartbeat_rate_hz", d.odrive_heartbeat_rate_hz, 0, 1000, true);
    feedback_hz = d.odrive_encoder_rate_hz;
    feedback = "encoder estimates (encoder_rate_hz)";
    if (d.odrive_encoder_rate_hz < c_.control_rate_hz)
      warn(j.line_of("encoder_rate_hz"), p + ".encoder_rate_hz",
           fmt(d.odrive_encoder_rate_hz) + " Hz is below control_rate_hz (" + fmt(c_.control_rate_hz) +
               "): the loop reuses old joint states");
    const std::uint32_t lo = std::uint32_t(d.odrive_node) << 5;
    if (node_ok)
      claims_.push_back({lo, lo | 0x1F, false, p + ".node",
                       "ODrive node " + std::to_string(d.odrive_node) + " (IDs " + hex(lo, false) + ".." + hex(lo | 0x1F, false) +
                           ") of " + label,
                       "", j.line_of("node")});
  }
  std::string hint = "keys of [[joint]]: name, driver, direction, zero_offset_deg, gear_ratio, max_torque, timeout_ms";
  if (driver == "mit") hint += ", torque_constant; mit: id, master_id, motor, variant, p_max, v_max, t_max, kp_max, kd_max";
  if (driver == "gm6020") hint += ", torque_constant; gm6020: id, mode, volts_per_count, amps_per_count, resistance, back_emf";
  if (driver == "odrive") hint += ", torque_constant; odrive: node, encoder_rate_hz, heartbeat_rate_hz";
  if (driver == "mit") d.torque_constant = j.number("torque_constant", d.torque_constant, 0, 100, true);
  j.finish(hint);

  if (motor_torque_limit > 0 && d.max_torque / d.gear_ratio > motor_torque_limit * (1 + 1e-12))
    err(j.line_of("max_torque"), p + ".max_torque",
        fmt(d.max_torque) + " N m at the joint is " + fmt(d.max_torque / d.gear_ratio) + " N m at the motor (gear_ratio " +
            fmt(d.gear_ratio) + "), above " + limit_why + ": " + fmt(motor_torque_limit) + " N m");
  check_timeout(j.has("timeout_ms") ? j.line_of("timeout_ms") : line, p + ".timeout_ms", d.timeout_ns, feedback_hz, feedback);
  c_.joint_names.push_back(name);
  c_.joint_motors.push_back(motor);
  c_.joints.push_back(d);
}

void Loader::read_imu(Reader& t) {
  hal::can::ImuConfig<double>& imu = c_.imu;
  imu.enabled = true;
  if (!t.has("node_id")) t.error(nullptr, "node_id", "is required: the IMU node's DroneCAN node ID, 1..127");
  const std::size_t e0 = diag_.errors.size();
  imu.node_id = std::uint8_t(t.integer("node_id", imu.node_id, 1, 127));
  if (diag_.errors.size() == e0 && t.has("node_id")) nodes_.push_back({imu.node_id, "imu.node_id", "the IMU", t.line_of("node_id")});
  imu.rate_hz = t.number("rate_hz", imu.rate_hz, 0, 10'000, true);
  if (imu.rate_hz > 0 && imu.rate_hz < c_.control_rate_hz)
    warn(t.has("rate_hz") ? t.line_of("rate_hz") : t.line(), "imu.rate_hz",
         fmt(imu.rate_hz) + " Hz is below control_rate_hz (" + fmt(c_.control_rate_hz) +
             "): the loop reuses old gyro samples and rotor vibration above rate_hz / 2 aliases into the "
             "attitude (docs/performance.md); publish RawIMU at the loop rate, or run the loop at the IMU's");
  imu.covariance_len = std::uint8_t(t.integer("covariance_len", 0, 0, 36));
  imu.fd = t.boolean("fd", c_.bus.fd);
  if (imu.fd && !c_.bus.fd) t.error(t.node("fd"), "fd", "needs bus.fd = true");
  imu.timeout_ns = std::int64_t(std::llround(t.number("timeout_ms", 20, 0, 10'000, true) * 1e6));
  check_timeout(t.has("timeout_ms") ? t.line_of("timeout_ms") : t.line(), "imu.timeout_ms", imu.timeout_ns, imu.rate_hz,
                "RawIMU (rate_hz)");

  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  const bool has_matrix = t.has("rotation"), has_rpy = t.has("mount_rpy_deg");
  if (has_matrix && has_rpy) {
    t.error(t.node("mount_rpy_deg"), "mount_rpy_deg", "give either rotation or mount_rpy_deg, not both");
    (void)t.take("mount_rpy_deg");  // known, only one too many: not also an unknown key
  }
  if (has_matrix) {
    const toml::node* n = t.take("rotation");
    const toml::array* rows = n != nullptr ? n->as_array() : nullptr;
    bool ok = rows != nullptr && rows->size() == 3;
    for (std::size_t i = 0; ok && i < 3; ++i) {
      const toml::node* rn = rows->get(i);
      const toml::array* row = rn != nullptr ? rn->as_array() : nullptr;
      ok = row != nullptr && row->size() == 3;
      for (std::size_t k = 0; ok && k < 3; ++k) {
        const toml::node* e = row->get(k);
        ok = e != nullptr && (e->is_integer() || e->is_floating_point());
        if (ok) R(Eigen::Index(i), Eigen::Index(k)) = *e->value<double>();
        ok = ok && std::isfinite(R(Eigen::Index(i), Eigen::Index(k)));
      }
    }
    if (!ok) {
      t.error(n, "rotation", "must be 3 rows of 3 finite numbers: [[r11, r12, r13], [r21, r22, r23], [r31, r32, r33]]");
      R.setIdentity();
    } else {
      const double orth = (R * R.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
      if (orth > 1e-4) {
        t.error(n, "rotation", "is not a rotation: R R^T differs from the identity by " + fmt(orth) + " (tolerance 1e-4)");
        R.setIdentity();
      } else if (R.determinant() < 0) {
        t.error(n, "rotation", "has determinant -1: a reflection, not a rotation (an axis is flipped: check the handedness)");
        R.setIdentity();
      } else {
        for (int it = 0; it < 3; ++it) R = 0.5 * (R + R.inverse().transpose());  // nearest rotation (polar factor)
      }
    }
  } else if (has_rpy) {
    const auto a = t.numbers<3>("mount_rpy_deg", {0, 0, 0}, -360, 360);
    const double k = kPi / 180;
    R = (Eigen::AngleAxisd(a[2] * k, Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(a[1] * k, Eigen::Vector3d::UnitY()) *
         Eigen::AngleAxisd(a[0] * k, Eigen::Vector3d::UnitX()))
            .toRotationMatrix();
  }
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k) imu.rotation[std::size_t(3 * i + k)] = std::abs(R(i, k)) < 1e-15 ? 0.0 : R(i, k);
  t.finish("keys of [imu]: node_id, rate_hz, covariance_len, fd, timeout_ms, rotation or mount_rpy_deg");
}

void Loader::read_commands(Reader& t) {
  hal::can::CommandInputConfig& cmd = c_.commands;
  cmd.enabled = t.boolean("enabled", false);
  cmd.gimbal_id = std::uint8_t(t.integer("gimbal_id", 0, 0, 255));
  cmd.frame = t.choice("frame", std::string("frd"), {"frd", "flu"}) == "flu" ? hal::can::CommandFrame::flu
                                                                              : hal::can::CommandFrame::frd;
  c_.command_rate_hz = t.number("max_rate_hz", 100, 0, 1000, true);
  cmd.min_interval_ns = std::int64_t(std::llround(1e9 / c_.command_rate_hz));
  cmd.rate_timeout_ns = std::int64_t(std::llround(1e6 * t.number("rate_timeout_ms", 500, 1, 10000)));
  const auto sources = t.integer_list("sources", 1, 127);
  if (sources) {
    if (sources->size() > cmd.sources.size())
      t.error(t.node("sources"), "sources", "at most " + std::to_string(cmd.sources.size()) + " source nodes (got " +
                                                std::to_string(sources->size()) + ")");
    const std::size_t n = std::min(sources->size(), cmd.sources.size());
    for (std::size_t i = 0; i < n; ++i) {
      cmd.sources[i] = std::uint8_t((*sources)[i]);
      nodes_.push_back({int((*sources)[i]), "commands.sources[" + std::to_string(i) + "]", "a command source",
                        t.line_of("sources")});
    }
    cmd.source_count = n;
  }
  if (cmd.enabled && cmd.source_count == 0 && (!t.has("sources") || sources))
    t.error(t.node("sources"), "sources", "is required with enabled = true: the node IDs of the autopilots whose commands count");
  t.finish("keys of [commands]: enabled, gimbal_id, frame, sources, max_rate_hz, rate_timeout_ms");
}

void Loader::read_other(Reader& o, std::size_t index) {
  OtherDevice d;
  const std::string p = o.prefix();
  d.name = o.string("name", "");
  if (d.name.empty()) o.error(o.node("name"), "name", "is required: a non-empty name");
  if (!o.has("type")) o.error(nullptr, "type", "is required: c610, c620, raw or dronecan");
  else d.type = o.choice("type", "", {"c610", "c620", "raw", "dronecan"});
  const std::string label = p + " \"" + d.name + "\"";
  std::int64_t hi = 0x7FF;
  std::int64_t lo = 0;
  if (d.type == "c610" || d.type == "c620") {
    lo = 1;
    hi = 8;
    d.rate_hz = o.number("rate_hz", 1000, 0, 10'000);
    d.command_rate_hz = o.number("command_rate_hz", 1000, 0, 10'000);
  } else if (d.type == "raw") {
    d.extended = o.boolean("extended", false);
    hi = d.extended ? 0x1FFFFFFF : 0x7FF;
  } else if (d.type == "dronecan") {
    d.extended = true;
    lo = 1;
    hi = 127;
  }
  if (d.type == "raw" || d.type == "dronecan") {
    d.fd = o.boolean("fd", false);
    if (d.fd && !c_.bus.fd) o.error(o.node("fd"), "fd", "needs bus.fd = true");
    d.dlc = int(o.integer("dlc", 8, 0, 64));
    if (!d.fd && d.dlc > 8) o.error(o.node("dlc"), "dlc", "at most 8 bytes in a classic frame (got " + std::to_string(d.dlc) + ")");
    else if (!hal::is_fd_length(std::size_t(d.dlc)))
      o.error(o.node("dlc"), "dlc", std::to_string(d.dlc) + " is not a CAN FD length (0..8, 12, 16, 20, 24, 32, 48, 64)");
    d.rate_hz = o.number("rate_hz", 0, 0, 100'000);
  }
  if (!o.has("ids")) o.error(nullptr, "ids", "is required: the IDs the device uses");
  if (const auto ids = o.integer_list("ids", lo, hi)) {
    if (ids->empty()) o.error(o.node("ids"), "ids", "must not be empty");
    for (std::size_t k = 0; k < ids->size(); ++k) {
      const auto id = std::uint32_t((*ids)[k]);
      d.ids.push_back(id);
      const std::string key = p + ".ids[" + std::to_string(k) + "]";
      const int line = o.line_of("ids");
      if (d.type == "c610" || d.type == "c620") {
        const std::uint32_t fb = 0x200 + id;
        claims_.push_back({fb, fb, false, key, d.type + " feedback ID of ESC " + std::to_string(id) + " (" + label + ")", "", line});
        const std::uint32_t group = id <= 4 ? 0x200 : 0x1FF;
        claims_.push_back({group, group, false, key, d.type + " group command ID (ESC " + std::to_string(id) + ", " + label + ")",
                           "c6x0-group", line});
      } else if (d.type == "raw") {
        claims_.push_back({id, id, d.extended, key, "ID of " + label, "", line});
      } else if (d.type == "dronecan") {
        nodes_.push_back({int(id), key, label, line});
      }
    }
  }
  std::string hint = "keys of [[other_device]]: name, type, ids";
  if (d.type == "c610" || d.type == "c620") hint += ", rate_hz, command_rate_hz";
  if (d.type == "raw") hint += ", extended, fd, dlc, rate_hz";
  if (d.type == "dronecan") hint += ", fd, dlc, rate_hz";
  o.finish(hint);
  (void)index;
  c_.other_devices.push_back(d);
}

void Loader::read_model(Reader& r) {
  if (!r.has("model")) return;
  const std::string m = r.string("model", "");
  if (m.empty()) {
    r.error(r.node("model"), "model", "must be a non-empty path (the URDF of the gimbal)");
    return;
  }
  std::filesystem::path path(m);
  if (path.is_relative()) path = std::filesystem::path(file_).parent_path() / path;
  c_.model = path.lexically_normal().string();
  if (!std::filesystem::exists(c_.model)) {
    r.error(r.node("model"), "model", "file not found: " + c_.model);
    return;
  }
  try {
    const UrdfChain chain = load_urdf_file(c_.model);
    if (std::size_t(chain.joints()) != c_.joints.size())
      r.error(r.node("model"), "model",
              c_.model + " has " + std::to_string(chain.joints()) + " moving joints, the file " +
                  std::to_string(c_.joints.size()) + " [[joint]] tables");
  } catch (const std::exception& e) {
    r.error(r.node("model"), "model", e.what());
  }
}

void Loader::read_controller(Reader& r) {
  ControllerSettings& cs = c_.controller;
  cs.torque_limit.values.clear();
  for (const auto& j : c_.joints) cs.torque_limit.values.push_back(j.max_torque);  // default: the joints' limits
  if (cs.torque_limit.values.empty()) cs.torque_limit.values.push_back(1.5);
  auto t = r.table("controller");
  if (!t) return;
  const std::size_t before = diag_.errors.size();
  read_controller_settings(*t, cs);
  c_.start_mode = t->choice("start_mode", c_.start_mode, {"lock", "follow", "fpv"});
  c_.recenter_on_start = t->boolean("recenter_on_start", c_.recenter_on_start);
  t->finish("keys of [controller]: rate_law, pose_law, rate_natural_frequency_hz, rate_damping, pose_bandwidth_hz, "
            "torque_limit, angular_accel_feedforward, friction_feedforward, fault_action, auto_recover, recovery_time, "
            "imu_timeout, joint_timeout, runaway_error_deg, runaway_time, bias_probe_deg, start_mode, recenter_on_start, "
            "[estimator], "
            "[setpoint]");
  if (diag_.errors.size() != before) return;
  const std::size_t n = c_.joints.size();
  if (cs.torque_limit.values.size() != 1 && cs.torque_limit.values.size() != n) {
    t->error(t->node("torque_limit"), "torque_limit",
             "has " + std::to_string(cs.torque_limit.values.size()) + " values; the file has " + std::to_string(n) +
                 " [[joint]] tables (give 1 or " + std::to_string(n) + ")");
    return;
  }
  for (std::size_t i = 0; i < n && i < cs.torque_limit.values.size(); ++i)
    if (cs.torque_limit.at(i) > c_.joints[i].max_torque + 1e-12)
      t->error(t->node("torque_limit"), "torque_limit",
               "joint[" + std::to_string(i) + "]: " + fmt(cs.torque_limit.at(i)) + " N m is above its max_torque (" +
                   fmt(c_.joints[i].max_torque) + " N m)");
  // The controller's own checks (bandwidths against the rate, the estimator's corners...).
  const char* bad = nullptr;
  switch (n) {
    case 1: bad = control::validate(to_controller_config<1>(cs, c_.control_rate_hz)); break;
    case 2: bad = control::validate(to_controller_config<2>(cs, c_.control_rate_hz)); break;
    case 3: bad = control::validate(to_controller_config<3>(cs, c_.control_rate_hz)); break;
    case 4: bad = control::validate(to_controller_config<4>(cs, c_.control_rate_hz)); break;
    case 5: bad = control::validate(to_controller_config<5>(cs, c_.control_rate_hz)); break;
    case 6: bad = control::validate(to_controller_config<6>(cs, c_.control_rate_hz)); break;
    case 7: bad = control::validate(to_controller_config<7>(cs, c_.control_rate_hz)); break;
    default: break;
  }
  if (bad != nullptr) err(t->line(), "controller", std::string(bad) + " (at control_rate_hz " + fmt(c_.control_rate_hz) + ")");
}

void Loader::read_runtime(Reader& t) {
  RuntimeSettings& rt = c_.runtime;
  rt.trigger = t.choice("trigger", rt.trigger, {"timer", "imu"});
  rt.realtime_priority = int(t.integer("realtime_priority", rt.realtime_priority, 0, 99));
  rt.lock_memory = t.boolean("lock_memory", rt.lock_memory);
  rt.bus_auto_recover = t.boolean("bus_auto_recover", rt.bus_auto_recover);
  rt.bus_recover_interval_ms = t.number("bus_recover_interval_ms", rt.bus_recover_interval_ms, 1, 60'000);
  if (rt.trigger == "imu" && !c_.imu.enabled)
    t.error(t.node("trigger"), "trigger", "\"imu\" needs an [imu] table (the RawIMU transfers that trigger the ticks)");
  t.finish("keys of [runtime]: trigger, realtime_priority, lock_memory, bus_auto_recover, bus_recover_interval_ms");
}

// ---- collisions ------------------------------------------------------------------------------

void Loader::check_ids() {
  for (std::size_t i = 0; i < claims_.size(); ++i) {
    const Claim& a = claims_[i];
    for (std::size_t k = 0; k < i; ++k) {
      const Claim& b = claims_[k];
      if (a.extended != b.extended || a.hi < b.lo || b.hi < a.lo) continue;
      if (!a.share.empty() && a.share == b.share) continue;
      const std::uint32_t id = std::max(a.lo, b.lo);
      err(a.line, a.key, "ID " + hex(id, a.extended) + ": the " + a.what + " collides with the " + b.what + " (" + b.key + ")");
    }
  }
  // MIT motors may share a reply ID when the replies tell them apart: same variant, and a
  // different motor ID in byte 0 (Damiao: its low nibble only).
  for (std::size_t i = 0; i < mit_replies_.size(); ++i) {
    const auto& a = c_.joints[mit_replies_[i].joint];
    for (std::size_t k = 0; k < i; ++k) {
      const auto& b = c_.joints[mit_replies_[k].joint];
      if (a.mit_master_id != b.mit_master_id) continue;
      const std::string key = "joint[" + std::to_string(mit_replies_[i].joint) + "].master_id";
      const std::string other = "joint[" + std::to_string(mit_replies_[k].joint) + "]";
      if (a.mit_variant != b.mit_variant) {
        err(mit_replies_[i].line, key,
            "reply ID " + hex(a.mit_master_id, false) + " is shared with " + other + ", which replies in another format (" +
                variant_name(b.mit_variant) + " vs " + variant_name(a.mit_variant) + ")");
        continue;
      }
      const bool damiao = a.mit_variant == mit::Variant::damiao;
      const int ra = damiao ? (a.mit_id & 0x0F) : (a.mit_id & 0xFF), rb = damiao ? (b.mit_id & 0x0F) : (b.mit_id & 0xFF);
      if (ra == rb)
        err(mit_replies_[i].line, key,
            "reply ID " + hex(a.mit_master_id, false) + " is shared with " + other + " and their replies carry the same motor ID " +
                std::to_string(ra) + (damiao ? " (Damiao replies carry the low 4 bits of the ID)" : "") +
                ": give one of them its own master_id");
    }
  }
}

void Loader::check_nodes() {
  for (std::size_t i = 0; i < nodes_.size(); ++i)
    for (std::size_t k = 0; k < i; ++k)
      if (nodes_[i].node == nodes_[k].node)
        err(nodes_[i].line, nodes_[i].key,
            "DroneCAN node ID " + std::to_string(nodes_[i].node) + " of " + nodes_[i].what + " is also " + nodes_[k].key +
                " (" + nodes_[k].what + ")");
}

}  // namespace

// ---- bus load --------------------------------------------------------------------------------

int classic_frame_bits(bool extended, std::size_t n) {
  // Worst-case bit stuffing (Davis, Burns, Bril, Lukkien, "Controller Area Network (CAN)
  // schedulability analysis: Refuted, revisited and revised", Real-Time Systems 35(3), 2007,
  // eq. 15): C = (g + 8n + 13 + floor((g + 8n - 1) / 4)) bit times, g = 34 stuffable bits of a
  // standard frame (SOF to CRC) or 54 of an extended one; the 13 unstuffed bits are the CRC
  // delimiter, ACK slot and delimiter, 7 EOF bits and the 3-bit interframe space. That is
  // 55 + 10n standard (135 for 8 bytes), 80 + 10n extended (160 for 8 bytes).
  const int g = extended ? 54 : 34;
  const int body = g + 8 * int(n);
  return body + 13 + (body - 1) / 4;
}

double frame_time_s(bool extended, bool fd, std::size_t len, std::uint32_t bitrate, std::uint32_t data_bitrate) {
  if (!fd) return classic_frame_bits(extended, len) / double(bitrate);
  if (data_bitrate == 0) data_bitrate = bitrate;
  // CAN FD (ISO 11898-1:2015), worst case. Arbitration phase at the nominal rate: SOF, the ID,
  // RRS (SRR, IDE and the ID extension when extended), IDE, FDF, res, BRS: 17 or 36 bits.
  // Data phase at the data rate: ESI, 4 DLC bits, the data; dynamic stuffing covers SOF to the
  // end of the data, at most floor((L - 1) / 4) stuff bits over those L bits, of which at most
  // floor((A - 1) / 4) fall in the A arbitration bits (charged at the slow rate, the rest at the
  // fast one: an upper bound). Then the stuff count (4 bits) and the CRC (17 bits up to 16 data
  // bytes, 21 above) with fixed stuff bits: one before the stuff count and one after every 4 bits
  // (6 with CRC-17, 7 with CRC-21). Back at the nominal rate: CRC delimiter, ACK slot, ACK
  // delimiter, 7 EOF bits, 3 interframe bits (13, as in the classic formula).
  const int a = extended ? 36 : 17;
  const int data = 5 + 8 * int(len);
  const int stuff_all = (a + data - 1) / 4;
  const int stuff_arb = (a - 1) / 4;
  const int crc = len <= 16 ? 17 : 21;
  const int crc_field = 4 + crc + 1 + (4 + crc - 1) / 4;
  const double nominal_bits = a + stuff_arb + 13;
  const double data_bits = data + (stuff_all - stuff_arb) + crc_field;
  return nominal_bits / double(bitrate) + data_bits / double(data_bitrate);
}

double BusLoad::device_fraction(const std::string& device) const {
  double f = 0;
  for (const LoadItem& i : items)
    if (i.device == device) f += i.fraction;
  return f;
}

namespace {

/// Adds a message of frames (lengths) at rate_hz.
void add_item(BusLoad& load, const hal::can::BusConfig& bus, const std::string& device, const std::string& message,
              bool extended, bool fd, const std::vector<std::size_t>& lengths, double rate_hz) {
  if (!(rate_hz > 0) || lengths.empty()) return;
  LoadItem it;
  it.device = device;
  it.message = message;
  it.extended = extended;
  it.fd = fd;
  it.frames = lengths.size();
  double t = 0;
  for (const std::size_t l : lengths) {
    it.bytes += l;
    t += frame_time_s(extended, fd, l, bus.bitrate, bus.data_bitrate);
  }
  it.rate_hz = rate_hz;
  it.bits = t * bus.bitrate;
  it.fraction = rate_hz * t;
  load.items.push_back(it);
}

/// The frame lengths of a DroneCAN transfer of payload len (the transport's own split).
std::vector<std::size_t> transfer_lengths(const std::uint8_t* payload, std::size_t len, bool fd) {
  std::array<hal::CanFrame, 32> frames{};
  const std::size_t n = dc::encode_transfer(16, dc::kRawImu, 1, 0, payload, len, fd, frames.data(), frames.size());
  std::vector<std::size_t> out;
  for (std::size_t i = 0; i < n; ++i) out.push_back(frames[i].len);
  return out;
}

std::string device_name(const CanConfig& c, std::size_t i) {
  return "joint[" + std::to_string(i) + "] " + (i < c.joint_names.size() ? c.joint_names[i] : std::string());
}

}  // namespace

BusLoad bus_load(const CanConfig& c) {
  BusLoad load;
  const hal::can::BusConfig& bus = c.bus;
  const double tick = c.control_rate_hz;
  std::map<std::uint16_t, std::string> gm6020_groups;  // group ID -> first joint in it
  for (std::size_t i = 0; i < c.joints.size(); ++i) {
    const auto& j = c.joints[i];
    const std::string dev = device_name(c, i);
    switch (j.type) {
      case DriverType::mit:
        add_item(load, bus, dev, "MIT command " + hex(j.mit_id, false), false, false, {8}, tick);
        add_item(load, bus, dev, "MIT reply " + hex(j.mit_master_id, false), false, false, {mit_reply_len(j.mit_variant)}, tick);
        break;
      case DriverType::gm6020: {
        add_item(load, bus, dev, "GM6020 feedback " + hex(protocols::gm6020::kFeedbackBase + j.gm6020_id, false), false, false, {8},
                 1000);
        const auto group = protocols::gm6020::group_id(
            j.gm6020_mode == hal::can::Gm6020Mode::current ? protocols::gm6020::Mode::current : protocols::gm6020::Mode::voltage,
            j.gm6020_id);
        gm6020_groups.emplace(group, dev);
        break;
      }
      case DriverType::odrive: {
        namespace od = protocols::odrive;
        add_item(load, bus, dev, "ODrive Set_Input_Torque " + hex(od::arbitration_id(j.odrive_node, od::Cmd::set_input_torque), false),
                 false, false, {4}, tick);
        add_item(load, bus, dev,
                 "ODrive Get_Encoder_Estimates " + hex(od::arbitration_id(j.odrive_node, od::Cmd::get_encoder_estimates), false),
                 false, false, {8}, j.odrive_encoder_rate_hz);
        add_item(load, bus, dev, "ODrive Heartbeat " + hex(od::arbitration_id(j.odrive_node, od::Cmd::heartbeat), false), false,
                 false, {8}, j.odrive_heartbeat_rate_hz);
        break;
      }
    }
  }
  for (const auto& [group, first] : gm6020_groups)
    add_item(load, bus, "gm6020 group " + hex(group, false), "GM6020 group command", false, false, {8}, tick);

  std::array<std::uint8_t, 160> payload{};
  if (c.imu.enabled) {
    dc::RawImu<double> m{};
    m.covariance_len = c.imu.covariance_len;
    const std::size_t len = dc::encode_raw_imu(m, !c.imu.fd, payload.data(), payload.size());
    const auto lengths = transfer_lengths(payload.data(), len, c.imu.fd);
    add_item(load, bus, "imu (node " + std::to_string(c.imu.node_id) + ")",
             "RawIMU, " + std::to_string(len) + "-byte payload in " + std::to_string(lengths.size()) + " frame(s)", true, c.imu.fd,
             lengths, c.imu.rate_hz);
  }
  {
    const std::string dev = "gimbal (node " + std::to_string(bus.node_id) + ")";
    dc::GimbalStatus<double> st{};
    const std::size_t len = dc::encode_gimbal_status(st, !bus.fd, payload.data(), payload.size());
    // Status goes out only while the command input is enabled (hal/drives/can_command_input.hpp).
    if (c.commands.enabled)
      add_item(load, bus, dev, "camera_gimbal.Status", true, bus.fd, transfer_lengths(payload.data(), len, bus.fd), c.status_rate_hz);
    const std::size_t ns = dc::encode_node_status(dc::NodeStatus{}, payload.data(), payload.size());
    add_item(load, bus, dev, "NodeStatus", true, bus.fd, transfer_lengths(payload.data(), ns, bus.fd), c.node_status_rate_hz);
  }
  if (c.commands.enabled) {
    dc::AngularCommand<double> cmd{};
    cmd.quaternion_xyzw = {0, 0, 0, 1};
    const std::size_t len = dc::encode_angular_command(cmd, payload.data(), payload.size());
    for (std::size_t k = 0; k < c.commands.source_count; ++k)
      add_item(load, bus, "autopilot (node " + std::to_string(c.commands.sources[k]) + ")",
               "camera_gimbal.AngularCommand (at commands.max_rate_hz)", true, false, transfer_lengths(payload.data(), len, false),
               c.command_rate_hz);
  }
  for (std::size_t k = 0; k < c.other_devices.size(); ++k) {
    const OtherDevice& o = c.other_devices[k];
    const std::string dev = "other_device[" + std::to_string(k) + "] " + o.name;
    if (o.type == "c610" || o.type == "c620") {
      bool low = false, high = false;
      for (const std::uint32_t id : o.ids) {
        add_item(load, bus, dev, o.type + " feedback " + hex(0x200 + id, false), false, false, {8}, o.rate_hz);
        (id <= 4 ? low : high) = true;
      }
      if (low) add_item(load, bus, dev, o.type + " group command 0x200", false, false, {8}, o.command_rate_hz);
      if (high) add_item(load, bus, dev, o.type + " group command 0x1FF", false, false, {8}, o.command_rate_hz);
    } else {
      for (const std::uint32_t id : o.ids)
        add_item(load, bus, dev, (o.type == "dronecan" ? "node " + std::to_string(id) : hex(id, o.extended)), o.extended, o.fd,
                 {std::size_t(o.dlc)}, o.rate_hz);
    }
  }
  for (const LoadItem& i : load.items) {
    load.fraction += i.fraction;
    load.frames_per_s += i.rate_hz * double(i.frames);
  }
  load.verdict = load.fraction > kLoadLimit ? LoadVerdict::overload : load.fraction > kLoadWarning ? LoadVerdict::warning : LoadVerdict::ok;
  return load;
}

// ---- entry points ------------------------------------------------------------------------------

CanConfigError::CanConfigError(std::vector<std::string> errors) : std::runtime_error(join(errors)), errors_(std::move(errors)) {}

std::string interface_name_problem(const std::string& name) {
  if (name.empty() || name.size() > 15) return "must be 1 to 15 characters (a Linux interface name)";
  if (name == "." || name == "..") return "'" + name + "' is not an interface name";
  for (const char ch : name)
    if (ch == '/' || ch == ':' || std::isspace(static_cast<unsigned char>(ch)) != 0 || static_cast<unsigned char>(ch) < 0x20)
      return "must not contain '/', ':', white space or control characters (a Linux interface name)";
  return "";
}

CanCheck check_can_config(const std::string& text, const std::string& file) {
  CanCheck out;
  toml::table root;
  try {
    root = toml_read::parse(text, file);
  } catch (const toml_read::Error& e) {
    out.errors.push_back(e.what());
    return out;
  }
  out.parsed = true;
  Diagnostics diag;
  Loader loader(file, diag);
  try {
    loader.read(root);
  } catch (const std::exception& e) {  // a bug, not a bad file: still no crash
    diag.errors.push_back(file + ": internal error while reading: " + e.what());
  }
  out.config = std::move(loader.config());
  out.errors = std::move(diag.errors);
  out.load = bus_load(out.config);
  const std::string pct = fmt(std::round(out.load.fraction * 1000) / 10);
  const std::string rate = std::to_string(out.config.bus.bitrate) + " bit/s";
  if (out.load.verdict == LoadVerdict::overload)
    out.errors.push_back(file + ": bus load: " + pct + " % of " + rate + " with worst-case bit stuffing: above 100 %, the frames do not fit");
  else if (out.load.verdict == LoadVerdict::warning)
    out.config.warnings.push_back(file + ": bus load: " + pct + " % of " + rate +
                                  " with worst-case bit stuffing: above 70 %, little room for retransmissions and other traffic");
  return out;
}

CanCheck check_can_config_file(const std::string& path) {
  std::string text;
  try {
    text = toml_read::read_file(path, "configuration");
  } catch (const toml_read::Error& e) {
    CanCheck out;
    out.errors.push_back(e.what());
    return out;
  }
  return check_can_config(text, path);
}

CanConfig parse_can_config(const std::string& text, const std::string& file) {
  CanCheck c = check_can_config(text, file);
  if (!c.errors.empty()) throw CanConfigError(std::move(c.errors));
  return std::move(c.config);
}

CanConfig load_can_config(const std::string& path) {
  CanCheck c = check_can_config_file(path);
  if (!c.errors.empty()) throw CanConfigError(std::move(c.errors));
  return std::move(c.config);
}

}  // namespace gimbal::host
