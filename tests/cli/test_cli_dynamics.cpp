// `gimbal dynamics` (sim/cli): runs the built binary on JSON lines and checks the shape of
// every output key, agreement with the core library called directly on the same model,
// physical facts of a pendulum worked by hand, the per-line error handling and exit codes,
// and that it answers each line before the next one arrives (coprocess use).
#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"
#include "../support/temp_dir.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::string kCli = GIMBAL_CLI_EXE;
const std::string kSource = GIMBAL_SOURCE_DIR;
const std::string kPendulum = kSource + "/tests/cli/pendulum.urdf";
const std::string kGimbalYrp = kSource + "/sim/models/gimbal_yrp.urdf";
const std::string kChain7 = kSource + "/tests/cli/chain7.urdf";

// Pendulum constants (tests/cli/pendulum.urdf).
constexpr double kMass = 0.8, kLength = 0.3, kIyy = 0.0025, kBaseMass = 0.5, kJointZ = -0.05;
constexpr double kDamping = 0.05, kFriction = 0.02, kG = 9.81;
const double kPi = std::acos(-1.0);

// ---- running the binary ------------------------------------------------------------------

using gimbal::test::TempDir;

std::string shell_quote(const std::string& s) {
  std::string r = "'";
  for (const char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Result {
  int status = -1;  // exit status, -1 if it did not exit normally
  std::string out, err;
};

Result run_cli(const std::vector<std::string>& args, const std::string& input = "") {
  TempDir dir;
  const fs::path in = dir.write("in.jsonl", input), out = dir.path() / "out", err = dir.path() / "err";
  std::string cmd = shell_quote(kCli);
  for (const auto& a : args) cmd += " " + shell_quote(a);
  cmd += " < " + shell_quote(in.string()) + " > " + shell_quote(out.string()) + " 2> " + shell_quote(err.string());
  const int rc = std::system(cmd.c_str());
  Result r;
  r.status = rc != -1 && WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

Result run_dynamics(const std::string& model, const std::string& input, std::vector<std::string> extra = {}) {
  std::vector<std::string> args{"dynamics", "--model", model};
  args.insert(args.end(), extra.begin(), extra.end());
  return run_cli(args, input);
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> lines;
  std::istringstream in(s);
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::vector<json> parse_lines(const std::string& s) {
  std::vector<json> r;
  for (const auto& l : split_lines(s)) r.push_back(json::parse(l));
  return r;
}

// Runs the lines on the model, expects success and one JSON object per line.
std::vector<json> answers(const std::string& model, const std::vector<json>& lines,
                          std::vector<std::string> extra = {}) {
  std::string input;
  for (const auto& l : lines) input += l.dump() + "\n";
  const Result r = run_dynamics(model, input, std::move(extra));
  EXPECT_EQ(r.status, 0) << r.err;
  EXPECT_EQ(r.err, "");
  std::vector<json> out = parse_lines(r.out);
  EXPECT_EQ(out.size(), lines.size()) << r.out;
  out.resize(lines.size());
  return out;
}
json answer(const std::string& model, const json& line, std::vector<std::string> extra = {}) {
  return answers(model, {line}, std::move(extra)).front();
}

// ---- reference values from the library -----------------------------------------------------

using V = std::vector<double>;

// One request, in the CLI's input terms.
struct Request {
  V q, qd, qdd, tau;
  V position{0, 0, 0}, quaternion_wxyz{1, 0, 0, 0}, twist = V(6, 0.0), twist_dot = V(6, 0.0);
  V gravity{0, 0, -kG}, tip_wrench = V(6, 0.0);

  json to_json() const {
    json j{{"q", q},
           {"qd", qd},
           {"qdd", qdd},
           {"base",
            {{"position", position}, {"quaternion_wxyz", quaternion_wxyz}, {"twist", twist}, {"twist_dot", twist_dot}}},
           {"gravity", gravity},
           {"tip_wrench", tip_wrench}};
    if (!tau.empty()) j["tau"] = tau;
    return j;
  }
};

Request random_request(std::mt19937& rng, int n, bool with_tau) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const auto vec = [&](int k, double scale) {
    V v(static_cast<std::size_t>(k));
    for (auto& x : v) x = scale * u(rng);
    return v;
  };
  Request r;
  r.q = vec(n, 2.5);
  r.qd = vec(n, 3.0);
  r.qdd = vec(n, 5.0);
  if (with_tau) r.tau = vec(n, 2.0);
  r.position = vec(3, 10.0);
  V quat = vec(4, 1.0);
  double norm = 0;
  for (double x : quat) norm += x * x;
  for (auto& x : quat) x /= std::sqrt(norm);
  r.quaternion_wxyz = quat;
  r.twist = vec(6, 2.0);
  r.twist_dot = vec(6, 4.0);
  r.gravity = V{0.3 * u(rng), 0.3 * u(rng), -9.81 + 0.1 * u(rng)};
  r.tip_wrench = vec(6, 1.5);
  return r;
}

template <typename Derived> json vec_json(const Eigen::MatrixBase<Derived>& v) {
  json a = json::array();
  for (Eigen::Index i = 0; i < v.size(); ++i) a.push_back(v(i));
  return a;
}
template <typename Derived> json rows_json(const Eigen::MatrixBase<Derived>& m) {
  json a = json::array();
  for (Eigen::Index r = 0; r < m.rows(); ++r) a.push_back(vec_json(m.row(r)));
  return a;
}

template <int N> gimbal::VecN<double, N> vecn(const V& v) {
  EXPECT_EQ(v.size(), static_cast<std::size_t>(N));
  gimbal::VecN<double, N> r = gimbal::VecN<double, N>::Zero();
  for (int i = 0; i < N && static_cast<std::size_t>(i) < v.size(); ++i) r(i) = v[static_cast<std::size_t>(i)];
  return r;
}
template <int K> Eigen::Matrix<double, K, 1> fixed(const V& v) { return vecn<K>(v); }

// What the CLI must answer, computed by the core library directly on the same model.
template <int N> json reference(const gimbal::host::UrdfChain& chain, const Request& r) {
  auto model = chain.model<N>();
  model.gravity = fixed<3>(r.gravity);
  gimbal::Data<double, N> data;
  gimbal::BaseMotion<double> base;
  const gimbal::Vec4<double> quat = fixed<4>(r.quaternion_wxyz);
  base.pose.R = gimbal::so3::from_quaternion_wxyz<double>(quat);
  base.pose.p = fixed<3>(r.position);
  base.twist = fixed<6>(r.twist);
  base.twist_dot = fixed<6>(r.twist_dot);
  const auto q = vecn<N>(r.q), qd = vecn<N>(r.qd), qdd = vecn<N>(r.qdd);
  const gimbal::Vec6<double> tip = fixed<6>(r.tip_wrench);

  json out;
  out["tau"] = vec_json(gimbal::rnea(model, data, base, q, qd, qdd, tip));
  out["base_wrench"] = vec_json(data.base_wrench);
  out["M"] = rows_json(gimbal::mass_matrix(model, data, q));
  const gimbal::VecN<double, N> g = gimbal::gravity_torque(model, data, base.pose.R, q);
  out["g"] = vec_json(g);
  out["c"] = vec_json(gimbal::VecN<double, N>(gimbal::bias_torque(model, data, base, q, qd) - g));
  gimbal::forward_kinematics(model, data, q);
  const gimbal::SE3<double> tool = base.pose * data.tool;
  out["tool_pose"] = {{"position", vec_json(tool.p)},
                      {"quaternion_wxyz", vec_json(gimbal::so3::to_quaternion_wxyz<double>(tool.R))}};
  out["J_body"] = rows_json(gimbal::body_jacobian(model, data));
  if (!r.tau.empty()) out["qdd"] = vec_json(gimbal::forward_dynamics(model, data, base, q, qd, vecn<N>(r.tau), tip));
  return out;
}

json reference_any(const gimbal::host::UrdfChain& chain, const Request& r) {
  switch (chain.joints()) {
    case 1: return reference<1>(chain, r);
    case 3: return reference<3>(chain, r);
    case 7: return reference<7>(chain, r);
    default: ADD_FAILURE() << "no reference for N = " << chain.joints(); return json();
  }
}

// Same structure, numbers within tol (relative to max(1, |expected|)).
void expect_close(const json& actual, const json& expected, double tol, const std::string& path = "") {
  ASSERT_EQ(actual.type(), expected.type()) << path << ": " << actual.dump() << " vs " << expected.dump();
  if (expected.is_object()) {
    ASSERT_EQ(actual.size(), expected.size()) << path << ": keys " << actual.dump();
    for (const auto& item : expected.items()) {
      ASSERT_TRUE(actual.contains(item.key())) << path << ": no key " << item.key();
      expect_close(actual[item.key()], item.value(), tol, path + "." + item.key());
    }
  } else if (expected.is_array()) {
    ASSERT_EQ(actual.size(), expected.size()) << path;
    for (std::size_t i = 0; i < expected.size(); ++i)
      expect_close(actual[i], expected[i], tol, path + "[" + std::to_string(i) + "]");
  } else {
    const double e = expected.get<double>(), a = actual.get<double>();
    EXPECT_NEAR(a, e, tol * std::max(1.0, std::abs(e))) << path;
  }
}

double num(const json& j) { return j.get<double>(); }

void expect_vector(const json& j, std::size_t n, const std::string& what) {
  ASSERT_TRUE(j.is_array()) << what << ": " << j.dump();
  ASSERT_EQ(j.size(), n) << what;
  for (const auto& x : j) {
    ASSERT_TRUE(x.is_number()) << what << ": " << j.dump();
    EXPECT_TRUE(std::isfinite(num(x))) << what;
  }
}
void expect_matrix(const json& j, std::size_t rows, std::size_t cols, const std::string& what) {
  ASSERT_TRUE(j.is_array()) << what << ": " << j.dump();
  ASSERT_EQ(j.size(), rows) << what;
  for (std::size_t r = 0; r < rows; ++r) expect_vector(j[r], cols, what + " row " + std::to_string(r));
}

struct ModelCase {
  const char* name;
  std::string path;
  int joints;
};
std::ostream& operator<<(std::ostream& os, const ModelCase& c) { return os << c.name; }

class DynamicsCliModels : public ::testing::TestWithParam<ModelCase> {};

}  // namespace

// ---- shapes and agreement with the library, N = 1, 3, 7 -------------------------------------

TEST_P(DynamicsCliModels, EveryOutputKeyHasItsShape) {
  const auto& c = GetParam();
  const std::size_t n = static_cast<std::size_t>(c.joints);
  const json only_q = answer(c.path, json{{"q", V(n, 0.2)}});
  const json with_tau = answer(c.path, json{{"q", V(n, 0.2)}, {"tau", V(n, 0.1)}});
  for (const json* o : {&only_q, &with_tau}) {
    const bool has_tau = o == &with_tau;
    EXPECT_EQ(o->size(), has_tau ? 8u : 7u) << o->dump();
    expect_vector((*o)["tau"], n, "tau");
    expect_vector((*o)["base_wrench"], 6, "base_wrench");
    expect_matrix((*o)["M"], n, n, "M");
    expect_vector((*o)["c"], n, "c");
    expect_vector((*o)["g"], n, "g");
    ASSERT_TRUE((*o)["tool_pose"].is_object());
    EXPECT_EQ((*o)["tool_pose"].size(), 2u);
    expect_vector((*o)["tool_pose"]["position"], 3, "tool_pose.position");
    const json& quat = (*o)["tool_pose"]["quaternion_wxyz"];
    expect_vector(quat, 4, "tool_pose.quaternion_wxyz");
    EXPECT_GE(num(quat[0]), 0.0);
    EXPECT_NEAR(std::hypot(std::hypot(num(quat[0]), num(quat[1])), std::hypot(num(quat[2]), num(quat[3]))), 1.0, 1e-15);
    expect_matrix((*o)["J_body"], 6, n, "J_body");
    if (has_tau)
      expect_vector((*o)["qdd"], n, "qdd");
    else
      EXPECT_FALSE(o->contains("qdd"));
  }
}

TEST_P(DynamicsCliModels, AgreesWithTheLibraryOnTheSameModel) {
  const auto& c = GetParam();
  const auto chain = gimbal::host::load_urdf_file(c.path);
  ASSERT_EQ(chain.joints(), c.joints);
  std::mt19937 rng(12345u + static_cast<unsigned>(c.joints));
  std::vector<json> lines;
  std::vector<json> expected;
  for (int k = 0; k < 12; ++k) {
    const Request r = random_request(rng, c.joints, k % 2 == 1);
    lines.push_back(r.to_json());
    expected.push_back(reference_any(chain, r));
  }
  // Defaults: only q given means the base at rest at the identity and standard gravity.
  Request defaults;
  defaults.q = V(static_cast<std::size_t>(c.joints), 0.4);
  defaults.qd = defaults.qdd = V(static_cast<std::size_t>(c.joints), 0.0);
  lines.push_back(json{{"q", defaults.q}});
  expected.push_back(reference_any(chain, defaults));

  const std::vector<json> got = answers(c.path, lines);
  for (std::size_t k = 0; k < lines.size(); ++k) {
    SCOPED_TRACE("line " + std::to_string(k + 1) + ": " + lines[k].dump());
    expect_close(got[k], expected[k], 1e-12);
  }
}

TEST_P(DynamicsCliModels, TauFedBackAsInputGivesBackQdd) {
  const auto& c = GetParam();
  std::mt19937 rng(777u + static_cast<unsigned>(c.joints));
  for (int k = 0; k < 4; ++k) {
    const Request r = random_request(rng, c.joints, false);
    const json first = answer(c.path, r.to_json());
    json second = r.to_json();
    second["tau"] = first["tau"];
    second["qdd"] = V(static_cast<std::size_t>(c.joints), 0.0);  // the input qdd plays no part in qdd out
    const json back = answer(c.path, second);
    ASSERT_TRUE(back.contains("qdd"));
    for (std::size_t i = 0; i < static_cast<std::size_t>(c.joints); ++i)
      EXPECT_NEAR(num(back["qdd"][i]), r.qdd[i], 1e-9 * std::max(1.0, std::abs(r.qdd[i]))) << k << " joint " << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Chains, DynamicsCliModels,
                         ::testing::Values(ModelCase{"pendulum", kPendulum, 1},
                                           ModelCase{"gimbal_yrp", kGimbalYrp, 3},
                                           ModelCase{"chain7", kChain7, 7}),
                         [](const ::testing::TestParamInfo<ModelCase>& i) { return std::string(i.param.name); });

// ---- the pendulum by hand ------------------------------------------------------------------

TEST(DynamicsCliPendulum, TauIsWeightMomentPlusInertiaPlusFriction) {
  // About the joint: I = Iyy + m l^2; swinging by q about +y puts the COM at x = -l sin q,
  // so the motor holds m g l sin q. Friction: damping qd + coulomb sign(qd); a 1-joint
  // chain on a fixed base has no Coriolis term.
  const double inertia = kIyy + kMass * kLength * kLength;
  for (double q : {0.0, 0.3, -1.1, 2.7}) {
    for (double qd : {0.0, 1.5, -0.4}) {
      for (double qdd : {0.0, 2.0, -7.5}) {
        const json o = answer(kPendulum, json{{"q", {q}}, {"qd", {qd}}, {"qdd", {qdd}}});
        const double sign = qd > 0 ? 1.0 : (qd < 0 ? -1.0 : 0.0);
        EXPECT_NEAR(num(o["tau"][0]), kMass * kG * kLength * std::sin(q) + inertia * qdd + kDamping * qd + kFriction * sign,
                    1e-12)
            << q << " " << qd << " " << qdd;
        EXPECT_NEAR(num(o["M"][0][0]), inertia, 1e-14);
        EXPECT_NEAR(num(o["g"][0]), kMass * kG * kLength * std::sin(q), 1e-13);
        EXPECT_NEAR(num(o["c"][0]), 0.0, 1e-13);
      }
    }
  }
  // No gravity: only inertia.
  const json o = answer(kPendulum, json{{"q", {0.9}}, {"qdd", {3.0}}, {"gravity", {0, 0, 0}}});
  EXPECT_NEAR(num(o["tau"][0]), inertia * 3.0, 1e-13);
  EXPECT_NEAR(num(o["g"][0]), 0.0, 1e-15);
}

TEST(DynamicsCliPendulum, StaticBaseWrenchCarriesTheWeight) {
  const double weight = (kMass + kBaseMass) * kG;
  for (double q : {0.0, 0.4, -2.0}) {
    // Upright base: the vehicle pushes up with the weight and holds the moment of the bob,
    // whose COM is at x = -l sin q: +m g l sin q about y.
    const json o = answer(kPendulum, json{{"q", {q}}});
    const json& w = o["base_wrench"];
    EXPECT_NEAR(num(w[0]), 0.0, 1e-13);
    EXPECT_NEAR(num(w[1]), kMass * kG * kLength * std::sin(q), 1e-13);
    EXPECT_NEAR(num(w[2]), 0.0, 1e-13);
    EXPECT_NEAR(num(w[3]), 0.0, 1e-13);
    EXPECT_NEAR(num(w[4]), 0.0, 1e-13);
    EXPECT_NEAR(num(w[5]), weight, 1e-12);
  }
  // Base rolled by a about x: in the root frame, world up is (0, sin a, cos a).
  const double a = 0.7;
  const json o = answer(kPendulum, json{{"q", {0.2}}, {"base", {{"quaternion_wxyz", {std::cos(a / 2), std::sin(a / 2), 0, 0}}}}});
  EXPECT_NEAR(num(o["base_wrench"][3]), 0.0, 1e-13);
  EXPECT_NEAR(num(o["base_wrench"][4]), weight * std::sin(a), 1e-12);
  EXPECT_NEAR(num(o["base_wrench"][5]), weight * std::cos(a), 1e-12);
}

namespace {
// Hamilton product of quaternions [w, x, y, z].
V qmul(const V& a, const V& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}
void expect_quaternion(const json& actual, V expected, double tol) {
  if (expected[0] < 0)
    for (auto& x : expected) x = -x;
  for (std::size_t i = 0; i < 4; ++i) EXPECT_NEAR(num(actual[i]), expected[i], tol) << "component " << i;
}
}  // namespace

TEST(DynamicsCliPendulum, ToolPoseInTheWorldByHand) {
  // Base at p0, yawed by 30 deg. Tool: joint 0.05 m below the root origin, then (0.02, 0, -0.4)
  // in the arm frame, which is the root frame turned by q about y; the tool is yawed 90 deg.
  const V p0{1.0, -2.0, 3.5};
  const double yaw = kPi / 6, cz = std::cos(yaw), sz = std::sin(yaw);
  const V base_quat{std::cos(yaw / 2), 0, 0, std::sin(yaw / 2)};
  for (double q : {0.0, 0.5, -2.2}) {
    const json base{{"position", p0}, {"quaternion_wxyz", base_quat}};
    const json o = answer(kPendulum, json{{"q", {q}}, {"base", base}});
    const double c = std::cos(q), s = std::sin(q);
    // In the root frame: (0, 0, -0.05) + Ry(q) (0.02, 0, -0.4).
    const double x = 0.02 * c - 0.4 * s, y = 0.0, z = kJointZ - 0.02 * s - 0.4 * c;
    const json& pos = o["tool_pose"]["position"];
    EXPECT_NEAR(num(pos[0]), p0[0] + cz * x - sz * y, 1e-14);
    EXPECT_NEAR(num(pos[1]), p0[1] + sz * x + cz * y, 1e-14);
    EXPECT_NEAR(num(pos[2]), p0[2] + z, 1e-14);
    const V joint_quat{std::cos(q / 2), 0, std::sin(q / 2), 0};
    const V tool_quat{std::cos(kPi / 4), 0, 0, std::sin(kPi / 4)};
    expect_quaternion(o["tool_pose"]["quaternion_wxyz"], qmul(qmul(base_quat, joint_quat), tool_quat), 1e-15);
    // Body Jacobian: the joint axis y of the arm is x of the yawed tool frame; the tool
    // origin moves at y x (0.02, 0, -0.4) = (-0.4, 0, -0.02) in the arm frame = (0, 0.4, -0.02)
    // in the tool frame. Independent of q and of the base.
    const V J{1, 0, 0, 0, 0.4, -0.02};
    for (std::size_t r = 0; r < 6; ++r) EXPECT_NEAR(num(o["J_body"][r][0]), J[r], 1e-15) << r;

    // --tool arm: the tool frame is the arm's URDF frame (the joint frame).
    const json a = answer(kPendulum, json{{"q", {q}}, {"base", base}}, {"--tool", "arm"});
    EXPECT_NEAR(num(a["tool_pose"]["position"][0]), p0[0], 1e-14);
    EXPECT_NEAR(num(a["tool_pose"]["position"][1]), p0[1], 1e-14);
    EXPECT_NEAR(num(a["tool_pose"]["position"][2]), p0[2] + kJointZ, 1e-14);
    expect_quaternion(a["tool_pose"]["quaternion_wxyz"], qmul(base_quat, joint_quat), 1e-15);
    EXPECT_NEAR(num(a["tau"][0]), num(o["tau"][0]), 1e-15);  // the tool frame moves no mass
  }
}

TEST(DynamicsCliPendulum, QuaternionWithinToleranceIsNormalisedOthersRejected) {
  const double a = 0.3;
  const V unit{std::cos(a / 2), std::sin(a / 2), 0, 0};
  V near = unit, far = unit;
  for (auto& x : near) x *= 1 + 5e-7;
  for (auto& x : far) x *= 1 + 3e-6;
  const json exact = answer(kPendulum, json{{"q", {0.1}}, {"base", {{"quaternion_wxyz", unit}}}});
  const json close = answer(kPendulum, json{{"q", {0.1}}, {"base", {{"quaternion_wxyz", near}}}});
  expect_close(close, exact, 1e-15);

  const Result r = run_dynamics(kPendulum, json{{"q", {0.1}}, {"base", {{"quaternion_wxyz", far}}}}.dump() + "\n");
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find("line 1: field 'base.quaternion_wxyz'"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("unit quaternion"), std::string::npos) << r.err;
}

// ---- errors --------------------------------------------------------------------------------

TEST(DynamicsCliErrors, BadLinesAreReportedAndSkippedGoodLinesAnswered) {
  const std::vector<std::string> good{
      R"({"q":[0.1,0.2,-0.3]})",
      R"({"q":[0.5,-0.2,0.3],"qd":[1,2,3],"base":{"twist":[0,0,1,0,0,0]}})",
      R"({"q":[0,0,0],"tip_wrench":[0,0,0,0,0,-1]})",
      R"({"q":[0.2,0.1,0],"tau":[0.01,0.02,0.03]})",
  };
  // Each bad line with the text its message must contain (after "line K: ").
  struct Bad {
    std::string text, message;
  };
  const std::vector<Bad> bad{
      {R"({"q":[0.1,0.2)", "invalid JSON"},
      {R"({"q":[0.1,0.2]})", "field 'q': expected an array of 3 numbers, got 2"},
      {R"({"q":[0,0,0],"qdot":[1,2,3]})", "field 'qdot': unknown key"},
      {R"({"q":[0,"x",0]})", "field 'q[1]': expected a number, got a string"},
      {R"({"qd":[0,0,0]})", "field 'q': missing"},
      {R"({"q":[0,0,0],"base":{"quaternion_wxyz":[1,0,0,0.1]}})", "field 'base.quaternion_wxyz': not a unit quaternion"},
      {R"([1,2,3])", "expected a JSON object"},
      {R"({"q":[0,0,0],"base":{"twist":[1,2,3,4,5]}})", "field 'base.twist': expected an array of 6 numbers, got 5"},
      {R"({"q":[0,0,0],"base":{"twsit":[1,2,3,4,5,6]}})", "field 'base.twsit': unknown key"},
      {R"({"q":[0,0,0],"qd":[1e200,0,0]})", "not finite"},
      {R"({"q":[0,0,0],"gravity":[0,0,null]})", "field 'gravity[2]': expected a number, got null"},
      {R"({"q":[0,0,0],"tau":[1,2,3,4]})", "field 'tau': expected an array of 3 numbers, got 4"},
  };
  // Interleave: bad lines between and around good ones, plus blank lines.
  std::string input;
  std::vector<std::pair<int, std::string>> expected_errors;  // line number, message
  int line = 0;
  std::size_t g = 0;
  for (std::size_t b = 0; b < bad.size(); ++b) {
    if (b % 3 == 1 && g < good.size()) {
      input += good[g++] + "\n";
      ++line;
    }
    if (b == 4) {
      input += "   \t\n";  // blank: skipped silently, still counted
      ++line;
    }
    input += bad[b].text + "\n";
    expected_errors.emplace_back(++line, bad[b].message);
  }
  while (g < good.size()) input += good[g++] + "\n";

  std::string good_input;
  for (const auto& l : good) good_input += l + "\n";
  const Result all_good = run_dynamics(kGimbalYrp, good_input);
  ASSERT_EQ(all_good.status, 0) << all_good.err;
  EXPECT_EQ(all_good.err, "");
  ASSERT_EQ(split_lines(all_good.out).size(), good.size());

  const Result mixed = run_dynamics(kGimbalYrp, input);
  EXPECT_EQ(mixed.status, 1);
  EXPECT_EQ(mixed.out, all_good.out);  // exactly the good lines' answers, in order
  const auto errors = split_lines(mixed.err);
  ASSERT_EQ(errors.size(), expected_errors.size()) << mixed.err;
  for (std::size_t k = 0; k < errors.size(); ++k) {
    const std::string prefix = "gimbal dynamics: line " + std::to_string(expected_errors[k].first) + ": ";
    EXPECT_EQ(errors[k].rfind(prefix, 0), 0u) << errors[k];
    EXPECT_NE(errors[k].find(expected_errors[k].second), std::string::npos) << errors[k];
  }
}

TEST(DynamicsCliErrors, AllGoodOrEmptyInputExitsZero) {
  const Result empty = run_dynamics(kPendulum, "");
  EXPECT_EQ(empty.status, 0);
  EXPECT_EQ(empty.out, "");
  EXPECT_EQ(empty.err, "");
  const Result blanks = run_dynamics(kPendulum, "\n  \n\t\r\n");
  EXPECT_EQ(blanks.status, 0);
  EXPECT_EQ(blanks.out, "");
  EXPECT_EQ(blanks.err, "");
  const Result no_final_newline = run_dynamics(kPendulum, "{\"q\":[0.1]}\n\n{\"q\":[0.2]}");
  EXPECT_EQ(no_final_newline.status, 0) << no_final_newline.err;
  EXPECT_EQ(split_lines(no_final_newline.out).size(), 2u);
}

TEST(DynamicsCliErrors, MissingModelFileExitsTwoNamingThePath) {
  TempDir dir;
  const std::string path = (dir.path() / "no_such_model.urdf").string();
  const Result r = run_dynamics(path, "{\"q\":[0]}\n");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(r.out, "");
  EXPECT_NE(r.err.find(path), std::string::npos) << r.err;
}

TEST(DynamicsCliErrors, UnknownToolLinkExitsTwo) {
  const Result r = run_dynamics(kPendulum, "{\"q\":[0]}\n", {"--tool", "no_such_link"});
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("no_such_link"), std::string::npos) << r.err;
}

// A key with a newline, a NUL or nothing in it is shown JSON-escaped in quotes: each message
// stays one line "gimbal dynamics: line K: ..." and names the key.
TEST(DynamicsCliErrors, OddKeysAreEscapedInOneLineMessages) {
  const std::vector<std::pair<std::string, std::string>> bad{
      {R"({"q":[0.3],"\u0000":1})", R"(field '"\u0000"': unknown key (expected one of q, qd)"},
      {R"({"q":[0.3],"\u00ff\n":1})", R"(field '"\u00ff\n"': unknown key)"},
      {R"({"q":[0.3],"a\nb":1})", R"(field '"a\nb"': unknown key)"},
      {R"({"q":[0.3],"":1})", R"(field '""': unknown key)"},
      {R"({"q":[0.3],"it's":1})", R"(field '"it's"': unknown key)"},
      {R"({"q":[0.3],"\"\\":1})", R"(field '"\"\\"': unknown key)"},
      {R"({"q":[0.3],"base":{"\u0000x":1}})", R"(field 'base."\u0000x"': unknown key (expected one of position)"},
      {R"({"q":[0.3],"base":{"":1}})", R"(field 'base.""': unknown key)"},
      {R"({"q":[0.3],"qdot":1})", R"(field 'qdot': unknown key)"},  // plain keys as before
  };
  std::string input;
  for (const auto& b : bad) input += b.first + "\n";
  const Result r = run_dynamics(kPendulum, input);
  EXPECT_EQ(r.status, 1);
  EXPECT_EQ(r.out, "");
  const auto errors = split_lines(r.err);
  ASSERT_EQ(errors.size(), bad.size()) << r.err;
  for (std::size_t k = 0; k < errors.size(); ++k) {
    const std::string prefix = "gimbal dynamics: line " + std::to_string(k + 1) + ": ";
    EXPECT_EQ(errors[k].rfind(prefix, 0), 0u) << errors[k];
    EXPECT_NE(errors[k].find(bad[k].second), std::string::npos) << errors[k] << "\nexpected: " << bad[k].second;
    EXPECT_EQ(errors[k].find('\0'), std::string::npos) << errors[k];
  }
}

// Bytes that are not UTF-8 in a bad line come back as \xNN (the message is valid text); valid
// UTF-8 passes as it is.
TEST(DynamicsCliErrors, MalformedUtf8InABadLineIsEscaped) {
  const std::string input = std::string("{\"q\":[0.3],\"a\xff\":1}\n") +  // a byte that is never UTF-8
                            "{\"q\":[0.3],\"b\xc3\":1}\n" +                // a truncated two-byte sequence
                            "\xed\xa0\x80\n";                                // an encoded surrogate
  const Result r = run_dynamics(kPendulum, input);
  EXPECT_EQ(r.status, 1);
  const auto errors = split_lines(r.err);
  ASSERT_EQ(errors.size(), 3u) << r.err;
  for (const std::string& e : errors) {
    EXPECT_NE(e.find("invalid JSON"), std::string::npos) << e;
    for (const char c : e) EXPECT_LT(static_cast<unsigned char>(c), 0x80u) << e;  // these carry no valid UTF-8
  }
  EXPECT_NE(errors[0].find("\\xff"), std::string::npos) << errors[0];
  EXPECT_NE(errors[1].find("\\xc3"), std::string::npos) << errors[1];
  EXPECT_NE(errors[2].find("\\xed"), std::string::npos) << errors[2];

  // The same for a path in the top-level error printer (`gimbal: ...`): one line, valid text.
  const Result m = run_cli({"model", "header", "--urdf", "/nonexistent/no\nsuch\xff.urdf"});
  EXPECT_EQ(m.status, 2);
  ASSERT_EQ(split_lines(m.err).size(), 1u) << m.err;
  EXPECT_NE(m.err.find("gimbal: /nonexistent/no\\x0asuch\\xff.urdf: "), std::string::npos) << m.err;
}

// A model error naming a link whose name holds a newline is still one line.
TEST(DynamicsCliErrors, ModelErrorWithANewlineInANameIsOneLine) {
  TempDir dir;
  const fs::path p = dir.write(
      "nl.urdf",
      "<robot name=\"r\"><link name=\"base\"/><link name=\"arm&#10;x\"><inertial><mass value=\"0,5\"/>"
      "<inertia ixx=\"1\" iyy=\"1\" izz=\"1\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>"
      "<joint name=\"j\" type=\"continuous\"><parent link=\"base\"/><child link=\"arm&#10;x\"/>"
      "<axis xyz=\"0 0 1\"/></joint></robot>");
  const Result r = run_dynamics(p.string(), "{\"q\":[0]}\n");
  EXPECT_EQ(r.status, 2);
  EXPECT_EQ(split_lines(r.err).size(), 1u) << r.err;
  EXPECT_NE(r.err.find("link 'arm\\x0ax': <inertial>: mass value \"0,5\" is not a number"), std::string::npos) << r.err;
}

namespace {
// A straight chain of n revolute joints about alternating axes, each link 1 kg.
std::string chain_urdf(int n) {
  std::string s = "<robot name=\"c\"><link name=\"l0\"/>";
  for (int i = 1; i <= n; ++i) {
    const std::string l = "l" + std::to_string(i), p = "l" + std::to_string(i - 1);
    s += "<link name=\"" + l +
         "\"><inertial><origin xyz=\"0 0 0.05\"/><mass value=\"1\"/>"
         "<inertia ixx=\"0.01\" iyy=\"0.01\" izz=\"0.01\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial></link>";
    s += "<joint name=\"j" + std::to_string(i) + "\" type=\"continuous\"><parent link=\"" + p + "\"/><child link=\"" +
         l + "\"/><origin xyz=\"0 0 0.1\"/><axis xyz=\"" + (i % 2 ? "0 1 0" : "1 0 0") + "\"/></joint>";
  }
  return s + "</robot>";
}
}  // namespace

TEST(DynamicsCliErrors, ZeroOrEightJointsIsAClearModelError) {
  TempDir dir;
  const fs::path zero = dir.write("zero.urdf",
                                  "<robot name=\"z\"><link name=\"a\"/><link name=\"b\"/><joint name=\"f\" type=\"fixed\">"
                                  "<parent link=\"a\"/><child link=\"b\"/></joint></robot>");
  const Result r0 = run_dynamics(zero.string(), "{\"q\":[]}\n");
  EXPECT_EQ(r0.status, 2);
  EXPECT_EQ(r0.out, "");
  EXPECT_NE(r0.err.find(zero.string()), std::string::npos) << r0.err;
  EXPECT_NE(r0.err.find("no revolute or continuous joint"), std::string::npos) << r0.err;

  const fs::path eight = dir.write("eight.urdf", chain_urdf(8));
  const Result r8 = run_dynamics(eight.string(), "{\"q\":[0,0,0,0,0,0,0,0]}\n");
  EXPECT_EQ(r8.status, 2);
  EXPECT_EQ(r8.out, "");
  EXPECT_NE(r8.err.find(eight.string()), std::string::npos) << r8.err;
  EXPECT_NE(r8.err.find("has 8 moving joints"), std::string::npos) << r8.err;
  EXPECT_NE(r8.err.find("1 to 7"), std::string::npos) << r8.err;

  // The generated chain itself is fine at 7 (every N from 1 to 7 is dispatched).
  for (int n = 1; n <= 7; ++n) {
#ifdef GIMBAL_SANITIZED_BUILD
    if (n >= 4 && n <= 6) continue;  // the sanitised build serves 1, 2, 3 and 7 (dynamics_command.cpp)
#endif
    const fs::path p = dir.write("chain" + std::to_string(n) + ".urdf", chain_urdf(n));
    const json o = answer(p.string(), json{{"q", V(static_cast<std::size_t>(n), 0.1)}});
    EXPECT_EQ(o["tau"].size(), static_cast<std::size_t>(n));
    EXPECT_NEAR(num(o["base_wrench"][5]), n * kG, 1e-12);
  }
}

// ---- command line --------------------------------------------------------------------------

TEST(DynamicsCliCommandLine, VersionAndHelp) {
  const Result v = run_cli({"--version"});
  EXPECT_EQ(v.status, 0);
  EXPECT_NE(v.out.find(GIMBAL_PROJECT_VERSION), std::string::npos) << v.out;

  const Result h = run_cli({"--help"});
  EXPECT_EQ(h.status, 0);
  EXPECT_NE(h.out.find("dynamics"), std::string::npos) << h.out;

  const Result dh = run_cli({"dynamics", "--help"});
  EXPECT_EQ(dh.status, 0);
  for (const char* word : {"--model", "--tool", "quaternion_wxyz", "tip_wrench", "base_wrench", "J_body", "Exit status"})
    EXPECT_NE(dh.out.find(word), std::string::npos) << word << "\n" << dh.out;
}

TEST(DynamicsCliCommandLine, BadArgumentsGetTheParsersMessageAndCode) {
  const Result none = run_cli({});
  EXPECT_NE(none.status, 0);
  EXPECT_NE(none.status, 1);
  EXPECT_NE(none.status, 2);
  EXPECT_NE(none.err.find("subcommand"), std::string::npos) << none.err;

  const Result no_model = run_cli({"dynamics"});
  EXPECT_EQ(no_model.status, 106);  // CLI11 RequiredError
  EXPECT_NE(no_model.err.find("--model is required"), std::string::npos) << no_model.err;

  const Result extra = run_cli({"dynamics", "--model", kPendulum, "--bogus"});
  EXPECT_EQ(extra.status, 109);  // CLI11 ExtrasError
  EXPECT_NE(extra.err.find("--bogus"), std::string::npos) << extra.err;
}

// ---- coprocess -----------------------------------------------------------------------------

namespace {
// Reads from fd up to and including the next '\n' (or EOF), waiting at most timeout_ms in all.
std::string read_line(int fd, int timeout_ms, bool& eof) {
  std::string line;
  eof = false;
  char c = 0;
  while (true) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) break;  // timeout: the CLI did not answer
    const ssize_t n = read(fd, &c, 1);
    if (n <= 0) {
      eof = true;
      break;
    }
    line += c;
    if (c == '\n') break;
  }
  return line;
}
bool write_all(int fd, const std::string& s) {
  std::size_t done = 0;
  while (done < s.size()) {
    const ssize_t n = write(fd, s.data() + done, s.size() - done);
    if (n <= 0) return false;
    done += static_cast<std::size_t>(n);
  }
  return true;
}
}  // namespace

