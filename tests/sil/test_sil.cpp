// The SIL runner and `gimbal sim`: scenario errors name the file, line and key; runs are
// deterministic; float and double agree; the shipped scenarios meet their expectations; the
// CLI's exit codes and JSON.
#include "host/can_config.hpp"
#include "sil/plant_setup.hpp"
#include "sil/runner.hpp"
#include "sim_command.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

namespace {

using namespace gimbal;
const std::string kSource = GIMBAL_SOURCE_DIR;
const std::string kModel = kSource + "/sim/models/gimbal_yrp.urdf";

std::string read_text(const std::string& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

/// The shipped model with each {from, to} edit made (each must occur in it), written to a
/// temporary file of that name: its path, or "" with a test failure when an edit does not apply.
std::string edited_model(const std::string& name, const std::vector<std::pair<std::string, std::string>>& edits) {
  std::string urdf = read_text(kModel);
  for (const auto& [from, to] : edits) {
    const auto at = urdf.find(from);
    if (at == std::string::npos) {
      ADD_FAILURE() << "not in " << kModel << ": " << from;
      return "";
    }
    urdf.replace(at, from.size(), to);
  }
  const std::string path = (std::filesystem::temp_directory_path() / name).string();
  std::ofstream(path) << urdf;
  return path;
}

/// The shipped model with its yaw limited to +-limit rad (edited_model).
std::string limited_yaw_model(const std::string& name, const std::string& limit) {
  return edited_model(name, {{"<joint name=\"yaw_joint\" type=\"continuous\">", "<joint name=\"yaw_joint\" type=\"revolute\">"},
                             {"<limit effort=\"0.8\" velocity=\"15.0\"/>",
                              "<limit lower=\"-" + limit + "\" upper=\"" + limit + "\" effort=\"0.8\" velocity=\"15.0\"/>"}});
}

std::string base_scenario() {
  return "model = \"" + kModel + "\"\nduration = 0.5\nstartup = 4.6\n[controller.estimator]\ncalibration = 2.0\n";
}

struct BadCase {
  std::string text, expect;  // expect: a fragment the message must contain
};

TEST(Scenario, ErrorsNameTheLineTheKeyAndWhy) {
  const std::vector<BadCase> cases = {
      {"duration = 1\n", "model: is required"},
      {"model = \"nowhere.urdf\"\n", "model: file not found"},
      {base_scenario() + "[rates]\ncontrol_hz = 1000\nplant_hz = 1500\n", "rates.plant_hz: must be a whole multiple"},
      {base_scenario() + "[controller]\nrate_law = \"fuzzy\"\n", "controller.rate_law: must be one of computed_torque, pid_only"},
      {base_scenario() + "[controller]\nrate_damping = -1\n", "controller.rate_damping: must be in"},
      {base_scenario() + "[controller]\nrate_dampign = 0.7\n", "controller.rate_dampign: unknown key"},
      {base_scenario() + "[base.vibration]\nband_hz = [200, 80]\n", "base.vibration.band_hz: must be [low, high]"},
      {base_scenario() + "[[base.maneuver]]\nkind = \"roll_swing\"\nduration = 1\namplitude = 5\n", "frequency_hz: a swing needs"},
      {base_scenario() + "[imu]\nrate_hz = \"fast\"\n", "imu.rate_hz: must be a number"},
      {base_scenario() + "[[command]]\nat = 0.1\nmode = \"angle\"\n", "an angle command needs"},
      {base_scenario() + "[[command]]\nat = 9\n", "after the end of the run"},
      {base_scenario() + "[[fault]]\nkind = \"imu_stop\"\nstart = 1\nend = 0.5\n", "fault[0].end: must be after start"},
      {"seed = 1\nseed = 2\n", "TOML syntax"},  // a redefined key
      {"model = \"" + kModel + "\"\nstartup = 0.5\n", "startup: must leave room"},
      // A 100 Hz IMU against the 5 ms watchdog: every healthy gap would be a fault.
      {base_scenario() + "[imu]\nrate_hz = 100\n", "imu.rate_hz: 100 Hz with imu.latency_ms 0 leaves samples up to 11 ms"},
      {base_scenario() + "[imu]\nlatency_ms = 4.5\n", "longer than controller.imu_timeout (5 ms)"},
      {base_scenario() + "imu_latency = 0.5\n", "controller.estimator.imu_latency: must be in [0, 0.1]"},
      {base_scenario() + "latency_compensation = 1\n", "controller.estimator.latency_compensation: must be"},
      {base_scenario() + "accel_bias_sigma = -0.1\n", "controller.estimator.accel_bias_sigma: must be in [0, 10]"},
      {base_scenario() + "vehicle_accel_density = 0\n", "controller.estimator.vehicle_accel_density: must be in (0"},
      {base_scenario() + "[controller]\nbias_probe_deg = 200\n", "controller.bias_probe_deg: must be in [0, 120]"},
      {base_scenario() + "[motor]\nviscous = [0.1, 0.2]\n", ""},  // caught at run time (joint count)
  };
  for (std::size_t i = 0; i + 1 < cases.size(); ++i) {
    try {
      sil::parse_scenario(cases[i].text, "bad.toml");
      ADD_FAILURE() << "case " << i << " was accepted";
    } catch (const sil::ScenarioError& e) {
      const std::string m = e.what();
      EXPECT_NE(m.find(cases[i].expect), std::string::npos) << "case " << i << ": " << m;
      EXPECT_EQ(m.rfind("bad.toml:", 0), 0u) << "case " << i << " does not start with file:line: " << m;
    }
  }
  // Per-joint arrays of the wrong length: refused when the model's joint count is known.
  const sil::Scenario sc = sil::parse_scenario(cases.back().text, "bad.toml");
  EXPECT_THROW(sil::run_scenario(sc), sil::ScenarioError);
  // A model the SIL does not run (6 joints): found when it is loaded, named at its line.
  const sil::Scenario arm = sil::parse_scenario("\nmodel = \"" + kSource + "/tests/models/arm6.urdf\"\n", "bad.toml");
  try {
    sil::run_scenario(arm);
    ADD_FAILURE() << "a 6-joint model was run";
  } catch (const sil::ScenarioError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("bad.toml:2: model ", 0), 0u) << e.what();
    EXPECT_NE(std::string(e.what()).find("has 6 moving joints"), std::string::npos) << e.what();
  }
  // Differentiators slower than the aid record allows (0.13 + 0.08 s late): refused by name, as
  // the controller's validation finds it; 40 and 40 Hz (10.4 ms) run.
  const sil::Scenario slow = sil::parse_scenario(base_scenario() + "base_angular_accel_filter_hz = 2\nbase_rate_filter_hz = 2\n", "slow.toml");
  try {
    sil::run_scenario(slow);
    ADD_FAILURE() << "0.21 s of differentiator delay was run";
  } catch (const sil::ScenarioError& e) {
    EXPECT_NE(std::string(e.what()).find("base_rate_filter_hz: the differentiators' delay"), std::string::npos) << e.what();
  }
}

// A file written for a shorter start-up (the 3 s of before the levelling) still loads: the
// levelling is cut to what is left before the spin-up, and not run on into the rotors.
TEST(Scenario, LevellingIsCutToWhatTheStartupLeaves) {
  const sil::Scenario old = sil::parse_scenario("model = \"" + kModel + "\"\nstartup = 3.0\n", "old.toml");
  EXPECT_NEAR(old.levelling, 3.0 - 2.0 - 0.05 - 0.5, 1e-12);
  const sil::Scenario none = sil::parse_scenario("model = \"" + kModel + "\"\nstartup = 2.55\n", "none.toml");
  EXPECT_EQ(none.levelling, 0.0);
  const sil::Scenario whole = sil::parse_scenario("model = \"" + kModel + "\"\n", "default.toml");
  EXPECT_EQ(whole.levelling, 5.0);
}

sil::RunResult short_run(std::uint64_t seed, bool use_float = false, const std::string& law = "computed_torque") {
  sil::Scenario sc = sil::parse_scenario(base_scenario() +
                                             "[base.vibration]\nangular_rms_dps = [1, 1, 0.5]\nlinear_rms = [0.5, 0.5, 1]\n",
                                         "short.toml");
  sc.seed = seed;
  sil::RunOptions o;
  o.use_float = use_float;
  o.rate_law = law;
  return sil::run_scenario(sc, o);
}

TEST(Runner, SameSeedSameRunDifferentSeedDifferentRun) {
  const sil::RunResult a = short_run(7), b = short_run(7), c = short_run(8);
  ASSERT_TRUE(a.active_at.has_value());
  EXPECT_EQ(a.error.rms, b.error.rms);
  EXPECT_EQ(a.error.max, b.error.max);
  EXPECT_EQ(a.torque_rms, b.torque_rms);
  EXPECT_NE(a.error.rms, c.error.rms);
}

// --log writes what the run computes and changes nothing of it: the log's and the autopilot's
// samples of the base motion do not touch the plant's tone sequence (ToneSum::direct), whose
// round-off the closed loop would grow into a different run (lookdown_pan's peak moved from
// 0.1001 to 0.1037 deg with --log before).
TEST(Runner, LoggingDoesNotChangeTheRun) {
  sil::Scenario sc = sil::parse_scenario(base_scenario() +
                                             "[base.vibration]\nangular_rms_dps = [1, 1, 0.5]\nlinear_rms = [0.5, 0.5, 1]\n"
                                             "[autopilot]\nrate_hz = 50\nlatency_ms = 20\n",
                                         "logged.toml");
  sil::RunOptions plain;
  const sil::RunResult a = sil::run_scenario(sc, plain);
  std::ostringstream csv;
  sil::RunOptions logged;
  logged.log = &csv;
  const sil::RunResult b = sil::run_scenario(sc, logged);
  ASSERT_GT(csv.str().size(), 1000u);
  EXPECT_EQ(a.error.rms, b.error.rms);
  EXPECT_EQ(a.error.max, b.error.max);
  EXPECT_EQ(a.estimate_error.max, b.estimate_error.max);
  EXPECT_EQ(a.torque_rms, b.torque_rms);
  EXPECT_EQ(a.torque_step_rms, b.torque_step_rms);
  // The torque's tick-to-tick jitter, from the log's rows of the score (9 digits each).
  std::istringstream rows(csv.str());
  std::string line;
  std::getline(rows, line);  // header: t, state, mode, 5 errors, tau1..tau3, ...
  std::vector<double> sq(3, 0.0), prev(3, 0.0);
  int steps = -1;
  while (std::getline(rows, line)) {
    std::vector<double> v;
    std::stringstream cells(line);
    for (std::string c; std::getline(cells, c, ',');) v.push_back(std::stod(c));
    if (v[0] < -0.0005) continue;
    for (int i = 0; i < 3; ++i) {
      if (steps >= 0) sq[std::size_t(i)] += (v[std::size_t(8 + i)] - prev[std::size_t(i)]) * (v[std::size_t(8 + i)] - prev[std::size_t(i)]);
      prev[std::size_t(i)] = v[std::size_t(8 + i)];
    }
    ++steps;
  }
  ASSERT_GT(steps, 100);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_GT(b.torque_step_rms[i], 0.0);
    EXPECT_NEAR(std::sqrt(sq[i] / steps), b.torque_step_rms[i], 1e-6 * b.torque_max[i]) << i;
  }
}

