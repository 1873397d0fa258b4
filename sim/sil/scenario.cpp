// TOML scenario reader (toml++): strict, every key checked for type, range and spelling.
#include "scenario.hpp"

#include <toml++/toml.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <set>
#include <sstream>

namespace gimbal::sil {
namespace {

class Reader {
 public:
  Reader(const toml::table& table, std::string prefix, const std::string& file)
      : table_(table), prefix_(std::move(prefix)), file_(file) {}

  [[noreturn]] void fail(const toml::node* node, const std::string& key, const std::string& why) const {
    std::ostringstream s;
    const toml::source_region& src = node != nullptr ? node->source() : table_.source();
    s << file_ << ':' << src.begin.line << ": " << full(key) << ": " << why;
    throw ScenarioError(s.str());
  }

  double number(const std::string& key, double def, double lo, double hi, bool lo_open = false) {
    const toml::node* n = get(key);
    if (n == nullptr) return def;
    return as_number(n, key, lo, hi, lo_open);
  }
  std::int64_t integer(const std::string& key, std::int64_t def, std::int64_t lo, std::int64_t hi) {
    const toml::node* n = get(key);
    if (n == nullptr) return def;
    const auto v = n->value<std::int64_t>();
    if (!n->is_integer() || !v) fail(n, key, "must be an integer");
    if (*v < lo || *v > hi) fail(n, key, "must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
    return *v;
  }
  bool boolean(const std::string& key, bool def) {
    const toml::node* n = get(key);
    if (n == nullptr) return def;
    if (!n->is_boolean()) fail(n, key, "must be true or false");
    return *n->value<bool>();
  }
  std::string string(const std::string& key, const std::string& def) {
    const toml::node* n = get(key);
    if (n == nullptr) return def;
    if (!n->is_string()) fail(n, key, "must be a string");
    return *n->value<std::string>();
  }
  std::string choice(const std::string& key, const std::string& def, std::initializer_list<const char*> allowed) {
    const toml::node* n = get(key);
    const std::string v = string(key, def);
    for (const char* a : allowed)
      if (v == a) return v;
    std::string list;
    for (const char* a : allowed) list += std::string(list.empty() ? "" : ", ") + a;
    fail(n, key, "must be one of " + list + " (got \"" + v + "\")");
  }
  template <std::size_t K>
  std::array<double, K> numbers(const std::string& key, const std::array<double, K>& def, double lo, double hi) {
    const toml::node* n = get(key);
    if (n == nullptr) return def;
    const toml::array* a = n->as_array();
    if (a == nullptr || a->size() != K) fail(n, key, "must be an array of " + std::to_string(K) + " numbers");
    std::array<double, K> out{};
    for (std::size_t i = 0; i < K; ++i) out[i] = as_number(a->get(i), key + "[" + std::to_string(i) + "]", lo, hi, false);
    return out;
  }
  PerJoint per_joint(const std::string& key, const PerJoint& def, double lo, double hi, bool lo_open = false) {
    const toml::node* n = get(key);
    if (n == nullptr) return def;
    PerJoint p;
    if (const toml::array* a = n->as_array()) {
      if (a->empty()) fail(n, key, "must be a number or an array with one number per joint");
      for (std::size_t i = 0; i < a->size(); ++i)
        p.values.push_back(as_number(a->get(i), key + "[" + std::to_string(i) + "]", lo, hi, lo_open));
    } else {
      p.values.push_back(as_number(n, key, lo, hi, lo_open));
    }
    per_joint_nodes_.emplace_back(key, n);
    return p;
  }
  std::optional<std::vector<std::string>> strings(const std::string& key) {
    const toml::node* n = get(key);
    if (n == nullptr) return std::nullopt;
    const toml::array* a = n->as_array();
    if (a == nullptr) fail(n, key, "must be an array of strings");
    std::vector<std::string> v;
    for (const auto& e : *a) {
      if (!e.is_string()) fail(&e, key, "must be an array of strings");
      v.push_back(*e.value<std::string>());
    }
    return v;
  }
  std::optional<Reader> table(const std::string& key) {
    const toml::node* n = get(key);
    if (n == nullptr) return std::nullopt;
    if (!n->is_table()) fail(n, key, "must be a table");
    return Reader(*n->as_table(), full(key), file_);
  }
  std::vector<Reader> tables(const std::string& key) {
    const toml::node* n = get(key);
    std::vector<Reader> out;
    if (n == nullptr) return out;
    const toml::array* a = n->as_array();
    if (a == nullptr || !a->is_array_of_tables()) fail(n, key, "must be an array of tables ([[" + full(key) + "]])");
    for (std::size_t i = 0; i < a->size(); ++i) {
      const toml::node* e = a->get(i);
      const toml::table* t = e != nullptr ? e->as_table() : nullptr;
      if (t == nullptr) fail(e, key, "must be an array of tables");
      out.emplace_back(*t, full(key) + "[" + std::to_string(i) + "]", file_);
    }
    return out;
  }
  /// Unknown keys are errors (a misspelt key silently ignored is a wrong simulation).
  void finish() const {
    for (const auto& [k, v] : table_) {
      const std::string key(k.str());
      if (used_.count(key) == 0) fail(&v, key, "unknown key");
    }
  }
  const toml::node* node(const std::string& key) const { return table_.get(key); }
  int line() const { return int(table_.source().begin.line); }
  std::string full(const std::string& key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  const std::vector<std::pair<std::string, const toml::node*>>& per_joint_nodes() const { return per_joint_nodes_; }

 private:
  const toml::node* get(const std::string& key) {
    used_.insert(key);
    return table_.get(key);
  }
  double as_number(const toml::node* n, const std::string& key, double lo, double hi, bool lo_open) const {
    if (n == nullptr || !(n->is_integer() || n->is_floating_point())) fail(n, key, "must be a number");
    const double v = *n->value<double>();
    if (!std::isfinite(v)) fail(n, key, "must be finite");
    if (v < lo || (lo_open && v <= lo) || v > hi) {
      std::ostringstream s;
      s << "must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "] (got " << v << ")";
      fail(n, key, s.str());
    }
    return v;
  }

  const toml::table& table_;
  std::string prefix_;
  const std::string& file_;
  std::set<std::string> used_;
  std::vector<std::pair<std::string, const toml::node*>> per_joint_nodes_;
};

constexpr double kHuge = 1e12;

}  // namespace

Scenario parse_scenario(const std::string& text, const std::string& file) {
  toml::table root;
  try {
    root = toml::parse(text, file);
  } catch (const toml::parse_error& e) {
    std::ostringstream s;
    s << file << ':' << e.source().begin.line << ": TOML syntax: " << e.description();
    throw ScenarioError(s.str());
  }
  Scenario sc;
  sc.file = file;
  Reader r(root, "", sc.file);
  sc.name = r.string("name", std::filesystem::path(file).stem().string());
  sc.model = r.string("model", "");
  if (sc.model.empty()) r.fail(r.node("model"), "model", "is required: the URDF file of the gimbal");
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
    sc.rate_law = t->choice("rate_law", sc.rate_law, {"computed_torque", "pid_only"});
    sc.pose_law = t->choice("pose_law", sc.pose_law, {"tool", "spatial"});
    sc.rate_natural_frequency_hz = t->number("rate_natural_frequency_hz", sc.rate_natural_frequency_hz, 0, kHuge, true);
    sc.rate_damping = t->number("rate_damping", sc.rate_damping, 0, 5, true);
    sc.pose_bandwidth_hz = t->number("pose_bandwidth_hz", sc.pose_bandwidth_hz, 0, kHuge, true);
    sc.torque_limit = t->per_joint("torque_limit", sc.torque_limit, 0, kHuge, true);
    sc.angular_accel_feedforward = t->boolean("angular_accel_feedforward", sc.angular_accel_feedforward);
    sc.friction_feedforward = t->boolean("friction_feedforward", sc.friction_feedforward);
    sc.fault_action = t->choice("fault_action", sc.fault_action, {"torque_off", "hold"});
    sc.auto_recover = t->boolean("auto_recover", sc.auto_recover);
    sc.recovery_time = t->number("recovery_time", sc.recovery_time, 0, 1e4);
    sc.imu_timeout = t->number("imu_timeout", sc.imu_timeout, 0, 10, true);
    sc.joint_timeout = t->number("joint_timeout", sc.joint_timeout, 0, 10, true);
    sc.runaway_error_deg = t->number("runaway_error_deg", sc.runaway_error_deg, 0, 180, true);
    sc.runaway_time = t->number("runaway_time", sc.runaway_time, 0, 1e4, true);
    if (auto e = t->table("estimator")) {
      sc.crossover_hz = e->number("crossover_hz", sc.crossover_hz, 0, kHuge, true);
      sc.bias_crossover_hz = e->number("bias_crossover_hz", sc.bias_crossover_hz, 0, kHuge);
      sc.accel_gate = e->number("accel_gate", sc.accel_gate, 0, 10, true);
      sc.rate_gate = e->number("rate_gate", sc.rate_gate, 0, kHuge, true);
      sc.calibration = e->number("calibration", sc.calibration, 0, 1e4);
      sc.base_accel_filter_hz = e->number("base_accel_filter_hz", sc.base_accel_filter_hz, 0, kHuge, true);
      sc.base_angular_accel_filter_hz =
          e->number("base_angular_accel_filter_hz", sc.base_angular_accel_filter_hz, 0, kHuge, true);
      e->finish();
    }
    if (auto s = t->table("setpoint")) {
      sc.max_rate_dps = s->number("max_rate_dps", sc.max_rate_dps, 0, kHuge, true);
      sc.max_acceleration_dps2 = s->number("max_acceleration_dps2", sc.max_acceleration_dps2, 0, kHuge, true);
      sc.follow_deadband_deg = s->number("follow_deadband_deg", sc.follow_deadband_deg, 0, 180);
      sc.follow_time_constant = s->number("follow_time_constant", sc.follow_time_constant, 0, 1e4);
      sc.fpv_time_constant = s->number("fpv_time_constant", sc.fpv_time_constant, 0, 1e4);
      s->finish();
    }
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
  if (auto t = r.table("imu")) {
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
    sc.motor_torque_limit = t->per_joint("torque_limit", sc.motor_torque_limit, 0, kHuge);
    sc.motor_bandwidth_hz = t->per_joint("bandwidth_hz", sc.motor_bandwidth_hz, 0, 1e6);
    sc.motor_viscous = t->per_joint("viscous", sc.motor_viscous, 0, 1e3);
    sc.motor_coulomb = t->per_joint("coulomb", sc.motor_coulomb, 0, 1e3);
    sc.motor_cogging = t->per_joint("cogging", sc.motor_cogging, 0, 1e3);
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
  for (const CommandSpec& c : sc.commands)
    if (c.at > sc.duration) {
      std::ostringstream s;
      s << file << ':' << c.line << ": command.at: " << c.at << " s is after the end of the run (" << sc.duration << " s)";
      throw ScenarioError(s.str());
    }
  return sc;
}

Scenario load_scenario(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(path + ": cannot open the scenario file");
  std::ostringstream s;
  s << in.rdbuf();
  return parse_scenario(s.str(), path);
}

}  // namespace gimbal::sil
