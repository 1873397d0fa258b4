// gimbal-fw: the companion-board runtime (docs/runtime.md).
//
//   gimbal-fw --config gimbal.toml [--duration S] [--json] [--no-realtime] [--trigger imu|timer]
//             [--interface IFACE] [--lockstep [--lockstep-timeout S]]
//
// --lockstep is the test harness's mode (docs/emulation.md, "Lockstep"): ticks at the simulated
// time of `gimbal emulate --lockstep`'s syncs instead of the wall clock; --duration is then in
// simulated seconds. Never on a bus with real devices.
//
// Exit status: 0 after a clean stop (SIGINT, SIGTERM or the duration: zero torque sent, drives
// disabled, summary printed), 1 bad command line, 2 the configuration or the model cannot be
// used, 3 the CAN interface cannot be opened.
#include "runtime.hpp"

#include "hal/socketcan/socketcan_bus.hpp"
#include "host/can_config.hpp"
#include "host/urdf_model.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <iostream>

int main(int argc, char** argv) {
  using namespace gimbal;
  CLI::App app{"gimbal-fw: the gimbal controller on a Linux companion board, CAN via SocketCAN"};
  std::string config_path, trigger, iface;
  double duration = 0;
  bool json = false, no_realtime = false, lockstep = false;
  double lockstep_timeout = 5;
  app.add_option("--config", config_path, "gimbal.toml (docs/configuration.md)")->required();
  // CLI11's ranges let NaN through (every comparison with it is false).
  const CLI::Validator finite(
      [](std::string& s) {
        char* end = nullptr;
        const double v = std::strtod(s.c_str(), &end);
        return end != s.c_str() && std::isfinite(v) ? std::string() : std::string("not a finite number");
      },
      "FINITE");
  app.add_option("--duration", duration, "stop after SECONDS (default: run until SIGINT/SIGTERM)")
      ->check(CLI::Range(0.0, 1e9) & finite);
  app.add_flag("--json", json, "print the summary as one JSON object on stdout");
  app.add_flag("--no-realtime", no_realtime, "do not ask for SCHED_FIFO and locked memory");
  app.add_option("--trigger", trigger, "tick on a timer (default) or on each RawIMU transfer (overrides [runtime].trigger)")
      ->check(CLI::IsMember({"timer", "imu"}));
  app.add_option("--interface", iface, "CAN interface (overrides bus.interface)");
  app.add_flag("--lockstep", lockstep,
               "test harness: tick on the syncs of `gimbal emulate --lockstep` at their simulated time "
               "(--duration in simulated seconds); never with real devices")
      ->excludes("--trigger");
  app.add_option("--lockstep-timeout", lockstep_timeout, "with --lockstep: stop after this many wall seconds without a sync")
      ->check(CLI::PositiveNumber & finite)
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : 1;  // --help: 0; a bad command line: 1
  }

  host::CanConfig config;
  try {
    config = host::load_can_config(config_path);
  } catch (const std::exception& e) {
    std::cerr << "gimbal-fw: " << e.what() << "\n";
    return 2;
  }
  for (const std::string& w : config.warnings) std::cerr << "gimbal-fw: warning: " << w << "\n";
  if (config.model.empty()) {
    std::cerr << "gimbal-fw: " << config_path
              << ": model: is required by gimbal-fw (the URDF of the gimbal, relative to the file)\n";
    return 2;
  }
  if (config.joints.size() != std::size_t(runtime::kJoints)) {
    std::cerr << "gimbal-fw: " << config_path << ": gimbal-fw runs 3 joints, the file has " << config.joints.size()
              << " [[joint]] tables\n";
    return 2;
  }
  Model<double, runtime::kJoints> model;
  try {
    model = host::load_urdf_file(config.model).model<runtime::kJoints>();
  } catch (const std::exception& e) {
    std::cerr << "gimbal-fw: model: " << e.what() << "\n";
    return 2;
  }
  if (!trigger.empty()) config.runtime.trigger = trigger;
  if (!config.imu.enabled) {
    // On Linux the loop's only IMU is a DroneCAN RawIMU on the bus: without one the estimator
    // never calibrates and the loop would stay inactive, silently.
    std::cerr << "gimbal-fw: " << config_path << ": no [imu] table: gimbal-fw takes the camera IMU from the bus "
                 "(a DroneCAN RawIMU node); an IMU on a controller board needs an MCU port (docs/bring-up.md)\n";
    return 2;
  }
  if (app.count("--interface") > 0) {
    if (const std::string why = host::interface_name_problem(iface); !why.empty()) {
      std::cerr << "gimbal-fw: --interface '" << iface << "': " << why << "\n";
      return 1;
    }
    config.bus.interface.fill('\0');
    std::copy(iface.begin(), iface.end(), config.bus.interface.begin());
  }
  runtime::Options options = runtime::options_from(config);
  options.duration_s = duration;

  hal::SocketCanBus::Opened opened = hal::SocketCanBus::open(config.bus.interface.data(), config.bus.fd);
  if (!opened) {
    std::cerr << "gimbal-fw: " << opened.error << "\n"
              << "gimbal-fw: bring the interface up first (ip link set " << config.bus.interface.data()
              << " up type can bitrate " << config.bus.bitrate
              << (config.bus.fd ? " dbitrate " + std::to_string(config.bus.data_bitrate) + " fd on" : std::string())
              << " restart-ms 100); on a machine whose kernel has no CAN, run under User-Mode Linux as the tests do "
                 "(tests/vcan/run_in_uml.sh, docs/can.md)\n";
    return 3;
  }
  hal::posix::MonotonicClock monotonic;
  hal::lockstep::Clock simulated;
  std::unique_ptr<runtime::LockstepPort> port;  // the frames held between syncs: only with --lockstep
  if (lockstep)
    port = std::make_unique<runtime::LockstepPort>(*opened.bus, hal::lockstep::kEmulatorSyncId,
                                                   hal::lockstep::kFirmwareSyncId);
  hal::CanBus& bus = lockstep ? static_cast<hal::CanBus&>(*port) : *opened.bus;
  hal::Clock& clock = lockstep ? static_cast<hal::Clock&>(simulated) : monotonic;
  runtime::Runtime rt(bus, clock, config, model, options);
  if (!rt.error().empty()) {
    std::cerr << "gimbal-fw: " << rt.error() << "\n";
    return 2;
  }

  hal::posix::RealtimeStatus rts;
  if (!no_realtime) {
    rts = hal::posix::enter_realtime(config.runtime.realtime_priority, config.runtime.lock_memory);
    if (!rts.memory_note.empty()) std::cerr << "gimbal-fw: note: " << rts.memory_note << "\n";
    if (!rts.scheduling_note.empty()) std::cerr << "gimbal-fw: note: " << rts.scheduling_note << "\n";
  }
  hal::posix::ShutdownSignal::install();
  std::cerr << "gimbal-fw: running on " << config.bus.interface.data() << " at " << config.control_rate_hz
            << " Hz, trigger " << (lockstep ? std::string("lockstep (simulated time)") : config.runtime.trigger) << std::endl;
  runtime::LoopStats stats;
  if (lockstep) {
    runtime::run_lockstep(rt, *port, simulated, stats, static_cast<hal::TimeNs>(lockstep_timeout * 1e9));
  } else {
    runtime::run_loop(rt, *opened.bus, stats);
  }
  if (json) {
    std::cout << runtime::summary_json(rt, stats, rts) << std::endl;
  } else {
    std::cout << runtime::summary_text(rt, stats, rts) << std::flush;
  }
  return 0;
}