// The full-stack path (`gimbal sim --can-config`): deterministic; every tick's three MIT
// commands reach the emulated drives and their replies come back; the error stays within a
// bound of the plain SIL at the same loop rate; a 2-axis model or --float is refused.
TEST(Runner, CanPathIsDeterministicAndClosesTheLoopOverTheBus) {
  const sil::Scenario sc = sil::load_scenario(kSource + "/tests/fullstack/hover_short.toml");
  sil::RunOptions o;
  sil::CanRunOptions c;
  c.file = "gimbal_vcan.toml";
  c.system = host::load_system_config<double, 3>(kSource + "/tests/fullstack/gimbal_vcan.toml");
  o.can = c;
  const sil::RunResult a = sil::run_scenario(sc, o), b = sil::run_scenario(sc, o);
  ASSERT_TRUE(a.can.has_value());
  EXPECT_EQ(a.error.rms, b.error.rms);
  EXPECT_EQ(a.can->hold_error.max, b.can->hold_error.max);
  EXPECT_TRUE(a.expectation_failures.empty()) << a.expectation_failures.front();
  EXPECT_EQ(a.final_state, "active");
  EXPECT_EQ(a.can->control_hz, 500.0);
  const double ticks = (sc.startup + sc.duration) * 500;
  // 3 MIT frames a tick (plus the enable frames), NodeStatus once a second.
  EXPECT_GE(double(a.can->frames_to_devices), 3 * ticks);
  EXPECT_LE(double(a.can->frames_to_devices), 3 * ticks + 20);
  // 3 replies a tick and RawIMU at 500 Hz (one FD frame), NodeStatus.
  EXPECT_GE(double(a.can->frames_to_firmware), 3 * ticks + (sc.startup + sc.duration) * 500 - 10);
  EXPECT_EQ(a.can->tx_refused, 0u);
  EXPECT_EQ(a.can->device_rejected, 0u);
  EXPECT_EQ(a.can->timeouts, 0u);
  // The plant's truth against the held orientation: close to the error against R_d.
  EXPECT_NEAR(a.can->hold_error.rms, a.error.rms, 0.01);
  sil::Scenario plain = sc;
  plain.control_hz = 500;
  const sil::RunResult p = sil::run_scenario(plain, {});
  EXPECT_FALSE(p.can.has_value());
  EXPECT_LT(a.error.rms, 1.5 * p.error.rms) << a.error.rms << " vs " << p.error.rms;
  EXPECT_LT(a.error.max, 1.5 * p.error.max);
  sil::RunOptions f = o;
  f.use_float = true;
  EXPECT_THROW(sil::run_scenario(sc, f), sil::ScenarioError);
}

