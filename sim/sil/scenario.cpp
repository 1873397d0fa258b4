// TOML scenario reader (toml++): strict, every key checked for type, range and spelling.
#include "scenario.hpp"

#include "host/toml_reader.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>

namespace gimbal::sil {
namespace {

using host::toml_read::Reader;

/// A per-joint setting: one number, or an array with one number per joint.
PerJoint per_joint(Reader& r, const std::string& key, const PerJoint& def, double lo, double hi, bool lo_open = false) {
  return host::read_per_joint(r, key, def, lo, hi, lo_open);
}

constexpr double kHuge = 1e12;

}  // namespace

namespace {

Scenario parse(const std::string& text, const std::string& file) {
  const toml::table root = host::toml_read::parse(text, file);
  Scenario sc;
  sc.file = file;
  Reader r(root, "", sc.file);
  sc.name = r.string("name", std::filesystem::path(file).stem().string());
  sc.model = r.string("model", "");
  if (sc.model.empty()) r.fail(r.node("model"), "model", "is required: the URDF file of the gimbal");
  sc.model_line = r.line_of("model");
  {
    std::filesystem::path m(sc.model);
    if (m.is_relative()) m = std::filesystem::path(file).parent_path() / m;
    sc.model = m.lexically_normal().string();
    if (!std::filesystem::exists(sc.model)) r.fail(r.node("model"), "model", "file not found: " + sc.model);
  }
  sc.tool = r.string("tool", "");
  sc.duration = r.number("duration", sc.duration, 0, 1e6, true);
  sc.startup = r.number("startup", sc.startup, 0, 1e4);
  sc.seed = std::uint64_t(r.integer("seed", 1, 0, std::numeric_limits<std::int64_t>::max()));
  sc.initial_joints_deg = r.numbers<3>("initial_joints_deg", sc.initial_joints_deg, -360, 360);

  if (auto t = r.table("rates")) {
    sc.control_hz = t->number("control_hz", sc.control_hz, 50, 100000);
    sc.plant_hz = t->number("plant_hz", sc.plant_hz, 50, 1e6);
    if (sc.plant_hz < sc.control_hz) t->fail(t->node("plant_hz"), "plant_hz", "must be at least control_hz");
    const double ratio = sc.plant_hz / sc.control_hz;
    if (std::abs(ratio - std::round(ratio)) > 1e-9)
      t->fail(t->node("plant_hz"), "plant_hz", "must be a whole multiple of control_hz");
    t->finish();
  }
  if (auto t = r.table("controller")) {
    host::read_controller_settings(*t, sc);
    t->finish();
  }
  if (auto t = r.table("mismatch")) {
    sc.mismatch_inertia = t->number("inertia", sc.mismatch_inertia, 0, 0.9);
    sc.mismatch_mass = t->number("mass", sc.mismatch_mass, 0, 0.9);
    sc.mismatch_com = t->number("com_offset", sc.mismatch_com, 0, 0.1);
    t->finish();
  }
  if (auto t = r.table("base")) {
    sc.attitude_deg = t->numbers<3>("attitude_deg", sc.attitude_deg, -180, 180);
    sc.spinup = t->number("spinup", sc.spinup, 0, 1e4);
    if (auto v = t->table("vibration")) {
      sc.vibration_angular_rms_dps = v->numbers<3>("angular_rms_dps", sc.vibration_angular_rms_dps, 0, 1e4);
      sc.vibration_linear_rms = v->numbers<3>("linear_rms", sc.vibration_linear_rms, 0, 1e4);
      sc.vibration_band_hz = v->numbers<2>("band_hz", sc.vibration_band_hz, 0, 1e5);
      if (!(sc.vibration_band_hz[0] > 0 && sc.vibration_band_hz[0] < sc.vibration_band_hz[1]))
        v->fail(v->node("band_hz"), "band_hz", "must be [low, high] with 0 < low < high");
      sc.vibration_tones = int(v->integer("tones", sc.vibration_tones, 1, 32));
      v->finish();
    }
    if (auto g = t->table("gust")) {
      sc.gust_angle_rms_deg = g->numbers<3>("angle_rms_deg", sc.gust_angle_rms_deg, 0, 90);
      sc.gust_linear_rms = g->numbers<3>("linear_rms", sc.gust_linear_rms, 0, 1e3);
      sc.gust_band_hz = g->numbers<2>("band_hz", sc.gust_band_hz, 0, 1e4);
      if (!(sc.gust_band_hz[0] > 0 && sc.gust_band_hz[0] < sc.gust_band_hz[1]))
        g->fail(g->node("band_hz"), "band_hz", "must be [low, high] with 0 < low < high");
      g->finish();
    }
    for (Reader& m : t->tables("maneuver")) {
      ManeuverSpec s;
      s.kind = m.choice("kind", "", {"yaw_rate_step", "roll_swing", "pitch_swing", "linear_acceleration"});
      s.start = m.number("start", 0, -1e6, 1e6);
      s.duration = m.number("duration", 0, 0, 1e6, true);
      s.ramp = m.number("ramp", s.ramp, 0, 1e6);
      s.amplitude = m.number("amplitude", 0, -1e5, 1e5);
      s.frequency_hz = m.number("frequency_hz", 0, 0, 1e4);
      s.direction = m.numbers<3>("direction", s.direction, -1e6, 1e6);
      if ((s.kind == "roll_swing" || s.kind == "pitch_swing") && !(s.frequency_hz > 0))
        m.fail(m.node("frequency_hz"), "frequency_hz", "a swing needs a frequency > 0");
      if (s.kind == "linear_acceleration" &&
          std::sqrt(s.direction[0] * s.direction[0] + s.direction[1] * s.direction[1] + s.direction[2] * s.direction[2]) < 1e-9)
        m.fail(m.node("direction"), "direction", "must not be zero");
      m.finish();
      sc.maneuvers.push_back(s);
    }
    if (sc.maneuvers.size() > 16) t->fail(t->node("maneuver"), "maneuver", "at most 16 maneuvers");
    t->finish();
  }
  int imu_line = 0;
  if (auto t = r.table("imu")) {
    imu_line = t->line_of("rate_hz");
    sc.imu_rate_hz = t->number("rate_hz", sc.imu_rate_hz, 0, 1e5, true);
    sc.imu_latency_ms = t->number("latency_ms", sc.imu_latency_ms, 0, 1000);
    sc.gyro_noise_density_dps = t->number("gyro_noise_density_dps", sc.gyro_noise_density_dps, 0, 100);
    sc.gyro_bias_sigma_dps = t->number("gyro_bias_sigma_dps", sc.gyro_bias_sigma_dps, 0, 1000);
    sc.gyro_bias_walk_dps = t->number("gyro_bias_walk_dps", sc.gyro_bias_walk_dps, 0, 100);
    sc.accel_noise_density_ug = t->number("accel_noise_density_ug", sc.accel_noise_density_ug, 0, 1e6);
    sc.accel_bias_sigma = t->number("accel_bias_sigma", sc.accel_bias_sigma, 0, 100);
    sc.quantise = t->boolean("quantise", sc.quantise);
    t->finish();
  }
  if (auto t = r.table("encoder")) {
    sc.counts_per_rev = std::uint32_t(t->integer("counts_per_rev", sc.counts_per_rev, 0, 1 << 30));
    sc.encoder_velocity = t->choice("velocity", sc.encoder_velocity, {"difference", "true"});
    t->finish();
  }
  if (auto t = r.table("motor")) {
    sc.motor_torque_limit = per_joint(*t, "torque_limit", sc.motor_torque_limit, 0, kHuge);
    sc.motor_bandwidth_hz = per_joint(*t, "bandwidth_hz", sc.motor_bandwidth_hz, 0, 1e6);
    sc.motor_viscous = per_joint(*t, "viscous", sc.motor_viscous, 0, 1e3);
    sc.motor_coulomb = per_joint(*t, "coulomb", sc.motor_coulomb, 0, 1e3);
    sc.motor_cogging = per_joint(*t, "cogging", sc.motor_cogging, 0, 1e3);
    sc.cogging_cycles = int(t->integer("cogging_cycles", sc.cogging_cycles, 1, 1000));
    t->finish();
  }
  if (auto t = r.table("autopilot")) {
    sc.autopilot = t->boolean("enabled", true);
    sc.autopilot_rate_hz = t->number("rate_hz", sc.autopilot_rate_hz, 0, 10000, true);
    sc.autopilot_latency_ms = t->number("latency_ms", sc.autopilot_latency_ms, 0, 1000);
    sc.autopilot_acceleration_noise = t->number("acceleration_noise", sc.autopilot_acceleration_noise, 0, 100);
    sc.autopilot_rate = t->boolean("send_rate", sc.autopilot_rate);
    sc.autopilot_rate_noise_dps = t->number("rate_noise_dps", sc.autopilot_rate_noise_dps, 0, 100);
    t->finish();
  }
  for (Reader& c : r.tables("command")) {
    CommandSpec s;
    s.line = c.line();
    s.at = c.number("at", 0, 0, 1e6);
    s.action = c.choice("action", "mode", {"mode", "clear_fault", "start", "stop"});
    s.mode = c.choice("mode", "lock", {"lock", "follow", "fpv", "rate", "angle", "recenter"});
    s.pan_dps = c.number("pan_dps", 0, -1e4, 1e4);
    s.tilt_dps = c.number("tilt_dps", 0, -1e4, 1e4);
    s.roll_dps = c.number("roll_dps", 0, -1e4, 1e4);
    if (c.node("quaternion_wxyz") != nullptr) {
      const auto q = c.numbers<4>("quaternion_wxyz", {1, 0, 0, 0}, -1e3, 1e3);
      if (std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]) < 1e-6)
        c.fail(c.node("quaternion_wxyz"), "quaternion_wxyz", "must not be zero");
      s.quaternion_wxyz = q;
    }
    if (c.node("attitude_deg") != nullptr) s.attitude_deg = c.numbers<3>("attitude_deg", {0, 0, 0}, -360, 360);
    if (s.quaternion_wxyz && s.attitude_deg)
      c.fail(c.node("attitude_deg"), "attitude_deg", "give either quaternion_wxyz or attitude_deg, not both");
    if (s.action == "mode" && s.mode == "angle" && !s.quaternion_wxyz && !s.attitude_deg)
      c.fail(nullptr, "mode", "an angle command needs quaternion_wxyz or attitude_deg");
    s.frame = c.choice("frame", "world", {"world", "vehicle"});
    s.follow_pitch = c.boolean("follow_pitch", false);
    s.after = c.choice("after", "lock", {"lock", "follow", "fpv"});
    c.finish();
    sc.commands.push_back(s);
  }
  for (Reader& f : r.tables("fault")) {
    FaultSpec s;
    s.kind = f.choice("kind", "", {"imu_stop", "joint_stop", "motor_error"});
    s.joint = int(f.integer("joint", 1, 1, 7));
    s.start = f.number("start", 0, 0, 1e6);
    s.end = f.number("end", 1e6, 0, 1e6);
    if (s.end <= s.start) f.fail(f.node("end"), "end", "must be after start");
    s.code = std::uint32_t(f.integer("code", 1, 0, 0xFFFFFFFFll));
    f.finish();
    sc.faults.push_back(s);
  }
  if (sc.faults.size() > 8) r.fail(r.node("fault"), "fault", "at most 8 faults");
  if (auto t = r.table("scoring")) {
    sc.settle_tolerance_deg = t->number("settle_tolerance_deg", sc.settle_tolerance_deg, 0, 180, true);
    t->finish();
  }
  if (auto t = r.table("expect")) {
    if (t->node("peak_error_deg")) sc.expect.peak_error_deg = t->number("peak_error_deg", 0, 0, 360, true);
    if (t->node("rms_error_deg")) sc.expect.rms_error_deg = t->number("rms_error_deg", 0, 0, 360, true);
    if (t->node("p99_error_deg")) sc.expect.p99_error_deg = t->number("p99_error_deg", 0, 0, 360, true);
    sc.expect.faults = t->strings("faults");
    if (t->node("final_state")) sc.expect.final_state = t->choice("final_state", "active", {"inactive", "active", "fault"});
    t->finish();
  }
  r.finish();
  const double calib_end = sc.calibration + 0.05;
  if (sc.startup < calib_end + sc.spinup)
    r.fail(r.node("startup"), "startup",
           "must leave room for the gyro calibration at rest (controller.estimator.calibration) and the spin-up "
           "(base.spinup): at least " + std::to_string(calib_end + sc.spinup) + " s");
  // The levelling at rest is cut to what the start-up leaves before the spin-up: it must not run
  // on into the rotors' vibration and the gusts (a file written for a shorter start-up still runs).
  const double room = sc.startup - calib_end - sc.spinup;
  if (sc.levelling > room) sc.levelling = room > 0 ? room : 0;
  {
    // The supervisor's IMU watchdog counts from a sample's timestamp: the latency, the gap to
    // the next sample and one tick's wait for it must fit in imu_timeout, or the loop faults
    // on every healthy gap (a 100 Hz IMU against the 5 ms default).
    const double worst_age = sc.imu_latency_ms * 1e-3 + 1.0 / sc.imu_rate_hz + 1.0 / sc.control_hz;
    if (worst_age > sc.imu_timeout * (1 + 1e-9)) {
      if (imu_line == 0) imu_line = r.node("controller") != nullptr ? r.line_of("controller") : 1;
      std::ostringstream s;
      s << file << ':' << imu_line << ": imu.rate_hz: " << sc.imu_rate_hz << " Hz with imu.latency_ms "
        << sc.imu_latency_ms << " leaves samples up to " << worst_age * 1e3
        << " ms old at a " << sc.control_hz << " Hz tick, longer than controller.imu_timeout ("
        << sc.imu_timeout * 1e3 << " ms): the supervisor would fault on every healthy gap; raise imu_timeout or the IMU rate";
      throw ScenarioError(s.str());
    }
  }
  for (const CommandSpec& c : sc.commands)
    if (c.at > sc.duration) {
      std::ostringstream s;
      s << file << ':' << c.line << ": command.at: " << c.at << " s is after the end of the run (" << sc.duration << " s)";
      throw ScenarioError(s.str());
    }
  return sc;
}

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& file) {
  try {
    return parse(text, file);
  } catch (const host::toml_read::Error& e) {
    throw ScenarioError(e.what());
  }
}

