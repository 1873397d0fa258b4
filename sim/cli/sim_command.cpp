// `gimbal sim` (sim_command.hpp): the SIL runner's front end: summary table, JSON, CSV log,
// gnuplot figure, progress on a terminal.
#include "sim_command.hpp"

#include "output.hpp"

#include "host/can_config.hpp"
#include "host/urdf_model.hpp"
#include "sil/runner.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

namespace gimbal::cli {
namespace {

const char* axis_name(int a) { return a == 0 ? "roll  (camera x)" : a == 1 ? "pitch (camera y)" : "yaw   (camera z)"; }

// The plant steps finer than plant_hz when the model's friction or end stops need it.
std::string stepped_note(const sil::RunResult& r, const sil::Scenario& sc) {
  if (!(r.plant_step_hz > sc.plant_hz * (1 + 1e-9))) return "";
  std::ostringstream n;
  n << " (stepped at " << std::lround(r.plant_step_hz) << " Hz: the model's friction and end stops are stiff)";
  return n.str();
}

void print_table(const sil::RunResult& r, const sil::Scenario& sc, std::ostream& o) {
  // Each table starts from the stream's defaults (the second of --compare printed 1e+03 Hz with
  // the first's precision) and leaves them as it found them.
  struct Restore {
    std::ostream& o;
    std::ios::fmtflags flags;
    std::streamsize precision;
    ~Restore() {
      o.flags(flags);
      o.precision(precision);
    }
  } restore{o, o.flags(), o.precision()};
  o << std::defaultfloat << std::setprecision(6);
  o << "scenario  " << r.scenario << "  (" << sc.file << ")\n";
  o << "model     " << r.model << ", " << r.joints << " joints\n";
  o << "loop      " << r.rate_law << ", " << r.scalar << ", " << (r.can ? r.can->control_hz : sc.control_hz) << " Hz control, " << sc.plant_hz
    << " Hz plant" << stepped_note(r, sc) << ", " << r.duration << " s scored after " << sc.startup << " s start-up\n";
  if (r.can)
    o << "can       " << r.can->file << ": " << (r.can->fd ? "CAN FD" : "classic CAN") << ", loop " << r.can->control_hz
      << " Hz, " << (r.can->imu_rate_hz > 0 ? "RawIMU " + std::to_string(int(r.can->imu_rate_hz)) + " Hz" : std::string("IMU off the bus (the plant's)"))
      << ", reply after " << r.can->reply_delay_us << " us; frames "
      << r.can->frames_to_devices << " to the devices, " << r.can->frames_to_firmware << " to the firmware; unrouted "
      << r.can->unrouted << ", unclaimed " << r.can->unclaimed << ", rejected " << r.can->device_rejected << ", timeouts "
      << r.can->timeouts << "\n";
  o << "active    ";
  if (r.active_at) o << "at " << std::fixed << std::setprecision(3) << *r.active_at << " s";
  else o << "never";
  o << "; final state " << r.final_state;
  if (r.final_state == "fault") o << " (" << r.final_reason << ")";
  o << "\n\n" << std::defaultfloat;
  auto row = [&](const std::string& name, const sil::Stats& s) {
    o << "  " << std::left << std::setw(20) << name << std::right << std::fixed << std::setprecision(5) << std::setw(11)
      << s.rms << std::setw(11) << s.p99 << std::setw(11) << s.max << '\n';
  };
  o << "pointing error [deg]        rms        p99        max\n";
  row("total", r.error);
  for (int a = 0; a < 3; ++a) row(axis_name(a), r.axis[std::size_t(a)]);
  row("estimate vs truth", r.estimate_error);
  row("desired vs estimate", r.control_error);
  if (r.can) row("camera vs held (CAN)", r.can->hold_error);
  o << "\ntorque [N m]                rms        max  tick step rms\n";
  for (std::size_t i = 0; i < r.torque_rms.size(); ++i)
    o << "  joint " << std::left << std::setw(14) << (i + 1) << std::right << std::setw(11) << std::setprecision(5)
      << r.torque_rms[i] << std::setw(11) << r.torque_max[i] << std::setw(15) << r.torque_step_rms[i] << '\n';
  o << "  saturated " << std::setprecision(2) << 100.0 * r.saturated_fraction << "% of the time\n";
  if (!r.settling.empty()) {
    o << "\ncommands (settling within " << std::defaultfloat << sc.settle_tolerance_deg << " deg of the goal)\n";
    for (const sil::Settling& s : r.settling) {
      o << "  t = " << std::fixed << std::setprecision(3) << std::setw(8) << s.at << " s  " << std::left << std::setw(9)
        << s.command << std::right;
      if (s.command == "rate" || s.command == "follow" || s.command == "fpv") o << "  (tracking mode)\n";
      else if (s.time) o << "  " << std::setprecision(3) << *s.time << " s\n";
      else o << "  did not settle\n";
    }
  }
  o << "\nsupervisor events\n";
  for (const sil::Event& e : r.events)
    o << "  t = " << std::fixed << std::setprecision(3) << std::setw(8) << e.t << " s  " << e.state
      << (e.reason != "none" ? "  (" + e.reason + ")" : "") << '\n';
  o << std::defaultfloat << "\nspeed     " << std::setprecision(4) << (sc.startup + r.duration) << " s simulated in "
    << r.wall_seconds << " s (" << std::setprecision(3) << r.realtime_factor << "x real time)\n";
  if (r.expectation_failures.empty()) {
    o << "expect    met\n";
  } else {
    for (const std::string& f : r.expectation_failures) o << "expect    MISSED: " << f << '\n';
  }
}

nlohmann::json stats_json(const sil::Stats& s) { return {{"rms", s.rms}, {"p99", s.p99}, {"max", s.max}}; }

nlohmann::json to_json(const sil::RunResult& r, const sil::Scenario& sc) {
  nlohmann::json j;
  j["scenario"] = r.scenario;
  j["file"] = sc.file;
  j["model"] = r.model;
  j["joints"] = r.joints;
  j["rate_law"] = r.rate_law;
  j["scalar"] = r.scalar;
  j["control_hz"] = r.can ? r.can->control_hz : sc.control_hz;
  j["plant_hz"] = sc.plant_hz;
  j["plant_step_hz"] = r.plant_step_hz;
  j["duration_s"] = r.duration;
  j["active_at_s"] = r.active_at ? nlohmann::json(*r.active_at) : nlohmann::json(nullptr);
  j["pointing_error_deg"] = stats_json(r.error);
  j["pointing_error_axis_deg"] = {{"roll", stats_json(r.axis[0])}, {"pitch", stats_json(r.axis[1])}, {"yaw", stats_json(r.axis[2])}};
  j["estimate_error_deg"] = stats_json(r.estimate_error);
  j["control_error_deg"] = stats_json(r.control_error);
  j["torque_rms_nm"] = r.torque_rms;
  j["torque_max_nm"] = r.torque_max;
  j["torque_step_rms_nm"] = r.torque_step_rms;
  j["saturated_fraction"] = r.saturated_fraction;
  nlohmann::json st = nlohmann::json::array();
  for (const sil::Settling& s : r.settling)
    st.push_back({{"at_s", s.at}, {"command", s.command}, {"settling_s", s.time ? nlohmann::json(*s.time) : nlohmann::json(nullptr)}});
  j["commands"] = st;
  nlohmann::json ev = nlohmann::json::array();
  for (const sil::Event& e : r.events) ev.push_back({{"t_s", e.t}, {"state", e.state}, {"reason", e.reason}});
  j["supervisor_events"] = ev;
  j["final_state"] = r.final_state;
  j["final_reason"] = r.final_reason;
  j["wall_s"] = r.wall_seconds;
  j["realtime_factor"] = r.realtime_factor;
  j["expectations_met"] = r.expectation_failures.empty();
  j["expectation_failures"] = r.expectation_failures;
  if (r.can) {  // the CAN path only: the plain SIL's JSON is unchanged
    const sil::CanRunResult& c = *r.can;
    j["can"] = {{"config", c.file},
                {"control_hz", c.control_hz},
                {"imu_rate_hz", c.imu_rate_hz},
                {"reply_delay_us", c.reply_delay_us},
                {"fd", c.fd},
                {"frames_to_devices", c.frames_to_devices},
                {"frames_to_firmware", c.frames_to_firmware},
                {"unrouted", c.unrouted},
                {"unclaimed", c.unclaimed},
                {"device_rejected", c.device_rejected},
                {"tx_refused", c.tx_refused},
                {"timeouts", c.timeouts},
                {"hold_error_deg", stats_json(c.hold_error)}};
  }
  return j;
}

// Error, torque and base rate over time, from the CSV log, with gnuplot.
bool plot(const std::string& csv, const std::string& png, const sil::RunResult& r, std::ostream& err) {
  std::ostringstream s;
  s << "set datafile separator ','\n"
    << "set terminal pngcairo size 1200,1000 font ',10'\n"
    << "set output '" << png << "'\n"
    << "set multiplot layout 3,1 title '" << r.scenario << " (" << r.rate_law << ", " << r.scalar << ")'\n"
    << "set grid\nset key outside right\nset xlabel 'time [s]'\n"
    << "set ylabel 'pointing error [deg]'\n"
    << "plot '" << csv << "' using 1:4 skip 1 with lines title 'total', '' using 1:5 skip 1 with lines title 'roll',"
    << " '' using 1:6 skip 1 with lines title 'pitch', '' using 1:7 skip 1 with lines title 'yaw'\n"
    << "set ylabel 'torque [N m]'\nplot ";
  for (int i = 0; i < r.joints; ++i) s << (i ? ", " : "") << "'" << csv << "' using 1:" << 9 + i << " skip 1 with lines title 'joint " << i + 1 << "'";
  s << "\nset ylabel 'base rate [deg/s]'\nplot ";
  const int b = 9 + 2 * r.joints;
  for (int a = 0; a < 3; ++a)
    s << (a ? ", " : "") << "'" << csv << "' using 1:" << b + a << " skip 1 with lines title '" << "xyz"[a] << "'";
  s << "\nunset multiplot\n";
  // gnuplot's messages go to stderr (stdout is the summary's); the shell exits 127 when there
  // is no gnuplot.
  err.flush();
  FILE* g = popen("gnuplot 1>&2", "w");
  if (g == nullptr) {
    err << "gimbal sim: cannot start gnuplot (install gnuplot-nox)\n";
    return false;
  }
  const std::string script = s.str();
  std::fwrite(script.data(), 1, script.size(), g);
  const int status = pclose(g);
  if (status != 0) {
    if (WIFEXITED(status) && WEXITSTATUS(status) == 127)
      err << "gimbal sim: cannot run gnuplot (install gnuplot-nox)\n";
    else
      err << "gimbal sim: gnuplot failed (status " << status << ") drawing " << png << " (its message is above)\n";
    return false;
  }
  return true;
}

/// Empty if the file at path can be written (created or replaced), else why not.
std::string unwritable(const std::string& path) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path p(path);
  if (fs::is_directory(p, ec)) return "it is a directory";
  if (fs::exists(p, ec)) return ::access(path.c_str(), W_OK) == 0 ? "" : std::strerror(errno);
  const fs::path dir = p.parent_path().empty() ? fs::path(".") : p.parent_path();
  if (!fs::is_directory(dir, ec)) return "the directory " + dir.string() + " does not exist";
  if (::access(dir.c_str(), W_OK | X_OK) != 0) return "the directory " + dir.string() + ": " + std::strerror(errno);
  return "";
}

}  // namespace