#ifndef GIMBAL_SANITIZED_BUILD  // the sanitised build has the double runner only
// The float loop (what the MCU runs) tracks like the double one: same scenario, same seed.
TEST(Runner, FloatAndDoubleAgree) {
  const sil::RunResult d = short_run(11, false), f = short_run(11, true);
  ASSERT_TRUE(f.active_at.has_value());
  EXPECT_EQ(f.scalar, "float");
  EXPECT_LT(std::abs(f.error.rms - d.error.rms), 0.25 * d.error.rms + 0.002) << f.error.rms << " vs " << d.error.rms;
  EXPECT_LT(f.error.max, 3 * d.error.max + 0.01);
}
#endif

// The analysis scenarios (docs/performance.md) are not run here (they are measurements, not
// regressions), but they must stay valid files with a loadable model.
TEST(Scenario, AnalysisScenariosLoad) {
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(kSource + "/sim/scenarios/analysis"))
    if (e.path().extension() == ".toml") {
      const sil::Scenario sc = sil::load_scenario(e.path().string());
      EXPECT_TRUE(std::filesystem::exists(std::filesystem::path(e.path()).parent_path() / sc.model)) << e.path();
      ++n;
    }
  EXPECT_GE(n, 2);
}

// The run starts from the unpowered gimbal's rest pose, truly at rest, also on a chain whose
// joints gravity couples (nothing lined up, heavy links, friction smoothed): a pose that still
// creeps would be calibrated as gyro bias. Unpowered for 1 s on the still base, the plant must
// not move (from the per-joint Newton used before it moved at up to 0.2 rad/s).
TEST(Runner, UnpoweredStartPoseIsAtRestOnACoupledChain) {
  const sil::Scenario sc =
      sil::parse_scenario("model = \"" + kSource + "/tests/models/nonorthogonal3.urdf\"\n", "coupled.toml");
  const host::UrdfChain chain = host::load_urdf_file(sc.model, sc.tool);
  sil::ScenarioPlant<double, 3> p = sil::make_scenario_plant<double, 3>(sc, chain);
  const VecN<double, 3> q0 = p.plant->q();
  double fastest = 0;
  for (int k = 0; k < 1000; ++k) {
    p.plant->advance(1'000'000);
    fastest = std::max(fastest, p.plant->qd().cwiseAbs().maxCoeff());
  }
  EXPECT_LT(fastest, 1e-7) << "rad/s";
  EXPECT_LT((p.plant->q() - q0).cwiseAbs().maxCoeff(), 1e-7) << "rad";
}

