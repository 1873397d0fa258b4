// `gimbal can decode FILE.log`: candump log in, one JSON object per decoded message out.
// 29-bit IDs are DroneCAN; standard IDs belong to the protocols the options name (MIT motors
// by ID, GM6020 by its fixed IDs, ODrive nodes), in that order of precedence.
#include "can_command.hpp"
#include "can_check.hpp"
#include "output.hpp"

#include "protocols/dronecan/messages.hpp"
#include "protocols/dronecan/transport.hpp"
#include "protocols/gm6020.hpp"
#include "protocols/mit.hpp"
#include "protocols/odrive.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <array>
#include <cmath>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>

namespace gimbal::cli {
namespace {

using hal::CanFrame;
using ojson = nlohmann::ordered_json;
using protocols::Reject;
using protocols::RejectCounters;
namespace dc = protocols::dronecan;

constexpr std::size_t kMaxMitMotors = 32;
constexpr std::size_t kSessions = 128;        // (data type, source) pairs per interface
constexpr std::size_t kMaxTransfer = 136;     // RawIMU with full covariance, CAN FD padding
constexpr double kMaxRange = 1e300;           // MIT ranges: 2 x range x 65535 stays finite

const char* const kHelpFooter = R"(Input: a candump log (candump -l): one frame per line,
  (1700000000.123456) can0 123#DEADBEEF        classic, 3 hex digits: standard ID
  (1700000000.123456) can0 1003EB2A#E2E5...    8 hex digits: extended ID (DroneCAN)
  (1700000000.123456) can0 123##1DEADBEEF      CAN FD: '##', one hex digit of flags, data
  (1700000000.123456) can0 123#R               remote frame
Standard IDs: --mit ID[@MASTER]=MODEL (repeatable), --gm6020, --odrive all|N,N,...;
  MODEL: dm4310-24v dm4310-48v ak80-6 ak60-6, or VARIANT:P,V,T[,KP,KD] with VARIANT
  damiao, cubemars or katz (ranges: |p| <= P rad, |v| <= V rad/s, |t| <= T N m).
Output: one JSON object per message on stdout: t, iface, id, type, (DroneCAN) src, tid,
  prio, and the fields by their specification names. Summary on stderr.
Exit status: 0, 1 some lines were not frames (file:line: reason on stderr), 2 bad option,
  unreadable file or failed output. Details: docs/cli.md)";

// ---- options ---------------------------------------------------------------------------------

unsigned long parse_number(const std::string& s, const std::string& what) {
  std::size_t used = 0;
  unsigned long v = 0;
  try {
    v = std::stoul(s, &used, 0);
  } catch (const std::exception&) {
    used = 0;
  }
  if (s.empty() || used != s.size()) throw std::invalid_argument(what + " '" + s + "' is not a number");
  return v;
}

double parse_range(const std::string& s, const std::string& what) {
  std::size_t used = 0;
  double v = 0;
  try {
    v = std::stod(s, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != s.size() || !(v > 0) || !std::isfinite(v))
    throw std::invalid_argument(what + " '" + s + "' is not a positive number");
  // Decoding scales a raw value of up to 16 bits by the span 2 x range (mit.hpp, to_float): a
  // range whose span or scaled values overflow (above ~1.4e303) would print them as null.
  if (v > kMaxRange)
    throw std::invalid_argument(what + " '" + s + "' is too large (the decoded values overflow; at most 1e300)");
  return v;
}

/// "ID[@MASTER]=MODEL" -> a motor of the MIT bus.
protocols::mit::Motor<double> parse_mit(const std::string& spec) {
  namespace mit = protocols::mit;
  const auto eq = spec.find('=');
  if (eq == std::string::npos) throw std::invalid_argument("expected ID[@MASTER]=MODEL");
  const std::string ids = spec.substr(0, eq), model = spec.substr(eq + 1);
  mit::Motor<double> m;
  const auto at = ids.find('@');
  const auto id = parse_number(ids.substr(0, at), "motor ID");
  const auto master = at == std::string::npos ? 0ul : parse_number(ids.substr(at + 1), "master ID");
  if (id > hal::kMaxStandardId || master > hal::kMaxStandardId)
    throw std::invalid_argument("IDs must be standard (0..0x7FF)");
  m.can_id = static_cast<std::uint16_t>(id);
  m.master_id = static_cast<std::uint16_t>(master);
  const std::map<std::string, std::pair<mit::Variant, mit::Limits<double>>> named = {
      {"dm4310-24v", {mit::Variant::damiao, mit::dm4310_24v<double>()}},
      {"dm4310-48v", {mit::Variant::damiao, mit::dm4310_48v<double>()}},
      {"ak80-6", {mit::Variant::cubemars, mit::ak80_6_v2<double>()}},
      {"ak60-6", {mit::Variant::cubemars, mit::ak60_6<double>()}}};
  if (const auto it = named.find(model); it != named.end()) {
    m.variant = it->second.first;
    m.limits = it->second.second;
    return m;
  }
  const auto colon = model.find(':');
  const std::map<std::string, mit::Variant> variants = {
      {"damiao", mit::Variant::damiao}, {"cubemars", mit::Variant::cubemars}, {"katz", mit::Variant::ben_katz}};
  const auto v = variants.find(model.substr(0, colon));
  if (colon == std::string::npos || v == variants.end())
    throw std::invalid_argument("unknown model '" + model +
                                "' (dm4310-24v, dm4310-48v, ak80-6, ak60-6, or VARIANT:P,V,T[,KP,KD])");
  m.variant = v->second;
  std::vector<double> r;
  std::stringstream list(model.substr(colon + 1));
  for (std::string item; std::getline(list, item, ',');) r.push_back(parse_range(item, "range"));
  if (r.size() != 3 && r.size() != 5) throw std::invalid_argument("expected 3 or 5 ranges P,V,T[,KP,KD]");
  m.limits = {r[0], r[1], r[2], r.size() == 5 ? r[3] : 500.0, r.size() == 5 ? r[4] : 5.0};
  return m;
}

/// "all" or "0,5,7" -> which ODrive nodes (0..63) to decode.
std::array<bool, 64> parse_odrive(const std::string& spec) {
  std::array<bool, 64> nodes{};
  if (spec.empty()) return nodes;
  if (spec == "all") {
    nodes.fill(true);
    return nodes;
  }
  std::stringstream list(spec);
  for (std::string item; std::getline(list, item, ',');) {
    const auto n = parse_number(item, "ODrive node");
    if (n > 63) throw std::invalid_argument("ODrive node " + item + " is not in 0..63");
    nodes[n] = true;
  }
  return nodes;
}

// ---- candump lines ---------------------------------------------------------------------------

struct LogFrame {
  std::uint64_t time_us = 0;
  std::string time_text;  ///< as written, e.g. "1700000000.123456"
  std::string iface;
  CanFrame frame;
  bool error_frame = false;
};

int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

bool all_hex(const std::string& s) {
  for (const char c : s)
    if (hex_digit(c) < 0) return false;
  return true;
}

/// Parses one candump -l line; throws std::invalid_argument with the reason.
LogFrame parse_line(const std::string& line) {
  std::istringstream s(line);
  std::string stamp, iface, body, direction, extra;
  // candump -x adds a direction field: R (received) or T (transmitted).
  if (!(s >> stamp >> iface >> body) || ((s >> direction) && direction != "R" && direction != "T") || (s >> extra))
    throw std::invalid_argument("expected '(SECONDS.MICROSECONDS) IFACE ID#DATA'");
  LogFrame f;
  if (stamp.size() < 3 || stamp.front() != '(' || stamp.back() != ')')
    throw std::invalid_argument("timestamp '" + stamp + "' is not '(SECONDS.MICROSECONDS)'");
  f.time_text = stamp.substr(1, stamp.size() - 2);
  const auto dot = f.time_text.find('.');
  const std::string sec = f.time_text.substr(0, dot), frac = dot == std::string::npos ? "" : f.time_text.substr(dot + 1);
  if (sec.empty() || sec.size() > 12 || frac.size() > 9 ||
      sec.find_first_not_of("0123456789") != std::string::npos || frac.find_first_not_of("0123456789") != std::string::npos)
    throw std::invalid_argument("timestamp '" + stamp + "' is not '(SECONDS.MICROSECONDS)'");
  std::string micro = (frac + "000000").substr(0, 6);
  f.time_us = std::stoull(sec) * 1'000'000ull + std::stoull(micro);
  f.iface = iface;

  const auto hash = body.find('#');
  if (hash == std::string::npos) throw std::invalid_argument("frame '" + body + "' has no '#'");
  const std::string id = body.substr(0, hash);
  if ((id.size() != 3 && id.size() != 8) || !all_hex(id))
    throw std::invalid_argument("CAN ID '" + id + "' is not 3 (standard) or 8 (extended) hex digits");
  CanFrame& fr = f.frame;
  const unsigned long raw_id = std::stoul(id, nullptr, 16);
  fr.extended = id.size() == 8;
  if (fr.extended && (raw_id & 0x20000000ul) != 0) {  // CAN_ERR_FLAG: an error frame, not data
    f.error_frame = true;
    return f;
  }
  if (raw_id > (fr.extended ? hal::kMaxExtendedId : hal::kMaxStandardId))
    throw std::invalid_argument("CAN ID '" + id + "' is out of range");
  fr.id = static_cast<std::uint32_t>(raw_id);
  std::string data = body.substr(hash + 1);
  if (!data.empty() && data[0] == '#') {  // CAN FD: '##', a flags nibble, then data
    fr.fd = true;
    if (data.size() < 2 || hex_digit(data[1]) < 0) throw std::invalid_argument("CAN FD frame without its flags digit");
    data = data.substr(2);
  } else if (!data.empty() && (data[0] == 'R' || data[0] == 'r')) {
    fr.rtr = true;
    const std::string dlc = data.substr(1);
    if (dlc.size() > 1 || (dlc.size() == 1 && (dlc[0] < '0' || dlc[0] > '8')))
      throw std::invalid_argument("remote frame length '" + dlc + "' is not 0..8");
    fr.len = dlc.empty() ? 0 : static_cast<std::uint8_t>(dlc[0] - '0');
    return f;
  }
  std::string hex;
  for (const char c : data)
    if (c != '.') hex += c;
  if (!all_hex(hex)) throw std::invalid_argument("data '" + data + "' is not hex");
  if (hex.size() % 2 != 0) throw std::invalid_argument("data '" + data + "' has an odd number of hex digits");
  const std::size_t n = hex.size() / 2;
  if (n > (fr.fd ? 64u : 8u))
    throw std::invalid_argument(std::to_string(n) + " data bytes: more than a " + (fr.fd ? "CAN FD" : "classic") +
                                " frame holds");
  if (fr.fd && !hal::is_fd_length(n)) throw std::invalid_argument(std::to_string(n) + " data bytes is not a CAN FD length");
  fr.len = static_cast<std::uint8_t>(n);
  for (std::size_t i = 0; i < n; ++i) fr.data[i] = static_cast<std::uint8_t>(hex_digit(hex[2 * i]) << 4 | hex_digit(hex[2 * i + 1]));
  return f;
}

// ---- messages as JSON ------------------------------------------------------------------------

template <typename Array> ojson numbers(const Array& a, std::size_t n) {
  ojson out = ojson::array();
  for (std::size_t i = 0; i < n; ++i) out.push_back(static_cast<double>(a[i]));
  return out;
}
template <typename T, std::size_t N> ojson numbers(const std::array<T, N>& a) { return numbers(a, N); }

std::string hex_id(const CanFrame& f) {
  std::ostringstream s;
  s << std::uppercase << std::hex;
  s.width(f.extended ? 8 : 3);
  s.fill('0');
  s << f.id;
  return s.str();
}

ojson header(const LogFrame& lf, const char* type) {
  ojson j = ojson::object();
  j["t"] = std::stod(lf.time_text);
  j["iface"] = lf.iface;
  j["id"] = hex_id(lf.frame);
  j["type"] = type;
  return j;
}

ojson dronecan_json(const LogFrame& lf, const dc::Transfer& t, Reject& why) {
  ojson j = header(lf, dc::type_name(t.data_type_id));
  j["src"] = t.source;
  j["tid"] = t.transfer_id;
  j["prio"] = t.priority;
  const bool tao = !t.fd;
  switch (t.data_type_id) {
    case dc::kNodeStatus.id: {
      dc::NodeStatus m;
      if ((why = dc::decode_node_status(t.payload, t.len, m)) != Reject::none) return {};
      j["uptime_sec"] = m.uptime_sec;
      j["health"] = m.health;
      j["mode"] = m.mode;
      j["sub_mode"] = m.sub_mode;
      j["vendor_specific_status_code"] = m.vendor_specific_status_code;
      return j;
    }
    case dc::kRawImu.id: {
      dc::RawImu<double> m;
      if ((why = dc::decode_raw_imu(t.payload, t.len, tao, m)) != Reject::none) return {};
      j["timestamp"] = {{"usec", m.timestamp_usec}};
      j["integration_interval"] = m.integration_interval;
      j["rate_gyro_latest"] = numbers(m.rate_gyro_latest);
      j["rate_gyro_integral"] = numbers(m.rate_gyro_integral);
      j["accelerometer_latest"] = numbers(m.accelerometer_latest);
      j["accelerometer_integral"] = numbers(m.accelerometer_integral);
      j["covariance"] = numbers(m.covariance, m.covariance_len);
      return j;
    }
    case dc::kAngularCommand.id: {
      dc::AngularCommand<double> m;
      if ((why = dc::decode_angular_command(t.payload, t.len, m)) != Reject::none) return {};
      j["gimbal_id"] = m.gimbal_id;
      j["mode"] = {{"command_mode", m.command_mode}};
      j["quaternion_xyzw"] = numbers(m.quaternion_xyzw);
      return j;
    }
    case dc::kGimbalStatus.id: {
      dc::GimbalStatus<double> m;
      if ((why = dc::decode_gimbal_status(t.payload, t.len, tao, m)) != Reject::none) return {};
      j["gimbal_id"] = m.gimbal_id;
      j["mode"] = {{"command_mode", m.command_mode}};
      j["camera_orientation_in_body_frame_xyzw"] = numbers(m.camera_orientation_in_body_frame_xyzw);
      j["camera_orientation_in_body_frame_covariance"] =
          numbers(m.camera_orientation_in_body_frame_covariance, m.covariance_len);
      return j;
    }
  }
  why = Reject::unknown_type;
  return {};
}

const char* mit_variant_name(protocols::mit::Variant v) {
  switch (v) {
    case protocols::mit::Variant::ben_katz: return "mit.ben_katz.Reply";
    case protocols::mit::Variant::cubemars: return "mit.cubemars.Reply";
    case protocols::mit::Variant::damiao: return "mit.damiao.Reply";
  }
  return "mit.Reply";
}

const char* mit_special_name(protocols::mit::Special s) {
  switch (s) {
    case protocols::mit::Special::enter_motor_mode: return "mit.EnterMotorMode";
    case protocols::mit::Special::exit_motor_mode: return "mit.ExitMotorMode";
    case protocols::mit::Special::set_zero: return "mit.SetZero";
    case protocols::mit::Special::clear_error: return "mit.ClearError";
    case protocols::mit::Special::none: break;
  }
  return "mit.Special";
}

template <typename Bus> ojson mit_json(const LogFrame& lf, const Bus& bus, const protocols::mit::Message<double>& m) {
  using Kind = protocols::mit::Message<double>::Kind;
  const auto& motor = bus.motor(m.motor);
  if (m.kind == Kind::special) {
    ojson j = header(lf, mit_special_name(m.special));
    j["motor"] = motor.can_id;
    return j;
  }
  if (m.kind == Kind::command) {
    ojson j = header(lf, "mit.Command");
    j["motor"] = motor.can_id;
    j["p_des"] = m.command.p_des;
    j["v_des"] = m.command.v_des;
    j["kp"] = m.command.kp;
    j["kd"] = m.command.kd;
    j["t_ff"] = m.command.t_ff;
    return j;
  }
  ojson j = header(lf, mit_variant_name(motor.variant));
  j["motor"] = m.reply.motor_id;
  j["position"] = m.reply.position;
  j["velocity"] = m.reply.velocity;
  j["torque"] = m.reply.torque;
  if (motor.variant == protocols::mit::Variant::damiao || m.reply.has_temperature) j["error"] = m.reply.error;
  if (m.reply.has_temperature) j["t_mos"] = m.reply.temperature_mos;
  if (motor.variant == protocols::mit::Variant::damiao) j["t_rotor"] = m.reply.temperature_rotor;
  if (m.reply.has_vbus) j["vbus_raw"] = m.reply.vbus_raw;
  return j;
}

ojson gm6020_json(const LogFrame& lf, const protocols::gm6020::Message<double>& m) {
  namespace gm = protocols::gm6020;
  if (m.kind == gm::Message<double>::Kind::feedback) {
    ojson j = header(lf, "dji.gm6020.Feedback");
    j["motor"] = m.feedback.motor_id;
    j["angle"] = m.feedback.angle_raw;
    j["speed_rpm"] = m.feedback.speed_rpm;
    j["torque_current"] = m.feedback.torque_current;
    j["temperature"] = m.feedback.temperature;
    return j;
  }
  const bool voltage = m.command.mode == gm::Mode::voltage;
  ojson j = header(lf, voltage ? "dji.gm6020.VoltageCommand" : "dji.gm6020.CurrentCommand");
  const std::size_t n = m.command.first_motor == 1 ? 4 : 3;
  ojson motors = ojson::array();
  for (std::size_t i = 0; i < n; ++i) motors.push_back(m.command.first_motor + static_cast<int>(i));
  j["motors"] = std::move(motors);
  ojson values = ojson::array();
  for (std::size_t i = 0; i < n; ++i) values.push_back(m.command.value[i]);
  j[voltage ? "voltage" : "current"] = std::move(values);
  return j;
}

ojson odrive_json(const LogFrame& lf, const protocols::odrive::Message<double>& m) {
  using protocols::odrive::Cmd;
  const char* name = "odrive.Unknown";
  switch (m.cmd) {
    case Cmd::heartbeat: name = "odrive.Heartbeat"; break;
    case Cmd::get_error: name = "odrive.Get_Error"; break;
    case Cmd::set_axis_state: name = "odrive.Set_Axis_State"; break;
    case Cmd::get_encoder_estimates: name = "odrive.Get_Encoder_Estimates"; break;
    case Cmd::set_controller_mode: name = "odrive.Set_Controller_Mode"; break;
    case Cmd::set_input_torque: name = "odrive.Set_Input_Torque"; break;
    case Cmd::get_temperature: name = "odrive.Get_Temperature"; break;
    case Cmd::clear_errors: name = "odrive.Clear_Errors"; break;
  }
  ojson j = header(lf, name);
  j["node"] = m.node;
  if (m.request) {
    j["request"] = true;
    return j;
  }
  switch (m.cmd) {
    case Cmd::heartbeat:
      j["Axis_Error"] = m.axis_error;
      j["Axis_State"] = m.axis_state;
      j["Procedure_Result"] = m.procedure_result;
      j["Trajectory_Done_Flag"] = m.trajectory_done;
      break;
    case Cmd::get_error:
      j["Active_Errors"] = m.active_errors;
      j["Disarm_Reason"] = m.disarm_reason;
      break;
    case Cmd::set_axis_state: j["Axis_Requested_State"] = m.axis_requested_state; break;
    case Cmd::get_encoder_estimates:
      j["Pos_Estimate"] = m.pos_estimate;
      j["Vel_Estimate"] = m.vel_estimate;
      break;
    case Cmd::set_controller_mode:
      j["Control_Mode"] = m.control_mode;
      j["Input_Mode"] = m.input_mode;
      break;
    case Cmd::set_input_torque: j["Input_Torque"] = m.input_torque; break;
    case Cmd::get_temperature:
      j["FET_Temperature"] = m.fet_temperature;
      j["Motor_Temperature"] = m.motor_temperature;
      break;
    case Cmd::clear_errors: j["Identify"] = m.identify; break;
  }
  return j;
}

// ---- the decoder -----------------------------------------------------------------------------

using DroneCanRx = dc::Receiver<kSessions, kMaxTransfer>;

class Decoder {
 public:
  explicit Decoder(const CanDecodeOptions& o)
      : gm6020_(o.gm6020), odrive_(parse_odrive(o.odrive)),
        timeout_us_(static_cast<std::uint64_t>(o.timeout_s * 1e6)) {
    for (const std::string& spec : o.mit) {
      protocols::mit::Motor<double> m;
      try {
        m = parse_mit(spec);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument("--mit '" + spec + "': " + e.what());
      }
      if (!mit_.add(m))
        throw std::invalid_argument("--mit '" + spec + "': the table is full or an ID clashes with another motor");
    }
  }

  /// Decodes one frame; writes a JSON line per completed message.
  void frame(const LogFrame& lf, std::ostream& out) {
    ++frames_;
    const CanFrame& f = lf.frame;
    ojson j;
    if (f.extended) {
      auto& rx = receivers_[lf.iface];
      if (!rx) rx = std::make_unique<DroneCanRx>(dc::kGimbalTypes.data(), dc::kGimbalTypes.size(), timeout_us_);
      if (rx->accept(f, lf.time_us) != dc::RxResult::complete) return;
      Reject why = Reject::none;
      j = dronecan_json(lf, rx->transfer(), why);
      if (why != Reject::none) {
        dronecan_payload_.count(why);
        return;
      }
    } else if (mit_.claims(f.id)) {
      protocols::mit::Message<double> m;
      if (mit_.decode(f, m) != Reject::none) return;
      j = mit_json(lf, mit_, m);
    } else if (gm6020_ && protocols::gm6020::is_gm6020_id(f.id)) {
      protocols::gm6020::Message<double> m;
      if (gm6020_counters_.count(protocols::gm6020::decode(f, m)) != Reject::none) return;
      j = gm6020_json(lf, m);
    } else if (odrive_[static_cast<std::size_t>(protocols::odrive::node_of(f.id))] && f.id <= 0x7FF) {
      protocols::odrive::Message<double> m;
      if (odrive_counters_.count(protocols::odrive::decode(f, m)) != Reject::none) return;
      j = odrive_json(lf, m);
    } else {
      ++unassigned_;
      return;
    }
    ++messages_;
    // The interface name is the log's bytes: invalid UTF-8 prints as U+FFFD, never fatal.
    out << j.dump(-1, ' ', false, ojson::error_handler_t::replace) << '\n';
  }

  void summary(std::ostream& err, const std::string& name, long lines, long bad_lines, long error_frames) const {
    err << "gimbal can decode: " << name << ": " << lines << " lines, " << frames_ << " frames, " << messages_
        << " messages decoded";
    if (bad_lines > 0) err << ", " << bad_lines << " bad lines";
    if (error_frames > 0) err << ", " << error_frames << " error frames";
    err << '\n';
    RejectCounters dronecan{};
    for (const auto& [iface, rx] : receivers_) {
      dronecan.accepted += rx->counters().accepted;
      for (std::size_t i = 0; i < protocols::kRejectCount; ++i) dronecan.rejected[i] += rx->counters().rejected[i];
    }
    for (std::size_t i = 0; i < protocols::kRejectCount; ++i) dronecan.rejected[i] += dronecan_payload_.rejected[i];
    report(err, "dronecan", dronecan);
    report(err, "mit", mit_.counters());
    report(err, "gm6020", gm6020_counters_);
    report(err, "odrive", odrive_counters_);
    if (unassigned_ > 0)
      err << "  standard IDs without a protocol: " << unassigned_ << " frames (see --mit, --gm6020, --odrive)\n";
  }

 private:
  static void report(std::ostream& err, const char* protocol, const RejectCounters& c) {
    if (c.total_rejected() == 0) return;
    err << "  " << protocol << " rejected " << c.total_rejected() << ":";
    for (std::size_t i = 1; i < protocols::kRejectCount; ++i)
      if (c.rejected[i] > 0) err << ' ' << protocols::reject_name(static_cast<Reject>(i)) << ' ' << c.rejected[i];
    err << '\n';
  }

  protocols::mit::Bus<double, kMaxMitMotors> mit_;
  bool gm6020_;
  std::array<bool, 64> odrive_;
  std::uint64_t timeout_us_;
  std::map<std::string, std::unique_ptr<DroneCanRx>> receivers_;
  RejectCounters dronecan_payload_{}, gm6020_counters_{}, odrive_counters_{};
  long frames_ = 0, messages_ = 0, unassigned_ = 0;
};

}  // namespace

int run_can_decode(const CanDecodeOptions& options, std::istream& in, const std::string& name, std::ostream& out,
                   std::ostream& err) {
  std::unique_ptr<Decoder> decoder;
  try {
    if (!(options.timeout_s > 0) || options.timeout_s > 3600) throw std::invalid_argument("--timeout must be in (0, 3600] s");
    decoder = std::make_unique<Decoder>(options);
  } catch (const std::invalid_argument& e) {
    err << "gimbal can decode: " << e.what() << '\n';
    return 2;
  }
  long line_no = 0, bad = 0, error_frames = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.find_first_not_of(" \t") == std::string::npos) continue;
    LogFrame lf;
    try {
      lf = parse_line(line);
    } catch (const std::invalid_argument& e) {
      err << name << ':' << line_no << ": " << e.what() << '\n';
      ++bad;
      continue;
    }
    if (lf.error_frame) {
      ++error_frames;
      continue;
    }
    decoder->frame(lf, out);
    if (!out) break;  // the output failed: reported below, nothing more to write
  }
  if (!output_written(out, err, "can decode")) return 2;
  if (in.bad()) {
    err << "gimbal can decode: " << name << ": read error after line " << line_no << '\n';
    return 2;
  }
  decoder->summary(err, name, line_no, bad, error_frames);
  return bad > 0 ? 1 : 0;
}

