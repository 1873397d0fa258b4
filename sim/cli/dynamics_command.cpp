// `gimbal dynamics`: per input line, RNEA torques and base wrench, M, c, g, tool pose, body
// Jacobian and (given tau) forward dynamics of the URDF chain, on a moving base.
#include "dynamics_command.hpp"

#include "json_fields.hpp"
#include "output.hpp"

#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>

namespace gimbal::cli {
namespace {

using nlohmann::json;
using ojson = nlohmann::ordered_json;

constexpr int kMaxJoints = 7;
/// A base quaternion whose norm is within this of 1 is normalised; any other is an error.
constexpr double kUnitTolerance = 1e-6;

const char* const kHelpFooter = R"(Input: one JSON object per line on stdin (N = number of moving joints):
  q [N] (required, rad)   qd [N] (rad/s, default 0)   qdd [N] (rad/s^2, default 0)
  base: {position [3] (m, world), quaternion_wxyz [4] (root link in world, unit),
         twist [6], twist_dot [6] (body twist [omega; v] of the root link in its own
         frame, rad/s, m/s; default 0)}            (default: identity pose, at rest)
  gravity [3] (world, m/s^2, default [0,0,-9.81])
  tip_wrench [6] (environment on the tool link, [moment; force] in the tool frame, N m, N)
  tau [N] (N m; if given, forward dynamics is computed too)
Output: one JSON object per good line on stdout, flushed:
  tau [N], base_wrench [6] (vehicle on root link, [moment; force] in root frame),
  M [N][N], c [N], g [N], tool_pose {position [3], quaternion_wxyz [4]} (world),
  J_body [6][N] (rows [omega; v], tool frame), qdd [N] (only when tau was given)
A bad line prints nothing on stdout and one message on stderr naming the line and the
field; later lines are still served. Blank lines are skipped.
Exit status: 0 all lines good, 1 some line failed, 2 the model could not be loaded.
Details: docs/cli.md)";

template <int N> struct Request {
  VecN<double, N> q = VecN<double, N>::Zero();
  VecN<double, N> qd = VecN<double, N>::Zero();
  VecN<double, N> qdd = VecN<double, N>::Zero();
  VecN<double, N> tau = VecN<double, N>::Zero();
  bool has_tau = false;
  BaseMotion<double> base{};
  Vec3<double> gravity = Vec3<double>(0.0, 0.0, -9.81);
  Vec6<double> tip_wrench = Vec6<double>::Zero();
};

template <int N> void parse_request(const json& j, Request<N>& r) {
  if (!j.is_object())
    throw FieldError("", std::string("expected a JSON object, got ") + (j.is_array() ? "an array" : describe(j)));
  reject_unknown_keys(j, "", {"q", "qd", "qdd", "base", "gravity", "tip_wrench", "tau"});
  if (!read_optional(j, "q", "", r.q))
    throw FieldError("q", "missing (required: an array of " + std::to_string(N) +
                              (N == 1 ? " number" : " numbers") + ", the joint angles)");
  read_optional(j, "qd", "", r.qd);
  read_optional(j, "qdd", "", r.qdd);
  const auto base = j.find("base");
  if (base != j.end()) {
    require_object(*base, "base");
    reject_unknown_keys(*base, "base", {"position", "quaternion_wxyz", "twist", "twist_dot"});
    read_optional(*base, "position", "base", r.base.pose.p);
    Vec4<double> wxyz;
    if (read_optional(*base, "quaternion_wxyz", "base", wxyz)) {
      const double norm = wxyz.norm();
      if (!(std::abs(norm - 1.0) <= kUnitTolerance)) {
        std::ostringstream os;
        os.precision(17);
        os << "not a unit quaternion (norm " << norm << "; must be 1 within 1e-6)";
        throw FieldError("base.quaternion_wxyz", os.str());
      }
      r.base.pose.R = so3::from_quaternion_wxyz<double>(wxyz / norm);
    }
    read_optional(*base, "twist", "base", r.base.twist);
    read_optional(*base, "twist_dot", "base", r.base.twist_dot);
  }
  read_optional(j, "gravity", "", r.gravity);
  read_optional(j, "tip_wrench", "", r.tip_wrench);
  r.has_tau = read_optional(j, "tau", "", r.tau);
}

template <typename Derived> void require_finite(const Eigen::MatrixBase<Derived>& m, const char* output) {
  if (!m.allFinite())
    throw FieldError(output, "the result is not finite (an input is too large for the model)");
}

/// The answer to one request; model.gravity is set from it. Uses data as scratch.
template <int N> ojson evaluate(Model<double, N>& model, Data<double, N>& data, const Request<N>& r) {
  model.gravity = r.gravity;
  VecN<double, N> qdd = VecN<double, N>::Zero();
  if (r.has_tau) {
    forward_dynamics(model, data, r.base, r.q, r.qd, r.tau, r.tip_wrench);
    if (data.llt.info() != Eigen::Success) throw FieldError("qdd", "the mass matrix is not positive definite");
    qdd = data.qdd;
    require_finite(qdd, "qdd");
  }
  forward_kinematics(model, data, r.q);
  body_jacobian(model, data);
  const SE3<double> tool = r.base.pose * data.tool;
  const Mat6N<double, N> J = data.body_jacobian;
  const MatN<double, N> M = mass_matrix(model, data, r.q);
  const VecN<double, N> g = gravity_torque(model, data, r.base.pose.R, r.q);
  const VecN<double, N> c = bias_torque(model, data, r.base, r.q, r.qd) - g;
  rnea(model, data, r.base, r.q, r.qd, r.qdd, r.tip_wrench);  // last: its tau and base_wrench stay

  require_finite(data.tau, "tau");
  require_finite(data.base_wrench, "base_wrench");
  require_finite(M, "M");
  require_finite(c, "c");
  require_finite(g, "g");
  require_finite(tool.p, "tool_pose.position");
  require_finite(tool.R, "tool_pose.quaternion_wxyz");
  require_finite(J, "J_body");

  ojson out = ojson::object();
  out["tau"] = vector_json(data.tau);
  out["base_wrench"] = vector_json(data.base_wrench);
  out["M"] = rows_json(M);
  out["c"] = vector_json(c);
  out["g"] = vector_json(g);
  ojson pose = ojson::object();
  pose["position"] = vector_json(tool.p);
  pose["quaternion_wxyz"] = vector_json(so3::to_quaternion_wxyz<double>(tool.R));
  out["tool_pose"] = std::move(pose);
  out["J_body"] = rows_json(J);
  if (r.has_tau) out["qdd"] = vector_json(qdd);
  return out;
}

template <int N> int serve(const host::UrdfChain& chain, std::istream& in, std::ostream& out, std::ostream& err) {
  // Built once, reused by every line.
  auto model = std::make_unique<Model<double, N>>(chain.model<N>());
  auto data = std::make_unique<Data<double, N>>();
  std::string line, text;
  long line_no = 0;
  bool failed = false;
  const auto fail = [&](const std::string& message) {
    err << "gimbal dynamics: line " << line_no << ": " << one_line(message) << '\n' << std::flush;
    failed = true;
  };
  while (std::getline(in, line)) {
    ++line_no;
    if (blank(line)) continue;
    try {
      json parsed;
      try {
        parsed = json::parse(line);
      } catch (const json::parse_error& e) {
        fail("invalid JSON: " + parse_error_text(e));
        continue;
      } catch (const json::out_of_range& e) {  // a number beyond the range of double, like 1e400
        fail("invalid JSON: " + parse_error_text(e));
        continue;
      }
      Request<N> request;
      parse_request<N>(parsed, request);
      text = evaluate<N>(*model, *data, request).dump();
      text += '\n';
      out.write(text.data(), static_cast<std::streamsize>(text.size()));
      out.flush();
      if (!out) break;  // reported below
    } catch (const FieldError& e) {
      fail(e.field().empty() ? std::string(e.what()) : "field '" + e.field() + "': " + e.what());
    } catch (const json::exception& e) {
      fail(std::string("JSON error: ") + e.what());
    }
  }
  if (in.bad()) {
    err << "gimbal dynamics: error reading the input after line " << line_no << '\n';
    return 2;
  }
  if (!output_written(out, err, "dynamics")) return 2;
  return failed ? 1 : 0;
}

}  // namespace