// The start's recenter moves along the joints. The shipped model with a yaw limited to +-3 rad,
// at rest against that stop with roll and pitch far round (-172, -23, 78 deg): the shortest turn
// of the camera to the zero pose, which the recenter took before, pressed the yaw into its stop
// and drove roll and pitch into theirs, and the supervisor faulted (runaway) 0.5 s after the
// activation; each joint straight to zero is within its limits all the way.
TEST(Runner, TheStartsRecenterFromAFarPoseStaysWithinTheJointLimits) {
  const std::string path = limited_yaw_model("gimbal_limited_yaw_test.urdf", "3");
  ASSERT_FALSE(path.empty());
  const sil::Scenario sc = sil::parse_scenario(
      "model = \"" + path + "\"\nduration = 1.0\nstartup = 8.0\ninitial_joints_deg = [-170, 40, 110]\n", "far.toml");
  const sil::RunResult r = sil::run_scenario(sc, {});
  std::filesystem::remove(path);
  EXPECT_EQ(r.final_state, "active") << r.final_reason;
  EXPECT_EQ(r.events.size(), 1u) << "no fault: " << r.events.back().reason << " at " << r.events.back().t;
  EXPECT_LT(r.error.max, 0.05) << "deg";
  std::printf("recentered from (-172, -23, 78) deg: peak %.4f deg\n", r.error.max);
}

// A 2-axis (roll, tilt) gimbal: the shipped model with its yaw joint fixed. The vehicle turns
// through 240 deg (120 deg/s for 2 s) in lock: the camera cannot follow in heading, so the loop
// lets the heading go with the vehicle (Controller::follow_unreachable) and holds roll and tilt.
// Before, the heading error it could not remove grew until the supervisor faulted (runaway) at
// 1.6 s and the camera fell.
#ifndef GIMBAL_SANITIZED_BUILD  // the sanitised build runs 3-axis models only (CI time)
TEST(Runner, TwoAxisGimbalHoldsRollAndTiltWhileTheVehicleYaws) {
  const std::string path = edited_model(
      "gimbal_rp2_test.urdf", {{"<joint name=\"yaw_joint\" type=\"continuous\">", "<joint name=\"yaw_joint\" type=\"fixed\">"}});
  ASSERT_FALSE(path.empty());
  const sil::Scenario sc = sil::parse_scenario(
      "model = \"" + path + "\"\nduration = 3.5\nstartup = 4.6\n[controller.estimator]\ncalibration = 2.0\n"
      "[[base.maneuver]]\nkind = \"yaw_rate_step\"\nstart = 0.5\nduration = 2.0\nramp = 0.3\namplitude = 120\n",
      "rp2.toml");
  for (const bool use_float : {false, true}) {
    sil::RunOptions o;
    o.use_float = use_float;
    const sil::RunResult r = sil::run_scenario(sc, o);
    EXPECT_EQ(r.joints, 2);
    EXPECT_EQ(r.final_state, "active") << r.scalar << ": " << r.final_reason;
    ASSERT_EQ(r.events.size(), 1u) << r.scalar << ": " << r.events.back().state << " " << r.events.back().reason;
    EXPECT_LT(r.error.max, 0.12) << r.scalar << ", deg";
    EXPECT_LT(r.axis[0].max, 0.12) << r.scalar << ", roll, deg";
    EXPECT_LT(r.axis[1].max, 0.12) << r.scalar << ", tilt, deg";
    std::printf("%s: peak %.4f deg (roll %.4f, tilt %.4f, heading %.4f)\n", r.scalar.c_str(), r.error.max, r.axis[0].max,
                r.axis[1].max, r.axis[2].max);
  }
  std::filesystem::remove(path);
}
#endif