void add_sim_command(CLI::App& app, CommandRun& run) {
  auto opt = std::make_shared<SimOptions>();
  CLI::App* sub = app.add_subcommand("sim", "Run a software-in-the-loop scenario: the control loop against the plant simulator");
  sub->add_option("--scenario", opt->scenario, "Scenario file (TOML, docs/scenarios.md)")->required()->check(CLI::ExistingFile);
  sub->add_flag("--json", opt->json, "Print the summary as one JSON object instead of a table");
  sub->add_option("--log", opt->log, "Write a CSV log (one row per control tick; PlotJuggler opens it)");
  sub->add_option("--log-every", opt->log_every, "Log every K-th tick")->check(CLI::PositiveNumber);
  sub->add_option("--plot", opt->plot, "Draw pointing error, torque and base motion into a PNG (gnuplot)");
  sub->add_option("--rate-law", opt->rate_law, "Override the scenario's rate law")
      ->check(CLI::IsMember({"computed_torque", "pid_only"}));
  sub->add_flag("--baseline", opt->baseline, "Run the PID-only baseline (same bandwidth, no feed-forward)");
  sub->add_flag("--compare", opt->compare, "Run computed torque and the PID-only baseline and compare them");
  sub->add_flag("--float", opt->use_float, "Run the loop and plant in float, as on the MCU");
  sub->add_option("--can-config", opt->can_config,
                  "gimbal.toml (docs/configuration.md): run the loop through the whole CAN stack (CanBackend, loopback bus, "
                  "emulated drives and IMU) at its control_rate_hz")
      ->check(CLI::ExistingFile);
  sub->add_option("--reply-us", opt->reply_us, "With --can-config: when the drives reply after a command [us]")
      ->check(CLI::Range(0.0, 1e5))
      ->capture_default_str()
      ->each([opt](const std::string&) { opt->reply_us_given = true; });
  sub->add_flag("--no-progress", [opt](std::int64_t) { opt->progress = false; }, "Never show progress");
  sub->callback([opt, &run]() { run = [opt]() { return run_sim(*opt, std::cout, std::cerr); }; });
}

