// `gimbal emulate` (emulate_command.hpp): the emulated devices of a gimbal.toml (or, without
// --config, a built-in fallback: per joint the driver type of --drivers with fixed IDs, MIT
// Damiao DM4310-24V id i, master 0x10 + i; GM6020 id i, voltage mode; ODrive node i - 1; the
// DroneCAN IMU on node 10) on the in-process loopback in simulated time, or on a SocketCAN
// interface in real time (absolute deadlines, hal/linux PeriodicTimer). The summary scores the
// plant's truth: the camera's world orientation against the one it had when scoring started.
#include "emulate_command.hpp"

#include "output.hpp"

#include "hal/lockstep.hpp"
#include "hal/loopback_bus.hpp"
#include "host/can_config.hpp"
#include "sil/plant_setup.hpp"
#include "sil/runner.hpp"
#include "sim/emulated/gimbal.hpp"
#ifdef GIMBAL_HAVE_SOCKETCAN
#include "hal/linux/realtime.hpp"
#include "hal/socketcan/socketcan_bus.hpp"

#include <csignal>
#endif

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>

namespace gimbal::cli {
namespace {

using Config = hal::can::SystemConfig<double, 3>;

constexpr double kMaxDurationS = 3600;        // --duration, --lockstep-timeout [s]
constexpr double kMinStepMs = 0.001, kMaxStepMs = 1000;
constexpr double kMaxLatencyUs = 1e6;         // 1 s
constexpr double kMaxReplyUs = 1e5;           // as gimbal sim --reply-us

Config builtin_config(const EmulateOptions& o) {
  Config c;
  c.bus.fd = o.fd;
  for (std::size_t i = 0; i < 3; ++i) {
    auto& j = c.joints[i];
    const std::string& d = o.drivers[i];
    j.type = d == "gm6020" ? hal::can::DriverType::gm6020 : d == "odrive" ? hal::can::DriverType::odrive : hal::can::DriverType::mit;
    j.mit_id = static_cast<std::uint16_t>(i + 1);
    j.mit_master_id = static_cast<std::uint16_t>(0x11 + i);
    j.mit_variant = protocols::mit::Variant::damiao;
    j.gm6020_id = static_cast<std::uint8_t>(i + 1);
    j.odrive_node = static_cast<std::uint8_t>(i);
  }
  return c;
}

/// One candump -l line: (SECONDS.MICROSECONDS) IFACE ID#DATA, ID##FLAGSDATA (FD), ID#R (remote).
std::string candump_line(const hal::CanFrame& f, hal::TimeNs t, const std::string& iface) {
  char head[64];
  std::snprintf(head, sizeof head, "(%lld.%06lld) %s ", static_cast<long long>(t / 1'000'000'000),
                static_cast<long long>((t / 1000) % 1'000'000), iface.c_str());
  std::ostringstream s;
  s << head << std::uppercase << std::hex << std::setfill('0') << std::setw(f.extended ? 8 : 3) << f.id << '#';
  if (f.rtr) {
    s << 'R';
    if (f.len > 0) s << int(f.len);
    return s.str();
  }
  if (f.fd) s << "#0";
  for (std::size_t i = 0; i < f.len; ++i) s << std::setw(2) << int(f.data[i]);
  return s.str();
}

}  // namespace

void add_emulate_command(CLI::App& app, CommandRun& run) {
  auto opt = std::make_shared<EmulateOptions>();
  CLI::App* sub = app.add_subcommand(
      "emulate", "Emulate the gimbal's CAN devices (drives, DroneCAN IMU) on a bus, driven by a scenario's plant");
  sub->add_option("--bus", opt->bus, "'loopback' (in-process, simulated time), or a SocketCAN interface (real time)")
      ->capture_default_str();
  sub->add_option("--can", opt->bus, "SocketCAN interface (e.g. vcan0): the same as --bus IFACE");
  sub->add_option("--config", opt->config, "gimbal.toml (docs/configuration.md): the drives and the IMU to emulate "
                                           "(without it: the built-in configuration of --drivers and --fd)")
      ->check(CLI::ExistingFile);
  sub->add_flag("--json", opt->json, "Print the summary as one JSON object");
  sub->add_option("--scenario", opt->scenario, "Scenario file (TOML, docs/scenarios.md): the plant")
      ->required()
      ->check(CLI::ExistingFile);
  // The numbers are checked by run_emulate (exit status 2; CLI11's number checks let NaN through).
  sub->add_option("--duration", opt->duration, "Plant seconds to run, at most 3600 (default: the scenario's start-up + duration)")
      ->each([opt](const std::string&) { opt->duration_given = true; });
  sub->add_option("--step-ms", opt->step_ms, "Emulation step [ms], 0.001 to 1000 (default 0.125 on the loopback, 0.25 on SocketCAN)")
      ->each([opt](const std::string&) { opt->step_given = true; });
  sub->add_option("--latency-us", opt->latency_us, "Delay of every frame the devices send [us], 0 to 1e6 (reply delay + wire time)")
      ->capture_default_str();
  sub->add_option("--drivers", opt->drivers, "Driver of joints 1, 2, 3: mit, gm6020 or odrive")
      ->expected(3)
      ->delimiter(',')
      ->check(CLI::IsMember({"mit", "gm6020", "odrive"}))
      ->capture_default_str()
      ->each([opt](const std::string&) { opt->drivers_given = true; });
  sub->add_flag("--fd", opt->fd, "Built-in configuration: CAN FD bus (RawIMU in one frame)")
      ->each([opt](const std::string&) { opt->fd_given = true; });
  sub->add_flag("--lockstep", opt->lockstep,
                "SocketCAN: advance the plant one control period per answered sync of `gimbal-fw --lockstep` "
                "(simulated time; a test harness, never with real devices)");
  sub->add_option("--lockstep-timeout", opt->lockstep_timeout_s,
                  "With --lockstep: give up after this many wall seconds (up to 3600) without an answer")
      ->capture_default_str();
  sub->add_option("--reply-us", opt->reply_us, "With --lockstep: when in the period the MIT replies leave [us], 0 to 1e5")
      ->capture_default_str();
  sub->add_option("--candump", opt->candump, "Write every frame on the bus into a candump -l log ('gimbal can decode' reads it)");
  sub->callback([opt, &run]() { run = [opt]() { return run_emulate(*opt, std::cout, std::cerr); }; });
}

namespace {

using Plant = sim::PlantSimulation<double, 3>;
using Emu = sim::emulated::EmulatedGimbal<double, 3>;

/// The plant-truth score of `gimbal emulate` (and the CAN SIL's can.hold_error_deg): at the
/// control ticks the CAN SIL scores, k period_ns for round(start_s x rate) <= k <
/// round(end_s x rate) with period_ns = round(1e9 / rate) (at 333 Hz the tick at 2.999999997 s
/// is the first of a 3 s start), the angle between the camera's true world orientation and the
/// one it had at the first (lock mode holds that orientation).
class HoldScore {
 public:
  HoldScore(double start_s, double end_s, double rate_hz)
      : period_ns_(std::max<hal::TimeNs>(1, hal::TimeNs(std::llround(1e9 / rate_hz)))),
        end_ns_(hal::TimeNs(std::llround(end_s * rate_hz)) * period_ns_),
        next_ns_(hal::TimeNs(std::llround(start_s * rate_hz)) * period_ns_) {}
  /// After every plant step: one sample per scoring instant passed (the current state).
  void sample(const Plant& plant) {
    const hal::TimeNs t = plant.now_ns();
    if (t < next_ns_ || next_ns_ >= end_ns_) return;
    const Mat3<double> Rt = plant.tool_pose_world().R;
    if (!started_) {
      R0_ = Rt;
      started_ = true;
    }
    const double e = so3::log<double>(Mat3<double>(Rt.transpose() * R0_)).norm() * 180.0 / 3.14159265358979323846;
    while (next_ns_ <= t && next_ns_ < end_ns_) {
      errors_.push_back(e);
      next_ns_ += period_ns_;
    }
  }
  std::size_t samples() const { return errors_.size(); }
  sil::Stats stats() const {
    std::vector<double> v = errors_;
    return sil::stats_of(v);
  }

