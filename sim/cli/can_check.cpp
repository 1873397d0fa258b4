// `gimbal can check gimbal.toml [--json]`: the configuration's summary, its bus load per
// device and message (worst-case bit stuffing), warnings and errors (docs/cli.md).
#include "can_check.hpp"
#include "output.hpp"

#include "host/can_config.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

namespace gimbal::cli {
namespace {

using ojson = nlohmann::ordered_json;
using host::CanCheck;
using host::CanConfig;
using hal::can::DriverType;

const char* const kFooter = R"(Reads gimbal.toml (schema: docs/configuration.md), checks every key, the IDs of every device
on the bus against each other, the timeouts against the feedback rates, and the bus load with
worst-case bit stuffing (above 70 %: warning, above 100 %: error).
Output: the summary and the bus-load table on stdout, warnings and errors on stderr
(FILE:LINE: key: reason); --json: one JSON object on stdout instead.
Exit status: 0 valid, 1 valid with warnings, 2 errors (or the file cannot be read).)";

std::string hex(std::uint32_t id) {
  char b[12];
  std::snprintf(b, sizeof b, "0x%03X", id);
  return b;
}

double percent(double fraction) { return std::round(fraction * 1e4) / 100; }  // 2 decimals

const char* verdict_name(host::LoadVerdict v) {
  switch (v) {
    case host::LoadVerdict::ok: return "ok";
    case host::LoadVerdict::warning: return "warning";
    case host::LoadVerdict::overload: return "overload";
  }
  return "?";
}

std::string iface(const hal::can::BusConfig& b) { return std::string(b.interface.data()); }

ojson rotation_json(const std::array<double, 9>& r) {
  ojson rows = ojson::array();
  for (int i = 0; i < 3; ++i) rows.push_back({r[std::size_t(3 * i)], r[std::size_t(3 * i + 1)], r[std::size_t(3 * i + 2)]});
  return rows;
}

std::string joint_summary(const CanConfig& c, std::size_t i) {
  const auto& j = c.joints[i];
  std::ostringstream s;
  s << driver_type_name(j.type);
  switch (j.type) {
    case DriverType::mit:
      s << " id " << hex(j.mit_id) << " reply " << hex(j.mit_master_id) << ' '
        << (j.mit_variant == protocols::mit::Variant::damiao ? "damiao" : j.mit_variant == protocols::mit::Variant::cubemars ? "cubemars" : "ben_katz")
        << ' ' << c.joint_motors[i] << " (P " << j.mit_limits.p_max << " V " << j.mit_limits.v_max << " T " << j.mit_limits.t_max << ")";
      break;
    case DriverType::gm6020:
      s << " id " << int(j.gm6020_id) << " (feedback " << hex(0x204u + j.gm6020_id) << ") "
        << (j.gm6020_mode == hal::can::Gm6020Mode::current ? "current" : "voltage") << " mode";
      break;
    case DriverType::odrive:
      s << " node " << int(j.odrive_node) << " (IDs " << hex(std::uint32_t(j.odrive_node) << 5) << ".."
        << hex(std::uint32_t(j.odrive_node) << 5 | 0x1F) << "), encoder " << j.odrive_encoder_rate_hz << " Hz";
      break;
  }
  s << ", direction " << (j.direction > 0 ? "+1" : "-1") << ", zero " << j.zero_offset * 180 / 3.14159265358979323846
    << " deg, gear " << j.gear_ratio << ", max " << j.max_torque << " N m, timeout " << double(j.timeout_ns) * 1e-6 << " ms";
  return s.str();
}

ojson to_json(const CanCheck& r) {
  ojson j;
  j["file"] = r.config.file.empty() ? ojson(nullptr) : ojson(r.config.file);
  j["valid"] = r.errors.empty();
  j["verdict"] = r.errors.empty() ? (r.config.warnings.empty() ? "ok" : "warnings") : "errors";
  if (r.parsed) {
    const CanConfig& c = r.config;
    j["name"] = c.name;
    j["model"] = c.model.empty() ? ojson(nullptr) : ojson(c.model);
    j["control_rate_hz"] = c.control_rate_hz;
    j["bus"] = {{"interface", iface(c.bus)},          {"bitrate", c.bus.bitrate},
                {"fd", c.bus.fd},                     {"data_bitrate", c.bus.data_bitrate},
                {"node_id", c.bus.node_id},           {"status_rate_hz", c.status_rate_hz},
                {"node_status_rate_hz", c.node_status_rate_hz}};
    ojson joints = ojson::array();
    for (std::size_t i = 0; i < c.joints.size(); ++i) {
      const auto& d = c.joints[i];
      ojson o = {{"name", c.joint_names[i]}, {"driver", driver_type_name(d.type)}};
      if (d.type == DriverType::mit) {
        o["id"] = d.mit_id;
        o["master_id"] = d.mit_master_id;
        o["motor"] = c.joint_motors[i];
        o["limits"] = {{"p_max", d.mit_limits.p_max}, {"v_max", d.mit_limits.v_max}, {"t_max", d.mit_limits.t_max},
                       {"kp_max", d.mit_limits.kp_max}, {"kd_max", d.mit_limits.kd_max}};
      } else if (d.type == DriverType::gm6020) {
        o["id"] = d.gm6020_id;
        o["mode"] = d.gm6020_mode == hal::can::Gm6020Mode::current ? "current" : "voltage";
      } else {
        o["node"] = d.odrive_node;
        o["encoder_rate_hz"] = d.odrive_encoder_rate_hz;
        o["heartbeat_rate_hz"] = d.odrive_heartbeat_rate_hz;
      }
      o["direction"] = int(d.direction);
      o["zero_offset_rad"] = d.zero_offset;
      o["gear_ratio"] = d.gear_ratio;
      o["torque_constant"] = d.torque_constant;
      o["max_torque"] = d.max_torque;
      o["timeout_ms"] = double(d.timeout_ns) * 1e-6;
      joints.push_back(o);
    }
    j["joints"] = joints;
    if (c.imu.enabled)
      j["imu"] = {{"node_id", c.imu.node_id},        {"rate_hz", c.imu.rate_hz}, {"fd", c.imu.fd},
                  {"covariance_len", c.imu.covariance_len}, {"timeout_ms", double(c.imu.timeout_ns) * 1e-6},
                  {"rotation", rotation_json(c.imu.rotation)}};
    else
      j["imu"] = nullptr;
    ojson sources = ojson::array();
    for (std::size_t k = 0; k < c.commands.source_count; ++k) sources.push_back(c.commands.sources[k]);
    j["commands"] = {{"enabled", c.commands.enabled}, {"gimbal_id", c.commands.gimbal_id}, {"sources", sources},
                     {"max_rate_hz", c.command_rate_hz},
                     {"frame", c.commands.frame == hal::can::CommandFrame::flu ? "flu" : "frd"}};
    ojson others = ojson::array();
    for (const auto& o : c.other_devices) others.push_back({{"name", o.name}, {"type", o.type}, {"ids", o.ids}});
    j["other_devices"] = others;
    ojson items = ojson::array();
    ojson devices = ojson::array();
    std::vector<std::string> seen;
    for (const auto& it : r.load.items) {
      items.push_back({{"device", it.device},
                       {"message", it.message},
                       {"extended", it.extended},
                       {"fd", it.fd},
                       {"frames", it.frames},
                       {"bytes", it.bytes},
                       {"rate_hz", it.rate_hz},
                       {"bits", it.bits},
                       {"load_percent", percent(it.fraction)}});
      if (std::find(seen.begin(), seen.end(), it.device) == seen.end()) {
        seen.push_back(it.device);
        devices.push_back({{"device", it.device}, {"load_percent", percent(r.load.device_fraction(it.device))}});
      }
    }
    j["bus_load"] = {{"items", items},
                     {"devices", devices},
                     {"frames_per_s", r.load.frames_per_s},
                     {"load_percent", percent(r.load.fraction)},
                     {"verdict", verdict_name(r.load.verdict)}};
  }
  j["warnings"] = r.config.warnings;
  j["errors"] = r.errors;
  return j;
}

void print_text(const CanCheck& r, std::ostream& out) {
  const CanConfig& c = r.config;
  out << c.file << ": \"" << c.name << "\", " << c.joints.size() << " joint(s), control " << c.control_rate_hz << " Hz\n";
  out << "  bus       " << iface(c.bus) << ", " << c.bus.bitrate << " bit/s";
  if (c.bus.fd) out << " CAN FD, data " << c.bus.data_bitrate << " bit/s";
  else out << " classic";
  out << ", our node " << int(c.bus.node_id) << "\n";
  if (!c.model.empty()) out << "  model     " << c.model << "\n";
  for (std::size_t i = 0; i < c.joints.size(); ++i)
    out << "  joint[" << i << "]  " << c.joint_names[i] << ": " << joint_summary(c, i) << "\n";
  if (c.imu.enabled) {
    out << "  imu       node " << int(c.imu.node_id) << ", RawIMU " << c.imu.rate_hz << " Hz" << (c.imu.fd ? " CAN FD" : " classic")
        << ", timeout " << double(c.imu.timeout_ns) * 1e-6 << " ms, rotation [";
    for (std::size_t k = 0; k < 9; ++k) out << (k == 0 ? "" : k % 3 == 0 ? "; " : ", ") << c.imu.rotation[k];
    out << "]\n";
  } else {
    out << "  imu       none on this bus\n";
  }
  out << "  commands  " << (c.commands.enabled ? "enabled" : "disabled");
  if (c.commands.enabled) {
    out << ", gimbal_id " << int(c.commands.gimbal_id) << ", sources";
    for (std::size_t k = 0; k < c.commands.source_count; ++k) out << ' ' << int(c.commands.sources[k]);
    out << ", at most " << c.command_rate_hz << " Hz, axes "
        << (c.commands.frame == hal::can::CommandFrame::flu ? "flu (x forward, y left, z up)" : "frd (x forward, y right, z down)");
  }
  out << "\n";
  for (std::size_t k = 0; k < c.other_devices.size(); ++k) {
    out << "  other[" << k << "]  " << c.other_devices[k].name << ": " << c.other_devices[k].type << " ids";
    for (const auto id : c.other_devices[k].ids) out << ' ' << id;
    out << "\n";
  }
  out << "bus load (worst-case bit stuffing, " << c.bus.bitrate << " bit/s):\n";
  out << "  " << std::left << std::setw(28) << "device" << std::setw(52) << "message" << std::right << std::setw(9) << "frames/s"
      << std::setw(9) << "bits" << std::setw(9) << "load %" << "\n";
  std::string last;
  for (const auto& it : r.load.items) {
    const std::string dev = it.device == last ? "" : it.device;
    last = it.device;
    out << "  " << std::left << std::setw(28) << dev << std::setw(52) << it.message << std::right << std::setw(9)
        << std::fixed << std::setprecision(0) << it.rate_hz * double(it.frames) << std::setw(9) << it.bits << std::setw(9)
        << std::setprecision(2) << percent(it.fraction) << "\n";
    out.unsetf(std::ios::floatfield);
    out << std::setprecision(6);
  }
  out << "  " << std::left << std::setw(80) << "total" << std::right << std::setw(9) << std::fixed << std::setprecision(0)
      << r.load.frames_per_s << std::setw(9) << "" << std::setw(9) << std::setprecision(2) << percent(r.load.fraction) << "  "
      << verdict_name(r.load.verdict) << "\n";
  out.unsetf(std::ios::floatfield);
  out << std::setprecision(6);
}

}  // namespace