TEST(DynamicsCliCoprocess, AnswersEachLineBeforeTheNextOneArrives) {
  std::signal(SIGPIPE, SIG_IGN);
  int to_child[2], from_child[2];
  ASSERT_EQ(pipe(to_child), 0);
  ASSERT_EQ(pipe(from_child), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    dup2(to_child[0], 0);
    dup2(from_child[1], 1);
    close(to_child[0]);
    close(to_child[1]);
    close(from_child[0]);
    close(from_child[1]);
    execl(kCli.c_str(), kCli.c_str(), "dynamics", "--model", kGimbalYrp.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(to_child[0]);
  close(from_child[1]);
  bool eof = false;
  for (int k = 0; k < 3; ++k) {
    // The pipe stays open: an answer can only arrive if the CLI flushes after each line.
    const double q = 0.1 * k;
    ASSERT_TRUE(write_all(to_child[1], json{{"q", {q, -q, 2 * q}}}.dump() + "\n"));
    const std::string reply = read_line(from_child[0], 20000, eof);
    ASSERT_FALSE(reply.empty()) << "no answer to line " << k + 1 << " while the input stays open";
    ASSERT_EQ(reply.back(), '\n');
    const json o = json::parse(reply);
    EXPECT_EQ(o["tau"].size(), 3u);
  }
  close(to_child[1]);
  const std::string rest = read_line(from_child[0], 20000, eof);
  EXPECT_TRUE(eof);
  EXPECT_EQ(rest, "");
  close(from_child[0]);
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}