int run_sim(const SimOptions& o, std::ostream& out, std::ostream& err) {
  // Contradictory options are refused, not silently resolved one way.
  const char* conflict = nullptr;
  if (o.compare && o.baseline) conflict = "--compare runs the baseline already; drop --baseline";
  else if (o.compare && !o.rate_law.empty()) conflict = "--compare runs both rate laws; drop --rate-law";
  else if (o.baseline && o.rate_law == "computed_torque") conflict = "--baseline is the pid_only rate law, not --rate-law computed_torque";
  else if (o.reply_us_given && o.can_config.empty()) conflict = "--reply-us is the CAN path's reply delay: it needs --can-config";
  if (conflict != nullptr) {
    err << "gimbal sim: " << conflict << '\n';
    return 2;
  }
  sil::Scenario sc;
  try {
    sc = sil::load_scenario(o.scenario);
  } catch (const std::exception& e) {
    err << "gimbal sim: " << e.what() << '\n';
    return 2;
  }
  if (o.can_config.empty())  // on the CAN path the IMU is the bus's (gimbal-fw's own checks)
    for (const std::string& w : sil::scenario_warnings(sc)) err << "gimbal sim: warning: " << sc.file << ": " << w << '\n';
  std::optional<sil::CanRunOptions> can;
  if (!o.can_config.empty()) {
    if (o.use_float) {
      err << "gimbal sim: --can-config runs the double loop only (no --float)\n";
      return 2;
    }
    try {
      sil::CanRunOptions c;
      c.file = o.can_config;
      c.system = host::load_system_config<double, 3>(o.can_config);
      c.reply_delay_us = o.reply_us;
      can = c;
      for (const std::string& w : sil::can_warnings(sc, c.system.imu.enabled ? c.system.imu.rate_hz : 0.0))
        err << "gimbal sim: warning: " << sc.file << ": " << w << '\n';
    } catch (const std::exception& e) {
      err << "gimbal sim: " << e.what() << '\n';
      return 2;
    }
  }
  const bool tty = o.progress && isatty(2) == 1 && !o.json;
  std::vector<std::string> laws;
  if (o.compare) laws = {"computed_torque", "pid_only"};
  else if (o.baseline) laws = {"pid_only"};
  else laws = {o.rate_law.empty() ? sc.rate_law : o.rate_law};
  std::vector<sil::RunResult> results;
  for (std::size_t li = 0; li < laws.size(); ++li) {
    sil::RunOptions ro;
    ro.rate_law = laws[li];
    ro.use_float = o.use_float;
    ro.log_every = o.log_every;
    ro.can = can;
    std::ofstream log;
    std::string csv = o.log;
    if (li > 0 && !csv.empty()) csv = std::filesystem::path(csv).replace_extension("").string() + "." + laws[li] + ".csv";
    std::string png = o.plot;
    if (li > 0 && !png.empty()) png = std::filesystem::path(png).replace_extension("").string() + "." + laws[li] + ".png";
    std::string tmp;
    if (csv.empty() && !png.empty()) {
      tmp = (std::filesystem::temp_directory_path() / ("gimbal-sim-" + std::to_string(getpid()) + ".csv")).string();
      csv = tmp;
    }
    if (!png.empty()) {  // before the run: its minutes are not wasted on a plot that cannot be written
      if (const std::string why = unwritable(png); !why.empty()) {
        err << "gimbal sim: cannot write the plot " << png << ": " << why << '\n';
        return 3;
      }
    }
    if (!csv.empty()) {
      log.open(csv);
      if (!log) {
        err << "gimbal sim: cannot write the log " << csv << '\n';
        return 3;
      }
      log << std::setprecision(9);
      ro.log = &log;
    }
    if (tty)
      ro.progress = [&](double f) {
        err << "\rgimbal sim: " << sc.name << " (" << laws[li] << ") " << std::setw(3) << int(f * 100 + 0.5) << "%" << std::flush;
      };
    try {
      results.push_back(sil::run_scenario(sc, ro));
    } catch (const std::exception& e) {
      if (tty) err << '\n';
      err << "gimbal sim: " << e.what() << '\n';
      return 2;
    }
    if (tty) err << "\r\033[K" << std::flush;
    log.close();
    if (!png.empty() && !plot(csv, png, results.back(), err)) return 3;
    if (!tmp.empty()) std::filesystem::remove(tmp);
  }
  bool met = true;
  for (const auto& r : results) met = met && r.expectation_failures.empty();
  if (o.json) {
    if (results.size() == 1) {
      out << to_json(results[0], sc).dump() << '\n';
    } else {
      nlohmann::json j;
      j["computed_torque"] = to_json(results[0], sc);
      j["pid_only"] = to_json(results[1], sc);
      j["peak_error_ratio"] = results[0].error.max > 0 ? results[1].error.max / results[0].error.max : 0.0;
      j["rms_error_ratio"] = results[0].error.rms > 0 ? results[1].error.rms / results[0].error.rms : 0.0;
      out << j.dump() << '\n';
    }
  } else {
    for (std::size_t i = 0; i < results.size(); ++i) {
      if (i) out << "\n" << std::string(60, '-') << "\n\n";
      print_table(results[i], sc, out);
    }
    if (results.size() == 2) {
      const double pk = results[0].error.max > 0 ? results[1].error.max / results[0].error.max : 0.0;
      const double rm = results[0].error.rms > 0 ? results[1].error.rms / results[0].error.rms : 0.0;
      out << "\n" << std::string(60, '=') << "\ncomputed torque vs PID-only at the same bandwidth: peak error "
          << std::setprecision(4) << results[0].error.max << " vs " << results[1].error.max << " deg (" << std::setprecision(3)
          << pk << "x lower), rms " << std::setprecision(4) << results[0].error.rms << " vs " << results[1].error.rms
          << " deg (" << std::setprecision(3) << rm << "x lower)\n";
    }
  }
  if (!output_written(out, err, "sim")) return 3;
  return met ? 0 : 1;
}

}  // namespace gimbal::cli