int run_can_check(const CanCheckOptions& options, std::ostream& out, std::ostream& err) {
  const CanCheck r = host::check_can_config_file(options.file);
  if (options.json) {
    ojson j = to_json(r);
    if (!r.parsed) j["file"] = options.file;
    out << j.dump() << '\n';
  } else {
    if (r.parsed) print_text(r, out);
    for (const std::string& w : r.config.warnings) err << "warning: " << w << '\n';
    for (const std::string& e : r.errors) err << "error: " << e << '\n';
    err << "gimbal can check: " << options.file << ": "
        << (r.errors.empty() ? (r.config.warnings.empty() ? std::string("valid")
                                                          : "valid, " + std::to_string(r.config.warnings.size()) + " warning(s)")
                             : std::to_string(r.errors.size()) + " error(s), " + std::to_string(r.config.warnings.size()) +
                                   " warning(s)")
        << '\n';
  }
  if (!output_written(out, err, "can check")) return 2;
  return r.errors.empty() ? (r.config.warnings.empty() ? 0 : 1) : 2;
}

void add_can_check_command(CLI::App& can, CommandRun& run) {
  auto options = std::make_shared<CanCheckOptions>();
  CLI::App* check = can.add_subcommand("check", "Validate a CAN system configuration (gimbal.toml) and its bus load");
  check->add_option("config", options->file, "the configuration file")->required()->type_name("gimbal.toml");
  check->add_flag("--json", options->json, "one JSON object on stdout (summary, bus load, warnings, errors)");
  check->footer(kFooter);
  check->callback([options, &run] { run = [options] { return run_can_check(*options, std::cout, std::cerr); }; });
}

}  // namespace gimbal::cli
