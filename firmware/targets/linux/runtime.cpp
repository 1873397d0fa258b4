#include "runtime.hpp"

#include <nlohmann/json.hpp>

#include <time.h>

#include <cerrno>
#include <csignal>
#include <cmath>
#include <sstream>

namespace gimbal::runtime {

namespace {

const char* lifecycle_name(hal::Lifecycle s) {
  switch (s) {
    case hal::Lifecycle::inactive: return "inactive";
    case hal::Lifecycle::active: return "active";
    case hal::Lifecycle::fault: return "fault";
  }
  return "?";
}

const char* drive_fault_name(hal::DriveFault f) {
  switch (f) {
    case hal::DriveFault::none: return "none";
    case hal::DriveFault::over_temperature: return "over_temperature";
    case hal::DriveFault::over_current: return "over_current";
    case hal::DriveFault::over_voltage: return "over_voltage";
    case hal::DriveFault::under_voltage: return "under_voltage";
    case hal::DriveFault::encoder: return "encoder";
    case hal::DriveFault::communication: return "communication";
    case hal::DriveFault::other: return "other";
  }
  return "?";
}

control::Mode mode_of(const std::string& s) {
  if (s == "follow") return control::Mode::follow;
  if (s == "fpv") return control::Mode::fpv;
  return control::Mode::lock;
}

void sleep_until(TimeNs t) {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(t / 1'000'000'000);
  ts.tv_nsec = static_cast<long>(t % 1'000'000'000);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (hal::posix::ShutdownSignal::requested()) return;
  }
}

double us(TimeNs ns) { return static_cast<double>(ns) * 1e-3; }

nlohmann::json histogram_json(const Histogram& h) {
  return {{"count", h.count()},
          {"p50_us", us(h.percentile(0.5))},
          {"p99_us", us(h.percentile(0.99))},
          {"max_us", us(h.max())},
          {"mean_us", us(h.mean())}};
}

nlohmann::json rejects_json(const protocols::RejectCounters& c) {
  nlohmann::json j = nlohmann::json::object();
  j["accepted"] = c.accepted;
  for (std::size_t i = 1; i < protocols::kRejectCount; ++i)
    if (c.rejected[i] != 0) j[protocols::reject_name(static_cast<protocols::Reject>(i))] = c.rejected[i];
  return j;
}

nlohmann::json tx_json(const hal::drives::TxCounters& t) {
  nlohmann::json j = nlohmann::json::object();
  j["sent"] = t.sent;
  for (std::size_t i = 1; i < hal::drives::kBusStatusCount; ++i)
    if (t.failed[i] != 0) j[std::string("refused_") + hal::bus_status_name(static_cast<hal::BusStatus>(i))] = t.failed[i];
  return j;
}

}  // namespace

Options options_from(const host::CanConfig& config) {
  Options o;
  o.trigger = config.runtime.trigger == "imu" ? Trigger::imu : Trigger::timer;
  o.bus_auto_recover = config.runtime.bus_auto_recover;
  o.bus_recover_interval_ns = static_cast<TimeNs>(std::llround(config.runtime.bus_recover_interval_ms * 1e6));
  return o;
}

Runtime::Runtime(hal::CanBus& bus, hal::Clock& clock, const host::CanConfig& config, const Model<Scalar, kJoints>& model,
                 const Options& options)
    : bus_(bus), clock_(clock), options_(options) {
  try {
    system_ = host::to_system_config<Scalar, kJoints>(config);
  } catch (const std::exception& e) {
    error_ = e.what();
    system_ = hal::can::SystemConfig<Scalar, kJoints>{};
  }
  Backend::Options bo;
  bo.max_frames_per_poll = options.max_frames_per_poll > 0 ? std::size_t(options.max_frames_per_poll) : 64;
  bo.auto_recover = false;  // the runtime decides, at most every bus_recover_interval_ns
  backend_ = std::make_unique<Backend>(bus, clock, system_, bo);
  loop_ = std::make_unique<Loop>(controller_, clock_, backend_->imu(), backend_->drives());
  if (!error_.empty()) return;
  if (backend_->config_error() != hal::drives::ConfigError::none) {
    error_ = config.file + ": the CAN backend refuses the configuration (" +
             hal::drives::config_error_name(backend_->config_error()) + ")";
    return;
  }
  if (config.controller.torque_limit.values.size() != 1 &&
      config.controller.torque_limit.values.size() != std::size_t(kJoints)) {
    error_ = config.file + ": controller.torque_limit needs 1 or 3 values";
    return;
  }
  control::ControllerConfig<Scalar, kJoints> cc = host::to_controller_config<kJoints>(config.controller, config.control_rate_hz);
  cc.recenter_on_start = config.recenter_on_start;
  cc.start_mode = mode_of(config.start_mode);  // the controller enters it after the recenter (and probe)
  if (const char* bad = controller_.configure(cc, model)) {
    error_ = config.file + ": [controller]: " + bad;
    return;
  }
}

void Runtime::start() {
  start_ns_ = clock_.now_ns();
  controller_.start();
}

bool Runtime::route(const hal::ReceivedFrame& rf) {
  const std::uint32_t before = backend_->imu().samples();
  backend_->route(rf);
  return backend_->imu().samples() != before;
}

void Runtime::tick() {
  TimeNs now = clock_.now_ns();
  // Bus-off: no frame leaves or arrives, so the joints and the IMU time out and the supervisor
  // takes its safe state by itself; here only the controller's restart is asked for.
  const bool bus_off = bus_.state() == hal::BusState::bus_off;
  if (bus_off && !was_bus_off_) hal::count_up(bus_off_.entries);
  if (!bus_off && was_bus_off_) hal::count_up(bus_off_.recoveries);
  if (bus_off && options_.bus_auto_recover &&
      (last_recover_ns_ < 0 || now - last_recover_ns_ >= options_.bus_recover_interval_ns)) {
    last_recover_ns_ = now;
    hal::count_up(bus_off_.recover_requests);
    bus_off_.last_recover = bus_.recover();
    if (bus_off_.last_recover != hal::BusStatus::ok) hal::count_up(bus_off_.recover_refused);
  }
  was_bus_off_ = bus_off;

  backend_->poll(now);
  // The autopilot's camera_gimbal.AngularCommand (sources, gimbal id, norm and rate checked by
  // the backend): orientation modes become angle commands, ANGULAR_VELOCITY a rate command
  // (docs/drives.md, "Command input"), held only while commands keep coming.
  hal::drives::GimbalCommand<Scalar> gc;
  if (backend_->commands().read(gc)) {
    if (gc.mode == protocols::dronecan::GimbalMode::orientation_fixed_frame ||
        gc.mode == protocols::dronecan::GimbalMode::orientation_body_frame) {
      control::Command<Scalar> c;
      c.mode = control::Mode::angle;
      c.quaternion_wxyz = gc.quaternion_wxyz;
      c.frame = gc.mode == protocols::dronecan::GimbalMode::orientation_fixed_frame ? control::AngleFrame::world
                                                                                     : control::AngleFrame::vehicle;
      if (controller_.command(c)) ++commands_applied_;
      bus_rate_held_ = false;
    } else {
      // The rate quaternion is the rotation the camera makes in one second: its rotation vector
      // is the rate [rad/s], x roll and y tilt about the camera's axes, z pan about the vertical
      // (the rate mode's axes; the setpoint clamps each to setpoint.command_rate_limit), in the
      // loop's axes (y left, z up: the command input has turned DroneCAN's frd into them).
      const Scalar n = gc.quaternion_wxyz.norm();
      if (!(std::abs(n - Scalar(1)) <= Scalar(0.05))) {
        ++commands_refused_;
      } else {
        const Vec3<Scalar> w = so3::log<Scalar>(so3::from_quaternion_wxyz<Scalar>(Vec4<Scalar>(gc.quaternion_wxyz / n)));
        control::Command<Scalar> c;
        c.mode = control::Mode::rate;
        c.roll_rate = w.x();
        c.tilt_rate = w.y();
        c.pan_rate = w.z();
        if (controller_.command(c)) {
          ++commands_applied_;
          bus_rate_held_ = true;
          bus_rate_ns_ = now;
        }
      }
    }
  }
  if (bus_rate_held_ && now - bus_rate_ns_ > system_.commands.rate_timeout_ns) {
    // The autopilot stopped sending rates: stop turning (still in rate mode, holding here).
    control::Command<Scalar> c;
    c.mode = control::Mode::rate;
    controller_.command(c);
    bus_rate_held_ = false;
    ++rate_timeouts_;
  }
  const control::Outputs<Scalar, kJoints>& out = loop_->step();
  backend_->send_commands(clock_.now_ns());
  const TimeNs sent = clock_.now_ns();
  ++ticks_;

  // What we publish: camera_gimbal.Status with the camera's orientation in the vehicle frame
  // (R_0^T R_t H^T, both estimated; the commands' camera frame), NodeStatus health and mode
  // from the lifecycle.
  const Mat3<Scalar> body_to_camera = controller_.base_estimator().motion().pose.R.transpose() *
                                      mul_by_transpose<Scalar>(out.tool_estimate, controller_.home_orientation());
  backend_->commands().set_status(protocols::dronecan::GimbalMode::orientation_body_frame,
                                  so3::to_quaternion_wxyz<Scalar>(body_to_camera));
  switch (out.state) {
    case hal::Lifecycle::active: backend_->commands().set_node_status(0, 0); break;    // OK, OPERATIONAL
    case hal::Lifecycle::inactive: backend_->commands().set_node_status(0, 1); break;  // OK, INITIALIZATION
    case hal::Lifecycle::fault: backend_->commands().set_node_status(2, 0); break;     // ERROR, OPERATIONAL
  }

  const control::Inputs<Scalar, kJoints>& in = loop_->inputs();
  if (in.imu_new && in.imu.valid) latency_.record(sent - in.imu.timestamp_ns);

  if (out.state != last_state_ || out.reason != last_reason_) {
    if (event_count_ < kMaxEvents) {
      events_[event_count_++] = SupervisorEvent{in.now_ns - start_ns_, out.state, out.reason};
    } else {
      hal::count_up(events_dropped_);
    }
    last_state_ = out.state;
    last_reason_ = out.reason;
  }
}

void Runtime::shutdown() {
  backend_->drives().command_torque(VecN<Scalar, kJoints>::Zero());
  backend_->send_commands(clock_.now_ns());  // this tick's torque frames, all zero
  loop_->shutdown();                          // zero again, the disable frames (MIT: FF..FD), stop
}

void run_loop(Runtime& rt, hal::CanBus& bus, LoopStats& stats) {
  stats.trigger = rt.options().trigger;
  const double rate = rt.system().control_rate_hz;
  const TimeNs period = static_cast<TimeNs>(std::llround(1e9 / rate));
  const TimeNs t0 = hal::posix::monotonic_now_ns();
  const TimeNs end = rt.options().duration_s > 0 ? t0 + static_cast<TimeNs>(rt.options().duration_s * 1e9) : -1;
  auto over = [&](TimeNs now) { return hal::posix::ShutdownSignal::requested() || (end >= 0 && now >= end); };
  rt.start();
  if (stats.trigger == Trigger::timer) {
    hal::posix::PeriodicTimer timer(period, t0);
    while (!over(hal::posix::monotonic_now_ns())) {
      timer.wait_next();
      if (hal::posix::ShutdownSignal::requested()) break;
      rt.tick();
    }
    stats.jitter = timer.jitter();
    stats.lateness = timer.lateness();
    stats.missed_deadlines = timer.missed_deadlines();
  } else {
    // Tick as soon as a RawIMU transfer completes, but not sooner than half a period after the
    // previous tick (a faster IMU is consumed at the next tick); with no RawIMU for 1.5
    // periods, tick anyway (the supervisor must see the IMU time out).
    TimeNs last_tick = t0;
    TimeNs prev_tick = -1;
    while (!over(hal::posix::monotonic_now_ns())) {
      const TimeNs earliest = last_tick + period / 2;
      const TimeNs fallback = last_tick + period + period / 2;
      bool imu = false;
      for (;;) {
        const TimeNs now = hal::posix::monotonic_now_ns();
        if (now >= fallback || hal::posix::ShutdownSignal::requested()) break;
        if (imu && now >= earliest) break;
        const TimeNs wait = imu ? earliest - now : fallback - now;
        hal::ReceivedFrame rf;
        const hal::BusStatus s = bus.receive(rf, wait);
        if (s == hal::BusStatus::ok) {
          if (rt.route(rf)) imu = true;
        } else if (s != hal::BusStatus::timeout) {
          sleep_until(imu ? earliest : fallback);  // bus down or an error: do not spin
        }
      }
      if (hal::posix::ShutdownSignal::requested()) break;
      rt.tick();
      const TimeNs now = hal::posix::monotonic_now_ns();
      if (imu) {
        ++stats.imu_ticks;
      } else {
        ++stats.missed_deadlines;
      }
      if (prev_tick >= 0) {
        const TimeNs d = now - prev_tick;
        stats.jitter.record(d > period ? d - period : period - d);
      }
      prev_tick = now;
      last_tick = now;
    }
  }
  rt.shutdown();
  stats.stop_signal = hal::posix::ShutdownSignal::signal_number();
  stats.duration_s = static_cast<double>(hal::posix::monotonic_now_ns() - t0) * 1e-9;
}

void run_lockstep(Runtime& rt, LockstepPort& port, hal::lockstep::Clock& clock, LoopStats& stats, TimeNs peer_timeout_ns) {
  stats.trigger = Trigger::lockstep;
  const TimeNs wall0 = hal::posix::monotonic_now_ns();
  const TimeNs end = rt.options().duration_s > 0 ? static_cast<TimeNs>(std::llround(rt.options().duration_s * 1e9)) : -1;
  rt.start();
  TimeNs last = -1;
  TimeNs heard = wall0;
  while (!hal::posix::ShutdownSignal::requested()) {
    TimeNs t = 0;
    const hal::lockstep::Pumped p = port.pump(20'000'000, t);
    const TimeNs wall = hal::posix::monotonic_now_ns();
    if (p == hal::lockstep::Pumped::sync) {
      heard = wall;
      if (t < 0) {
        stats.stopped_by = "peer_ended";
        break;
      }
      if (t <= last) {  // the emulator did not hear our answer: say it again
        ++stats.repeated_syncs;
        port.send_sync(last);
        continue;
      }
      clock.set(t);
      port.release(t);
      rt.tick();
      port.send_sync(t);
      last = t;
      if (end >= 0 && t >= end) break;
    } else if (p == hal::lockstep::Pumped::error) {
      sleep_until(wall + 1'000'000);
    }
    if (wall - heard > peer_timeout_ns) {
      stats.stopped_by = "peer_quiet";
      break;
    }
  }
  rt.shutdown();
  stats.stop_signal = hal::posix::ShutdownSignal::signal_number();
  stats.simulated_s = last > 0 ? static_cast<double>(last) * 1e-9 : 0.0;
  stats.duration_s = static_cast<double>(hal::posix::monotonic_now_ns() - wall0) * 1e-9;
  stats.port = port.port_counters();
}

namespace {

nlohmann::json summary_object(const Runtime& rt, const LoopStats& stats, const hal::posix::RealtimeStatus& rts) {
  nlohmann::json j;
  j["trigger"] = stats.trigger == Trigger::imu ? "imu" : stats.trigger == Trigger::lockstep ? "lockstep" : "timer";
  j["control_rate_hz"] = rt.system().control_rate_hz;
  j["duration_s"] = stats.duration_s;
  j["ticks"] = rt.ticks();
  j["stopped_by"] = stats.stop_signal == 0 && stats.stopped_by != nullptr ? stats.stopped_by
                    : stats.stop_signal == 0        ? "duration"
                    : stats.stop_signal == SIGINT  ? "SIGINT"
                    : stats.stop_signal == SIGTERM ? "SIGTERM"
                                                   : "signal";
  j["period_jitter"] = histogram_json(stats.jitter);
  j["lateness"] = histogram_json(stats.lateness);
  j["missed_deadlines"] = stats.missed_deadlines;
  if (stats.trigger == Trigger::imu) j["imu_ticks"] = stats.imu_ticks;
  if (stats.trigger == Trigger::lockstep)
    j["lockstep"] = {{"simulated_s", stats.simulated_s},
                     {"syncs_received", stats.port.syncs_received},
                     {"syncs_sent", stats.port.syncs_sent},
                     {"repeated_syncs", stats.repeated_syncs},
                     {"frames_held", stats.port.held},
                     {"frames_dropped", stats.port.dropped},
                     {"bad_syncs", stats.port.bad_syncs},
                     {"stamps_received", stats.port.stamps_received}};
  j["imu_to_torque_latency"] = histogram_json(rt.latency());
  nlohmann::json ev = nlohmann::json::array();
  for (std::size_t i = 0; i < rt.event_count(); ++i) {
    const SupervisorEvent& e = rt.events()[i];
    ev.push_back({{"t_s", static_cast<double>(e.t_ns) * 1e-9},
                  {"state", lifecycle_name(e.state)},
                  {"reason", control::to_string(e.reason)}});
  }
  j["supervisor_events"] = ev;
  j["supervisor_events_dropped"] = rt.events_dropped();
  j["commands"] = {{"applied", rt.commands_applied()}, {"refused_rate_quaternion", rt.commands_refused()}, {"rate_timeouts", rt.rate_timeouts()},
                   {"rx", rejects_json(rt.backend().commands().counters().rx)},
                   {"wrong_gimbal", rt.backend().commands().counters().wrong_gimbal},
                   {"rate_limited", rt.backend().commands().counters().rate_limited}};
  j["final_state"] = lifecycle_name(rt.controller().state());
  j["final_reason"] = control::to_string(rt.controller().reason());
  const Backend& b = rt.backend();
  const hal::drives::BackendCounters& bc = b.counters();
  j["backend"] = {{"polls", bc.polls},
                  {"frames", bc.frames},
                  {"to_drives", bc.to_drives},
                  {"to_imu", bc.to_imu},
                  {"to_commands", bc.to_commands},
                  {"unrouted", rejects_json(bc.unrouted)},
                  {"budget_exhausted", bc.budget_exhausted},
                  {"receive_errors", bc.receive_errors},
                  {"polls_bus_off", bc.polls_bus_off},
                  {"polls_bus_down", bc.polls_bus_down},
                  {"tx", tx_json(b.tx_counters())}};
  nlohmann::json joints = nlohmann::json::array();
  for (std::size_t i = 0; i < std::size_t(kJoints); ++i) {
    const hal::JointState<Scalar>& s = b.drives().last_state(i);
    const hal::drives::JointCounters& c = b.drives().counters(i);
    joints.push_back({{"rx", rejects_json(c.rx)},
                      {"timeouts", c.timeouts},
                      {"torque_clamped", c.torque_clamped},
                      {"fault", drive_fault_name(s.fault)},
                      {"fault_code", s.fault_code}});
  }
  j["joints"] = joints;
  j["imu"] = {{"samples", b.imu().samples()},
              {"rejects", rejects_json(b.imu().counters())},
              {"transport", rejects_json(b.imu().receiver_counters())}};
  const hal::BusCounters bus = b.bus_counters();
  j["bus"] = {{"state", hal::bus_state_name(b.bus_state())},
              {"tx_frames", bus.tx_frames},
              {"rx_frames", bus.rx_frames},
              {"tx_dropped", bus.tx_dropped},
              {"rx_dropped", bus.rx_dropped},
              {"error_frames", bus.error_frames},
              {"bus_off_events", bus.bus_off_events},
              {"restarts", bus.restarts},
              {"tec", bus.tx_error_counter},
              {"rec", bus.rx_error_counter}};
  const BusOffStats& bo = rt.bus_off();
  j["bus_off"] = {{"entries", bo.entries},
                  {"recover_requests", bo.recover_requests},
                  {"recover_refused", bo.recover_refused},
                  {"recoveries", bo.recoveries},
                  {"last_recover", hal::bus_status_name(bo.last_recover)},
                  {"auto_recover", rt.options().bus_auto_recover}};
  j["realtime"] = {{"memory_locked", rts.memory_locked},
                   {"realtime_scheduling", rts.realtime_scheduling},
                   {"priority", rts.priority},
                   {"memory_note", rts.memory_note},
                   {"scheduling_note", rts.scheduling_note}};
  return j;
}

}  // namespace

std::string summary_json(const Runtime& rt, const LoopStats& stats, const hal::posix::RealtimeStatus& rts) {
  return summary_object(rt, stats, rts).dump();
}

std::string summary_text(const Runtime& rt, const LoopStats& stats, const hal::posix::RealtimeStatus& rts) {
  const nlohmann::json j = summary_object(rt, stats, rts);
  std::ostringstream o;
  auto hist = [&](const char* name, const nlohmann::json& h) {
    o << name << ": p50 " << h["p50_us"].get<double>() << " us, p99 " << h["p99_us"].get<double>() << " us, max "
      << h["max_us"].get<double>() << " us (" << h["count"].get<std::uint64_t>() << " samples)\n";
  };
  o << "gimbal-fw: " << j["ticks"] << " ticks in " << j["duration_s"].get<double>() << " s at "
    << j["control_rate_hz"].get<double>() << " Hz, trigger " << j["trigger"].get<std::string>() << ", stopped by "
    << j["stopped_by"].get<std::string>() << "\n";
  hist("period jitter", j["period_jitter"]);
  hist("wake-up lateness", j["lateness"]);
  o << "missed deadlines: " << j["missed_deadlines"] << "\n";
  hist("IMU frame in -> torque frames out", j["imu_to_torque_latency"]);
  o << "supervisor events:";
  if (j["supervisor_events"].empty()) o << " none";
  o << "\n";
  for (const auto& e : j["supervisor_events"])
    o << "  t = " << e["t_s"].get<double>() << " s: " << e["state"].get<std::string>() << " ("
      << e["reason"].get<std::string>() << ")\n";
  o << "final state: " << j["final_state"].get<std::string>() << " (" << j["final_reason"].get<std::string>() << ")\n";
  o << "backend: " << j["backend"].dump() << "\n";
  o << "joints: " << j["joints"].dump() << "\n";
  o << "imu: " << j["imu"].dump() << "\n";
  o << "bus: " << j["bus"].dump() << "\n";
  o << "bus-off handling: " << j["bus_off"].dump() << "\n";
  o << "realtime: memory " << (rts.memory_locked ? "locked" : "not locked") << ", "
    << (rts.realtime_scheduling ? "SCHED_FIFO " + std::to_string(rts.priority) : std::string("normal scheduling")) << "\n";
  return o.str();
}

}  // namespace gimbal::runtime