// A yaw limited to +-1.5 rad (86 deg) in lock while the vehicle turns 240 deg one way (120 deg/s
// for 2 s) and then 240 deg back: the yaw reaches its limit, is held there and lets the heading go
// with the vehicle (Controller::update_blocked), is released when the turn back brings the
// camera's reference inside its range, crosses it and is held at the other limit. Roll and tilt
// are held throughout. Before: the vehicle's turn drove the yaw past its limit, a runaway fault
// at 1.9 s (2.3 s in the manoeuvre scenario) and the camera fell.
TEST(Runner, ALimitedYawStopsAtItsLimitsAndLetsTheHeadingGo) {
  const std::string path = limited_yaw_model("gimbal_limited_yaw_90_test.urdf", "1.5");
  ASSERT_FALSE(path.empty());
  const sil::Scenario sc = sil::parse_scenario(
      "model = \"" + path + "\"\nduration = 5.5\nstartup = 4.6\n[controller.estimator]\ncalibration = 2.0\n"
      "[[base.maneuver]]\nkind = \"yaw_rate_step\"\nstart = 0.5\nduration = 2.0\nramp = 0.3\namplitude = 120\n"
      "[[base.maneuver]]\nkind = \"yaw_rate_step\"\nstart = 3.0\nduration = 2.0\nramp = 0.3\namplitude = -120\n",
      "limited_yaw.toml");
  const sil::RunResult r = sil::run_scenario(sc, {});
  std::filesystem::remove(path);
  EXPECT_EQ(r.final_state, "active") << r.final_reason;
  ASSERT_EQ(r.events.size(), 1u) << r.events.back().state << " " << r.events.back().reason << " at " << r.events.back().t;
  EXPECT_LT(r.error.max, 0.3) << "deg";
  EXPECT_LT(r.axis[0].max, 0.1) << "roll, deg";
  EXPECT_LT(r.axis[1].max, 0.1) << "tilt, deg";
  std::printf("limited yaw, 240 deg turns: peak %.4f deg (roll %.4f, tilt %.4f, heading %.4f)\n", r.error.max,
              r.axis[0].max, r.axis[1].max, r.axis[2].max);
}

// The commands' camera frame is the tool frame turned to the base's axes at home (Command), so
// a tool frame with other axes changes nothing: the shipped model with a massless link in the
// camera's optical convention (z forward, x right, y down) as the tool, and exact sensors (with
// them the two runs differ only by round-off), makes the same run through world and vehicle
// angle commands, a rate command and a recenter. Without the camera frame, the angle goals were
// taken as the optical frame's orientation: the first one was 90 deg off and faulted (runaway).
// The start-up probe is off: with exact sensors its turn's direction is a tie either way.
TEST(Runner, ACameraFrameWithOtherAxesMakesTheSameRun) {
  const std::string path = edited_model(
      "gimbal_optical_test.urdf",
      {{"</robot>", "<joint name=\"optical_joint\" type=\"fixed\"><parent link=\"camera_link\"/>"
                    "<child link=\"camera_optical\"/><origin xyz=\"0 0 0\" rpy=\"-1.5707963267948966 0 "
                    "-1.5707963267948966\"/></joint><link name=\"camera_optical\"/></robot>"}});
  ASSERT_FALSE(path.empty());
  const std::string rest =
      "duration = 8.0\nstartup = 6.0\nseed = 5\n[controller]\nbias_probe_deg = 0\n[mismatch]\ninertia = 0.0\n"
      "[imu]\ngyro_noise_density_dps = 0\ngyro_bias_sigma_dps = 0\naccel_noise_density_ug = 0\naccel_bias_sigma = 0\n"
      "quantise = false\n[encoder]\ncounts_per_rev = 0\n"
      "[[command]]\nat = 0.5\nmode = \"angle\"\nattitude_deg = [5, 30, 20]\n"
      "[[command]]\nat = 2.5\nmode = \"angle\"\nframe = \"vehicle\"\nattitude_deg = [-5, 10, -30]\n"
      "[[command]]\nat = 4.5\nmode = \"rate\"\npan_dps = 20\ntilt_dps = -10\nroll_dps = 5\n"
      "[[command]]\nat = 5.5\nmode = \"rate\"\n[[command]]\nat = 6.5\nmode = \"recenter\"\n";
  const sil::RunResult a = sil::run_scenario(sil::parse_scenario("model = \"" + kModel + "\"\n" + rest, "a.toml"), {});
  const sil::RunResult b = sil::run_scenario(
      sil::parse_scenario("model = \"" + path + "\"\ntool = \"camera_optical\"\n" + rest, "b.toml"), {});
  std::filesystem::remove(path);
  ASSERT_EQ(a.final_state, "active") << a.final_reason;
  ASSERT_EQ(b.final_state, "active") << b.final_reason;
  EXPECT_LT(a.error.max, 0.05) << "deg";  // the run itself is sound
  const double tol = 1e-5;                // deg; the two runs are 1e-7 apart
  EXPECT_NEAR(b.error.max, a.error.max, tol);
  EXPECT_NEAR(b.error.rms, a.error.rms, tol);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(b.axis[i].max, a.axis[i].max, tol) << "axis " << i;  // camera axes
  ASSERT_EQ(a.settling.size(), b.settling.size());
  for (std::size_t i = 0; i < a.settling.size(); ++i) {
    EXPECT_EQ(a.settling[i].time.has_value(), b.settling[i].time.has_value()) << "command " << i;
    if (a.settling[i].time && b.settling[i].time) {
      EXPECT_NEAR(*b.settling[i].time, *a.settling[i].time, 2e-3) << "command " << i;
    }
  }
}