void add_can_command(CLI::App& app, CommandRun& run) {
  auto options = std::make_shared<CanDecodeOptions>();
  CLI::App* can = app.add_subcommand("can", "CAN bus tools");
  can->require_subcommand(1);
  CLI::App* decode = can->add_subcommand("decode", "Decode a candump log (candump -l) into JSON lines");
  decode->add_option("log", options->log, "candump log file ('-': stdin)")->required()->type_name("FILE.log");
  decode->add_option("--mit", options->mit, "an MIT-mode motor on standard IDs (repeatable)")
      ->type_name("ID[@MASTER]=MODEL");
  decode->add_flag("--gm6020", options->gm6020, "decode DJI GM6020 commands and feedback");
  decode->add_option("--odrive", options->odrive, "decode ODrive CANSimple nodes")->type_name("all|N,N,...");
  decode->add_option("--timeout", options->timeout_s, "DroneCAN transfer timeout [s]")
      ->capture_default_str()
      ->type_name("SECONDS");
  decode->footer(kHelpFooter);
  decode->callback([options, &run] {
    run = [options] {
      if (options->log == "-") return run_can_decode(*options, std::cin, "<stdin>", std::cout, std::cerr);
      std::ifstream in(options->log, std::ios::binary);
      if (!in) {
        std::cerr << "gimbal can decode: " << options->log << ": cannot open the log\n";
        return 2;
      }
      return run_can_decode(*options, in, options->log, std::cout, std::cerr);
    };
  });
  add_can_check_command(*can, run);
}

}  // namespace gimbal::cli