int run_dynamics(const DynamicsOptions& options, std::istream& in, std::ostream& out, std::ostream& err) {
  host::UrdfChain chain;
  try {
    chain = host::load_urdf_file(options.model, options.tool);
  } catch (const host::ModelError& e) {
    err << "gimbal dynamics: " << one_line(e.what()) << '\n';  // a link name may hold a newline
    return 2;
  }
  switch (chain.joints()) {
    case 1: return serve<1>(chain, in, out, err);
    case 2: return serve<2>(chain, in, out, err);
    case 3: return serve<3>(chain, in, out, err);
#ifdef GIMBAL_SANITIZED_BUILD
    // The sanitised test build serves 1, 2, 3 and 7 joints only: each N is most of a minute of
    // CI's CPU under the sanitizers, and the parsing under test does not depend on it.
    case 4:
    case 5:
    case 6:
      err << "gimbal dynamics: " << chain.source << ": this build (sanitised, for tests) serves 1, 2, 3 and 7 joints\n";
      return 2;
#else
    case 4: return serve<4>(chain, in, out, err);
    case 5: return serve<5>(chain, in, out, err);
    case 6: return serve<6>(chain, in, out, err);
#endif
    case 7: return serve<7>(chain, in, out, err);
    default:
      err << "gimbal dynamics: " << chain.source << ": the chain " << chain.base_link << " -> " << chain.tool_link
          << " has " << chain.joints() << " moving joints; gimbal dynamics supports 1 to " << kMaxJoints << '\n';
      return 2;
  }
}

void add_dynamics_command(CLI::App& app, CommandRun& run) {
  auto options = std::make_shared<DynamicsOptions>();
  CLI::App* sub = app.add_subcommand(
      "dynamics",
      "Dynamics of a URDF chain (1 to 7 joints) on a moving base; JSON lines on stdin -> stdout");
  sub->add_option("-m,--model", options->model, "URDF file of the chain")->required()->type_name("FILE.urdf");
  sub->add_option("-t,--tool", options->tool, "tool link (default: the leaf link at the end of the chain)")
      ->type_name("LINK");
  sub->footer(kHelpFooter);
  sub->callback([options, &run] {
    run = [options] { return run_dynamics(*options, std::cin, std::cout, std::cerr); };
  });
}

}  // namespace gimbal::cli