 private:
  hal::TimeNs period_ns_, end_ns_, next_ns_;
  bool started_ = false;
  Mat3<double> R0_ = Mat3<double>::Identity();
  std::vector<double> errors_;
};

nlohmann::json stats_json(const sil::Stats& s) { return {{"rms", s.rms}, {"p99", s.p99}, {"max", s.max}}; }

struct RunInfo {
  double plant_seconds = 0, wall_seconds = 0, step_ms = 0;
  bool realtime = false;
  std::string stopped_by = "duration";
  std::uint64_t frames = 0;  ///< loopback: frames the monitor saw
  hal::BusCounters bus{};
  bool have_bus = false;
  std::uint64_t missed_deadlines = 0;
  double lateness_p99_us = 0, lateness_max_us = 0;
  bool lockstep = false;
  std::uint64_t periods = 0, resent_syncs = 0, stale_syncs = 0;
  hal::lockstep::PortCounters port{};
};

int report(const EmulateOptions& o, const sil::Scenario& sc, const Config& config, const std::string& config_name,
           const Emu& emu, const HoldScore& score, const RunInfo& info, std::ostream& out, std::ostream& err) {
  const sil::Stats hs = score.stats();
  if (o.json) {
    nlohmann::json j;
    j["scenario"] = sc.name;
    j["bus"] = o.bus;
    j["config"] = config_name;
    j["fd"] = config.bus.fd;
    j["realtime"] = info.realtime;
    j["step_ms"] = info.step_ms;
    j["plant_s"] = info.plant_seconds;
    j["wall_s"] = info.wall_seconds;
    j["stopped_by"] = info.stopped_by;
    j["scoring_from_s"] = sc.startup;
    j["scored_samples"] = score.samples();
    j["hold_error_deg"] = stats_json(hs);
    nlohmann::json joints = nlohmann::json::array();
    for (int i = 0; i < 3; ++i) {
      const auto& c = emu.device_counters(i);
      joints.push_back({{"driver", hal::can::driver_type_name(config.joints[std::size_t(i)].type)},
                        {"sent", c.tx_frames},
                        {"refused_by_bus", c.tx_failed},
                        {"received", c.rx.accepted},
                        {"rejected", c.rx.total_rejected()},
                        {"timeouts", c.timeouts}});
    }
    j["joints"] = joints;
    j["imu"] = {{"node", int(config.imu.node_id)},
                {"raw_imu_transfers", emu.imu().raw_imu_transfers()},
                {"node_status_transfers", emu.imu().node_status_transfers()},
                {"frames", emu.imu().counters().tx_frames},
                {"refused_by_bus", emu.imu().counters().tx_failed}};
    j["emulator"] = {{"rx_frames", emu.counters().rx_frames},
                     {"unclaimed", emu.counters().unclaimed},
                     {"unreachable", emu.counters().unreachable}};
    if (emu.delay_line().latency_ns() > 0)
      // --latency-us: a device's send into a full line counts in its refused_by_bus; these are
      // the frames the bus refused when their time came, and those still held at the end.
      j["delay_line"] = {{"refused_by_bus_when_due", emu.delay_line().refused()}, {"held_at_end", emu.delay_line().held()}};
    if (info.have_bus)
      j["socket"] = {{"tx_frames", info.bus.tx_frames},
                     {"tx_dropped", info.bus.tx_dropped},
                     {"rx_frames", info.bus.rx_frames},
                     {"rx_dropped", info.bus.rx_dropped},
                     {"error_frames", info.bus.error_frames}};
    else
      j["frames_on_bus"] = info.frames;
    if (info.lockstep)
      j["lockstep"] = {{"periods", info.periods},
                       {"syncs_sent", info.port.syncs_sent},
                       {"syncs_received", info.port.syncs_received},
                       {"resent_syncs", info.resent_syncs},
                       {"stale_syncs", info.stale_syncs},
                       {"frames_held", info.port.held},
                       {"frames_dropped", info.port.dropped},
                       {"bad_syncs", info.port.bad_syncs},
                       {"stamps_sent", info.port.stamps_sent}};
    if (info.realtime)
      j["timer"] = {{"missed_deadlines", info.missed_deadlines},
                    {"lateness_p99_us", info.lateness_p99_us},
                    {"lateness_max_us", info.lateness_max_us}};
    out << j.dump() << '\n';
    return output_written(out, err, "emulate") ? 0 : 3;
  }
  out << "emulated " << info.plant_seconds << " s of " << sc.name << " on " << o.bus << (config.bus.fd ? " (CAN FD)" : "")
      << (info.realtime ? " in real time" : "") << (info.lockstep ? " in lockstep" : "") << " with " << config_name;
  if (info.stopped_by != "duration") out << " (stopped by " << info.stopped_by << ")";
  if (info.have_bus) out << ": sent " << info.bus.tx_frames << " frames, received " << info.bus.rx_frames << " (dropped " << info.bus.rx_dropped << ")\n";
  else out << ": " << info.frames << " frames\n";
  for (int i = 0; i < 3; ++i) {
    const auto& c = emu.device_counters(i);
    out << "  joint " << i + 1 << "  " << std::left << std::setw(7) << hal::can::driver_type_name(config.joints[std::size_t(i)].type)
        << std::right << " sent " << c.tx_frames << ", refused by the bus " << c.tx_failed << ", received " << c.rx.accepted
        << ", rejected " << c.rx.total_rejected() << ", timeouts " << c.timeouts << '\n';
  }
  const auto& ic = emu.imu().counters();
  out << "  imu     node " << int(config.imu.node_id) << ": RawIMU " << emu.imu().raw_imu_transfers() << " transfers, NodeStatus "
      << emu.imu().node_status_transfers() << ", " << ic.tx_frames << " frames, refused by the bus " << ic.tx_failed << '\n';
  if (emu.delay_line().latency_ns() > 0)
    out << "  delay   refused by the bus when due " << emu.delay_line().refused() << ", held at the end "
        << emu.delay_line().held() << '\n';
  out << "  bus     received " << emu.counters().rx_frames << ", unclaimed " << emu.counters().unclaimed << '\n';
  if (info.lockstep)
    out << "  lockstep " << info.periods << " periods, syncs sent " << info.port.syncs_sent << " (resent " << info.resent_syncs
        << "), answered " << info.port.syncs_received << ", frames held " << info.port.held << ", dropped "
        << info.port.dropped << '\n';
  if (info.realtime)
    out << "  timer   step " << info.step_ms << " ms, missed deadlines " << info.missed_deadlines << ", lateness p99 "
        << info.lateness_p99_us << " us, max " << info.lateness_max_us << " us; " << info.wall_seconds << " s wall\n";
  if (score.samples() > 0)
    out << "  camera vs held from t = " << sc.startup << " s (plant truth) [deg]: rms " << std::fixed << std::setprecision(5) << hs.rms
        << ", p99 " << hs.p99 << ", max " << hs.max << std::defaultfloat << " over " << score.samples() << " samples\n";
  else
    out << "  camera vs held: not scored (the run ended before t = " << sc.startup << " s)\n";
  return output_written(out, err, "emulate") ? 0 : 3;
}

#ifdef GIMBAL_HAVE_SOCKETCAN
/// --lockstep (hal/lockstep.hpp): the plant moves one control period per sync the firmware
/// answers, in the order of the in-process CAN SIL (sil/runner.cpp, CanStack): the firmware's
/// frames of tick t are taken, the plant goes to t + reply (the MIT replies leave), then to
/// t + dt (RawIMU), and sync(t + dt) asks for the next tick. An unanswered sync is sent again
/// every 100 ms (the firmware may not be up yet); sync(-1) tells the firmware the run is over.
/// The devices' frames go out behind stamp frames with their plant send times.
int run_lockstep(const EmulateOptions& o, const sil::Scenario& sc, const Config& config, const std::string& config_name,
                 Plant& plant, hal::CanBus& bus, const sim::emulated::GimbalOptions<double>& go, hal::TimeNs end,
                 double control_hz, HoldScore& score, RunInfo& info, std::ostream& out, std::ostream& err) {
  auto port = std::make_unique<hal::lockstep::Port<4096>>(bus, hal::lockstep::kFirmwareSyncId, hal::lockstep::kEmulatorSyncId);
  port->stamp_sends(&plant.clock());  // each frame carries its send time, as on the in-process loopback
  Emu emu(config, plant, *port, go);
  info.lockstep = true;
  const auto dt = hal::TimeNs(std::llround(1e9 / control_hz));
  const auto reply = hal::TimeNs(std::llround(o.reply_us * 1e3));
  const auto timeout = hal::TimeNs(std::llround(o.lockstep_timeout_s * 1e9));
  constexpr hal::TimeNs kResend = 100'000'000;
  const hal::TimeNs t0 = hal::posix::monotonic_now_ns();
  hal::TimeNs asked = plant.now_ns();
  port->send_sync(asked);
  hal::TimeNs sent_at = t0, heard_at = t0;
  int rc = 0;
  while (plant.now_ns() < end) {
    if (hal::posix::ShutdownSignal::requested()) {
      info.stopped_by = hal::posix::ShutdownSignal::signal_number() == SIGTERM ? "SIGTERM" : "SIGINT";
      break;
    }
    hal::TimeNs t = 0;
    const hal::lockstep::Pumped p = port->pump(10'000'000, t);
    const hal::TimeNs wall = hal::posix::monotonic_now_ns();
    if (p == hal::lockstep::Pumped::sync && t == asked) {
      heard_at = wall;
      port->release(asked);
      emu.step_period(asked, std::min(dt, end - asked), reply);
      score.sample(plant);
      ++info.periods;
      asked = plant.now_ns();
      if (asked >= end) break;
      port->send_sync(asked);
      sent_at = wall;
      continue;
    }
    if (p == hal::lockstep::Pumped::sync) ++info.stale_syncs;
    if (wall - heard_at > timeout) {
      info.stopped_by = "firmware_quiet";
      err << "gimbal emulate: --lockstep: no answer from the firmware for " << o.lockstep_timeout_s << " s at t = "
          << double(asked) * 1e-9 << " s\n";
      rc = 5;
      break;
    }
    if (wall - sent_at > kResend) {
      port->send_sync(asked);
      ++info.resent_syncs;
      sent_at = wall;
    }
  }
  port->send_sync(-1);
  info.wall_seconds = double(hal::posix::monotonic_now_ns() - t0) * 1e-9;
  info.plant_seconds = double(plant.now_ns()) * 1e-9;
  info.bus = bus.counters();
  info.have_bus = true;
  info.port = port->port_counters();
  const int r = report(o, sc, config, config_name, emu, score, info, out, err);
  return rc != 0 ? rc : r;
}
#endif

}  // namespace

int run_emulate(const EmulateOptions& o, std::ostream& out, std::ostream& err) {
  // Every number in its range (NaN in none): an absurd step or duration would never end, and
  // the nanosecond conversions below must not overflow.
  const auto bad_number = [&](const char* option, double v, const char* range) {
    err << "gimbal emulate: " << option << " must be " << range << " (got " << v << ")\n";
    return 2;
  };
  if (o.duration_given && !(o.duration > 0 && o.duration <= kMaxDurationS))
    return bad_number("--duration", o.duration, "in (0, 3600] s");
  if (o.step_given && !(o.step_ms >= kMinStepMs && o.step_ms <= kMaxStepMs))
    return bad_number("--step-ms", o.step_ms, "in [0.001, 1000] ms");
  if (!(o.latency_us >= 0 && o.latency_us <= kMaxLatencyUs))
    return bad_number("--latency-us", o.latency_us, "in [0, 1e6] us");
  if (!(o.lockstep_timeout_s > 0 && o.lockstep_timeout_s <= kMaxDurationS))
    return bad_number("--lockstep-timeout", o.lockstep_timeout_s, "in (0, 3600] s");
  if (!(o.reply_us >= 0 && o.reply_us <= kMaxReplyUs)) return bad_number("--reply-us", o.reply_us, "in [0, 1e5] us");
  if (o.bus.empty()) {
    err << "gimbal emulate: --bus / --can needs an interface name or 'loopback'\n";
    return 2;
  }
  const bool loopback = o.bus == "loopback";
#ifndef GIMBAL_HAVE_SOCKETCAN
  if (!loopback) {
    err << "gimbal emulate: --can " << o.bus << ": this build has no SocketCAN backend (Linux only); use --bus loopback\n";
    return 2;
  }
#endif
  if (o.drivers.size() != 3) {
    err << "gimbal emulate: --drivers takes 3 values (one per joint)\n";
    return 2;
  }
  if (!o.config.empty() && (o.drivers_given || o.fd_given)) {
    err << "gimbal emulate: --drivers and --fd describe the built-in configuration; with --config the file says it\n";
    return 2;
  }
  if (o.lockstep && loopback) {
    err << "gimbal emulate: --lockstep pairs with gimbal-fw on a SocketCAN interface; on the loopback use `gimbal sim --can-config`\n";
    return 2;
  }
  if (!loopback && !o.candump.empty()) {
    err << "gimbal emulate: --candump logs the loopback bus; on " << o.bus << " run `candump -l " << o.bus << "` beside it\n";
    return 2;
  }
  sil::Scenario sc;
  sil::ScenarioPlant<double, 3> built;
  Config config;
  std::string config_name = "the built-in configuration";
  try {
    sc = sil::load_scenario(o.scenario);
    const host::UrdfChain chain = host::load_urdf_file(sc.model, sc.tool);
    if (chain.joints() != 3) {
      err << "gimbal emulate: model " << sc.model << " has " << chain.joints() << " moving joints; emulation runs 3-axis gimbals\n";
      return 2;
    }
    if (!o.config.empty()) {
      config = host::load_system_config<double, 3>(o.config);
      config_name = o.config;
    } else {
      config = builtin_config(o);
    }
    built = sil::make_scenario_plant<double, 3>(sc, chain);
  } catch (const std::exception& e) {
    err << "gimbal emulate: " << e.what() << '\n';
    return 2;
  }
  for (const std::string& w : sil::can_warnings(sc, config.imu.enabled ? config.imu.rate_hz : 0.0))
    err << "gimbal emulate: warning: " << sc.file << ": " << w << '\n';
  std::ofstream log;
  if (!o.candump.empty()) {
    log.open(o.candump);
    if (!log) {
      err << "gimbal emulate: cannot write " << o.candump << '\n';
      return 3;
    }
  }
  Plant& plant = *built.plant;
  sim::emulated::GimbalOptions<double> go;
  go.latency_ns = hal::TimeNs(std::llround(o.latency_us * 1e3));
  if (config.imu.rate_hz > 0) go.imu.rate_hz = config.imu.rate_hz;

  const double seconds = o.duration_given ? o.duration : sc.startup + sc.duration;
  const auto end = hal::TimeNs(std::llround(seconds * 1e9));
  const double step_ms = o.step_given ? o.step_ms : (loopback ? 0.125 : 0.25);
  const auto step = std::max<hal::TimeNs>(1, hal::TimeNs(std::llround(step_ms * 1e6)));
  const double control_hz = config.control_rate_hz > 0 ? config.control_rate_hz : sc.control_hz;
  HoldScore score(sc.startup, seconds, control_hz);
  RunInfo info;
  info.step_ms = step_ms;

  if (loopback) {
    auto net = std::make_unique<hal::LoopbackNetwork<2, 4096>>(&plant.clock());
    auto* emu_node = net->attach(config.bus.fd);
    auto* monitor = net->attach(config.bus.fd);
    Emu emu(config, plant, *emu_node, go);
    for (hal::TimeNs t = 0; t < end;) {
      t = std::min(end, t + step);
      emu.step(t);
      score.sample(plant);
      hal::ReceivedFrame rf;
      while (monitor->receive(rf, 0) == hal::BusStatus::ok) {
        ++info.frames;
        if (log.is_open()) log << candump_line(rf.frame, rf.timestamp_ns, o.bus) << '\n';
      }
    }
    if (log.is_open() && !log.flush()) {
      err << "gimbal emulate: cannot write " << o.candump << '\n';
      return 3;
    }
    info.plant_seconds = double(plant.now_ns()) * 1e-9;
    return report(o, sc, config, config_name, emu, score, info, out, err);
  }

#ifdef GIMBAL_HAVE_SOCKETCAN
  hal::SocketCanBus::Opened opened = hal::SocketCanBus::open(o.bus.c_str(), config.bus.fd);
  if (!opened) {
    err << "gimbal emulate: " << opened.error << '\n';
    return 4;
  }
  hal::posix::ShutdownSignal::install();
  if (o.lockstep) return run_lockstep(o, sc, config, config_name, plant, *opened.bus, go, end, control_hz, score, info, out, err);
  Emu emu(config, plant, *opened.bus, go);
  info.realtime = true;
  // Plant time follows the monotonic clock from here, in whole steps on absolute deadlines: a
  // late wake-up advances the plant by every step it missed (in sub-steps as always).
  hal::posix::PeriodicTimer timer(step);
  const hal::TimeNs t0 = hal::posix::monotonic_now_ns();
  while (plant.now_ns() < end) {
    if (hal::posix::ShutdownSignal::requested()) {
      info.stopped_by = hal::posix::ShutdownSignal::signal_number() == SIGTERM ? "SIGTERM" : "SIGINT";
      break;
    }
    timer.wait_next();
    const hal::TimeNs elapsed = hal::posix::monotonic_now_ns() - t0;
    emu.step(std::min(end, elapsed - elapsed % step));
    score.sample(plant);
  }
  info.wall_seconds = double(hal::posix::monotonic_now_ns() - t0) * 1e-9;
  info.plant_seconds = double(plant.now_ns()) * 1e-9;
  info.bus = opened.bus->counters();
  info.have_bus = true;
  info.missed_deadlines = timer.missed_deadlines();
  info.lateness_p99_us = double(timer.lateness().percentile(0.99)) * 1e-3;
  info.lateness_max_us = double(timer.lateness().max()) * 1e-3;
  return report(o, sc, config, config_name, emu, score, info, out, err);
#else
  return 2;
#endif
}

}  // namespace gimbal::cli