/// lookdown_pan (seed 8) on the shipped model made yaw-pitch-roll (its inner two axes swapped:
/// joint 2 pitches, joint 3 rolls), the yaw's and the roll's axes as given.
sil::RunResult ypr_lookdown(const std::string& name, const std::string& yaw_axis, const std::string& roll_axis) {
  const std::string lim = "\n    <limit lower=\"-0.78539816339744828\" upper=\"";
  const std::string roll = "<axis xyz=\"1 0 0\"/>" + lim + "0.78539816339744828\" effort=\"0.6\"";
  const std::string pitch = "<axis xyz=\"0 1 0\"/>" + lim + "2.0943951023931957\" effort=\"0.4\"";
  const std::string path = edited_model(name + ".urdf", {{"<axis xyz=\"0 0 1\"/>", "<axis xyz=\"" + yaw_axis + "\"/>"},
                                                        {roll, "<axis xyz=\"0 1 0\"/>" + lim + "2.0943951023931957\" effort=\"0.6\""},
                                                        {pitch, "<axis xyz=\"" + roll_axis + "\"/>" + lim + "0.78539816339744828\" effort=\"0.4\""}});
  if (path.empty()) return {};
  std::string toml = read_text(kSource + "/sim/scenarios/lookdown_pan.toml");
  const std::string model = "model = \"../models/gimbal_yrp.urdf\"";
  toml.replace(toml.find(model), model.size(), "model = \"" + path + "\"");
  toml.replace(toml.find("seed = 4"), 8, "seed = 8");
  const sil::RunResult r = sil::run_scenario(sil::parse_scenario(toml, name + ".toml"), {});
  std::filesystem::remove(path);
  return r;
}

// A yaw-pitch-roll gimbal running lookdown_pan: looking straight down its yaw and roll axes are
// one (gimbal lock, a true singularity of J_omega here, not only of Euler angles). The lighter
// continuous yaw takes the pan, the null-space joint rates are damped and the integral takes only
// the reachable error. Before: the least-norm split turned the roll into its stops, the
// unreachable error wound up the integral and whipped yaw and roll against each other, 27.7 deg
// and a runaway fault on this seed (now 0.031; 16 seeds: mean peak 0.049 deg, worst 0.08, 5.6
// before, docs/performance.md).
TEST(Runner, AYawPitchRollGimbalPansLookingStraightDown) {
  const sil::RunResult r = ypr_lookdown("gimbal_ypr_test", "0 0 1", "1 0 0");
  EXPECT_EQ(r.final_state, "active") << r.final_reason;
  EXPECT_EQ(r.events.size(), 1u) << "no fault";
  EXPECT_LT(r.error.max, 0.15) << "deg";
  std::printf("yaw-pitch-roll, looking down: peak %.4f deg (estimate %.4f)\n", r.error.max, r.estimate_error.max);
}

// The same gimbal with its yaw axis 2 deg off the base's z (towards x) and its roll axis 2 deg
// off its link's x (towards y): looking straight down, yaw and roll are then near-parallel but
// not parallel, and the look-down's slew and the pan about the vertical need a little of the
// direction the pair has nearly lost (about 1/30 of the joints' rate), which a limited roll cannot
// give for long. With the inverse damped at most 0.05 the split between yaw and roll ran away in
// the last degrees of the look-down (joint rates past their limit, a runaway fault at 0.77 s);
// damped at most 0.1 (the default: a joint rate of at most 5x the lost direction's) the loop stays
// active, its error what the geometry allows (4.8 deg on this seed).
TEST(Runner, AYawPitchRollGimbalWithMisalignedAxesLooksDownWithoutAFault) {
  const sil::RunResult r = ypr_lookdown("gimbal_ypr_misaligned_test", "0.0349 0 0.99939", "0.99939 0.0349 0");
  EXPECT_EQ(r.final_state, "active") << r.final_reason;
  EXPECT_EQ(r.events.size(), 1u) << "no fault";
  EXPECT_LT(r.error.max, 8.0) << "deg";
  std::printf("yaw-pitch-roll, axes 2 deg off, looking down: peak %.4f deg\n", r.error.max);
}