std::vector<std::string> scenario_warnings(const Scenario& sc) {
  std::vector<std::string> w;
  bool vibration = false;
  for (int a = 0; a < 3; ++a)
    vibration = vibration || sc.vibration_angular_rms_dps[std::size_t(a)] > 0 || sc.vibration_linear_rms[std::size_t(a)] > 0;
  if (vibration && sc.vibration_band_hz[1] > sc.imu_rate_hz / 2) {
    std::ostringstream s;
    s << "imu.rate_hz: rotor vibration up to " << sc.vibration_band_hz[1] << " Hz is above the IMU's Nyquist frequency ("
      << sc.imu_rate_hz / 2 << " Hz): it aliases into the attitude estimate (docs/scenarios.md); an IMU's own "
      << "filter takes out only part of it";
    w.push_back(s.str());
  }
  return w;
}

std::vector<std::string> can_warnings(const Scenario& sc, double raw_imu_rate_hz) {
  std::vector<std::string> w;
  if (raw_imu_rate_hz > 0 && sc.imu_rate_hz < 2 * raw_imu_rate_hz) {
    std::ostringstream s;
    s << "imu.rate_hz: the IMU samples at " << sc.imu_rate_hz << " Hz, below twice its RawIMU rate ("
      << raw_imu_rate_hz << " Hz): each RawIMU then carries one or two sensor samples, the newest up to a "
      << "sample period old, and the rate loop's delay grows by up to that period; at a 333 Hz loop it may ring "
      << "(docs/performance.md, a continuous yaw on MIT drives): sample at twice the RawIMU rate or more";
    w.push_back(s.str());
  }
  return w;
}

Scenario load_scenario(const std::string& path) {
  std::string text;
  try {
    text = host::toml_read::read_file(path, "scenario");
  } catch (const host::toml_read::Error& e) {
    throw ScenarioError(e.what());
  }
  return parse_scenario(text, path);
}

}  // namespace gimbal::sil