TEST(Runner, ShippedScenariosMeetTheirExpectations) {
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(kSource + "/sim/scenarios"))
    if (e.path().extension() == ".toml") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  ASSERT_GE(files.size(), 5u);
#ifdef GIMBAL_SANITIZED_BUILD
  // The sanitised build runs one scenario with the computed-torque law: the other scenarios
  // are the same code, and the PID-only law is fixed-size arithmetic on no outside input (the
  // release build runs both laws on every scenario).
  files.resize(1);
  const std::vector<const char*> laws{"computed_torque"};
#else
  const std::vector<const char*> laws{"computed_torque", "pid_only"};
#endif
  for (const std::string& f : files) {
    const sil::Scenario sc = sil::load_scenario(f);
    for (const char* law : laws) {
      sil::RunOptions o;
      o.rate_law = law;
      const sil::RunResult r = sil::run_scenario(sc, o);
      std::string why;
      for (const auto& s : r.expectation_failures) why += s + "; ";
      // The PID-only baseline is held only to the fault scenario's supervisor expectations.
      if (std::string(law) == "computed_torque" || sc.name == "fault") {
        EXPECT_TRUE(r.expectation_failures.empty()) << f << " (" << law << "): " << why;
      }
      EXPECT_TRUE(r.active_at.has_value()) << f;
    }
  }
}

// The start-up probe (Controller::probe): after the recenter the accelerometer's bias is unknown
// along the recenter's axis, and the look-down's 90 deg turn shows it to the bias filter during
// the score, which re-levels the camera by it (or, without a bias filter, the complementary filter
// creeps to the turned bias's tilt). The probe shows it at rest before the flight: the look-down
// and pan hold about three times closer (16 seeds: 0.034 against 0.118 deg peak mean,
// docs/performance.md).
TEST(Runner, StartUpProbeShowsTheAccelerometerBiasBeforeTheFlight) {
  sil::Scenario sc = sil::load_scenario(kSource + "/sim/scenarios/lookdown_pan.toml");
  const sil::RunResult with = sil::run_scenario(sc, {});
  sc.bias_probe_deg = 0;
  const sil::RunResult without = sil::run_scenario(sc, {});
  static_cast<host::ControllerSettings&>(sc).accel_bias_sigma = 0;  // not the plant IMU's [imu] key
  const sil::RunResult neither = sil::run_scenario(sc, {});
  EXPECT_LT(with.error.max, 0.5 * without.error.max) << with.error.max << " vs " << without.error.max;
  EXPECT_LT(with.error.max, 0.5 * neither.error.max) << with.error.max << " vs " << neither.error.max;
  EXPECT_LT(with.estimate_error.max, 0.04);
}

// A 3 ms IMU latency (a CAN IMU's filter and transport): with the latency compensation (the
// default) the camera holds through a 120 deg/s yaw step on a vibrating vehicle as it does with
// none; without it the rate loop, short of phase margin, rings at ten times the error.
TEST(Runner, LatencyCompensationHoldsTheCameraWithAThreeMillisecondImu) {
  const std::string text = base_scenario() +
                           "latency_compensation = COMP\n"
                           "[base.vibration]\nangular_rms_dps = [1.5, 1.5, 0.8]\nlinear_rms = [1.0, 1.0, 2.0]\n"
                           "[[base.maneuver]]\nkind = \"yaw_rate_step\"\nstart = 0.5\nduration = 1.0\nramp = 0.3\n"
                           "amplitude = 120\n[imu]\nlatency_ms = 3\n";
  auto with = [&](const char* comp) {
    std::string t = text;
    t.replace(t.find("duration = 0.5"), 14, "duration = 2.0");
    t.replace(t.find("COMP"), 4, comp);
    return sil::parse_scenario(t, "latency.toml");
  };
#ifdef GIMBAL_SANITIZED_BUILD
  const std::vector<bool> scalars{false};  // this build runs the double loop only
#else
  const std::vector<bool> scalars{false, true};
#endif
  for (const bool use_float : scalars) {
    sil::RunOptions o;
    o.use_float = use_float;
    const sil::RunResult on = sil::run_scenario(with("true"), o), off = sil::run_scenario(with("false"), o);
    EXPECT_EQ(on.final_state, "active") << on.scalar;
    EXPECT_LT(on.error.max, 0.1) << on.scalar << ", deg";  // measured 0.061 (double), 0.059 (float)
    EXPECT_GT(off.error.max, 0.3) << off.scalar << ", deg";  // measured 0.94, 1.03
    std::printf("%s: peak %.4f deg compensated, %.4f deg not\n", on.scalar.c_str(), on.error.max, off.error.max);
  }
}

// The attitude too is brought over the sample's age (Controller::predicted_attitude): the steps
// scenario's slews with a 3 ms-late IMU held 0.52 deg peak (8 seeds' mean) when the pose law took
// the sample's attitude, the camera's turn over 3 ms; 0.047 turned. Compensation off, the rate
// loop rings through the 3 ms.
TEST(Runner, LatencyCompensationTurnsTheAttitudeOverTheSamplesAge) {
  sil::Scenario sc = sil::load_scenario(kSource + "/sim/scenarios/steps.toml");
  sc.imu_latency_ms = 3;
  static_cast<host::ControllerSettings&>(sc).imu_timeout = 0.01;
  const sil::RunResult on = sil::run_scenario(sc, {});
  static_cast<host::ControllerSettings&>(sc).latency_compensation = false;
  const sil::RunResult off = sil::run_scenario(sc, {});
  EXPECT_EQ(on.final_state, "active");
  EXPECT_LT(on.error.max, 0.1) << "deg";  // measured 0.05
  EXPECT_GT(off.error.max, 0.3) << "deg";  // measured 1.5
  std::printf("steps, IMU 3 ms late: peak %.4f deg compensated, %.4f deg not\n", on.error.max, off.error.max);
}

// Rotor vibration above the IMU's Nyquist frequency gets a warning; the shipped scenarios none.
TEST(Scenario, WarnsOfVibrationAboveTheImusNyquistFrequency) {
  const std::string vib = base_scenario() + "[base.vibration]\nangular_rms_dps = [1, 1, 0.5]\nband_hz = [80, 200]\n";
  const std::vector<std::string> w = sil::scenario_warnings(sil::parse_scenario(vib + "[imu]\nrate_hz = 250\n", "w.toml"));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("aliases"), std::string::npos) << w[0];
  EXPECT_TRUE(sil::scenario_warnings(sil::parse_scenario(vib + "[imu]\nrate_hz = 500\n", "ok.toml")).empty());
  for (const char* f : {"hover", "manoeuvre", "steps", "lookdown_pan", "fault"})
    EXPECT_TRUE(sil::scenario_warnings(sil::load_scenario(kSource + "/sim/scenarios/" + f + ".toml")).empty()) << f;
}

// Over CAN, a sensor slower than twice its RawIMU rate gets a warning (it rang at 333 / 333 Hz);
// the shipped scenarios through the shipped bus-IMU configurations none.
TEST(Scenario, WarnsOfAnImuSensorNotFasterThanItsRawImu) {
  const auto at = [](const char* rate) { return sil::parse_scenario(base_scenario() + "[imu]\nrate_hz = " + rate + "\n", "c.toml"); };
  const std::vector<std::string> w = sil::can_warnings(at("333"), 333);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("RawIMU rate (333 Hz)"), std::string::npos) << w[0];
  EXPECT_EQ(sil::can_warnings(at("500"), 333).size(), 1u);
  EXPECT_TRUE(sil::can_warnings(at("1000"), 333).empty());
  EXPECT_TRUE(sil::can_warnings(at("333"), 0).empty());  // no bus IMU
  for (const char* f : {"hover", "manoeuvre", "steps", "lookdown_pan", "fault"})
    EXPECT_TRUE(sil::can_warnings(sil::load_scenario(kSource + "/sim/scenarios/" + f + ".toml"), 333).empty()) << f;
}

TEST(SimCommand, ExitCodesAndJson) {
  std::ostringstream out, err;
  cli::SimOptions o;
  o.scenario = kSource + "/sim/scenarios/steps.toml";
  o.json = true;
  o.progress = false;
  EXPECT_EQ(cli::run_sim(o, out, err), 0) << err.str();
  const nlohmann::json j = nlohmann::json::parse(out.str());
  for (const char* k : {"pointing_error_deg", "pointing_error_axis_deg", "torque_rms_nm", "torque_step_rms_nm", "saturated_fraction",
                        "supervisor_events", "commands", "realtime_factor", "expectations_met"})
    EXPECT_TRUE(j.contains(k)) << k;
  EXPECT_EQ(j["commands"].size(), 4u);
  // A bad scenario: exit 2, the message on stderr, nothing on stdout.
  const std::string bad = (std::filesystem::temp_directory_path() / "gimbal-bad-scenario.toml").string();
  std::ofstream(bad) << base_scenario() << "[controller]\nrate_law = 3\n";
  std::ostringstream out2, err2;
  o.scenario = bad;
  EXPECT_EQ(cli::run_sim(o, out2, err2), 2);
  EXPECT_TRUE(out2.str().empty());
  EXPECT_NE(err2.str().find("controller.rate_law: must be a string"), std::string::npos) << err2.str();
  std::filesystem::remove(bad);
  // A missed expectation: exit 1.
  const std::string tight = (std::filesystem::temp_directory_path() / "gimbal-tight-scenario.toml").string();
  std::ofstream(tight) << base_scenario() << "[expect]\npeak_error_deg = 1e-9\n";
  std::ostringstream out3, err3;
  o.scenario = tight;
  o.json = false;
  EXPECT_EQ(cli::run_sim(o, out3, err3), 1);
  EXPECT_NE(out3.str().find("MISSED: peak pointing error"), std::string::npos) << out3.str();
  std::filesystem::remove(tight);
}

}  // namespace
