// `gimbal model header`: the generated constants give back the model loaded from the URDF,
// bit for bit in double and as the rounded double in float; the derived constants that
// finalize() computes on the target agree with the host's; bad input is refused by name.
#include "model_gimbal_yrp.hpp"

#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"
#include "../support/temp_dir.hpp"

#include <gtest/gtest.h>

#include <unistd.h>

#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace {

using gimbal::Model;

std::string urdf() { return std::string(GIMBAL_SOURCE_DIR) + "/sim/models/gimbal_yrp.urdf"; }

template <typename A, typename B> void expect_same(const A& a, const B& b, const char* what) {
  ASSERT_EQ(a.rows(), b.rows()) << what;
  ASSERT_EQ(a.cols(), b.cols()) << what;
  for (Eigen::Index r = 0; r < a.rows(); ++r)
    for (Eigen::Index c = 0; c < a.cols(); ++c) EXPECT_EQ(a(r, c), b(r, c)) << what << "(" << r << "," << c << ")";
}

template <typename S> void expect_parameters(const Model<S, 3>& g, const Model<double, 3>& ref) {
  const auto c = [](const auto& m) { return m.template cast<S>().eval(); };
  expect_same(g.base_inertia, c(ref.base_inertia), "base_inertia");
  for (std::size_t i = 0; i < 3; ++i) {
    expect_same(g.home[i].R, c(ref.home[i].R), "home.R");
    expect_same(g.home[i].p, c(ref.home[i].p), "home.p");
  }
  expect_same(g.screw, c(ref.screw), "screw");
  expect_same(g.inertia, c(ref.inertia), "inertia");
  expect_same(g.mass, c(ref.mass), "mass");
  expect_same(g.tool.R, c(ref.tool.R), "tool.R");
  expect_same(g.tool.p, c(ref.tool.p), "tool.p");
  expect_same(g.gravity, c(ref.gravity), "gravity");
  expect_same(g.viscous, c(ref.viscous), "viscous");
  expect_same(g.coulomb, c(ref.coulomb), "coulomb");
  expect_same(g.lower, c(ref.lower), "lower");
  expect_same(g.upper, c(ref.upper), "upper");
  expect_same(g.velocity_limit, c(ref.velocity_limit), "velocity_limit");
  expect_same(g.effort_limit, c(ref.effort_limit), "effort_limit");
}

TEST(ModelHeader, DoubleConstantsAreTheUrdfModelBitForBit) {
  const Model<double, 3> ref = gimbal::host::load_urdf_file(urdf()).model<3>();
  const Model<double, 3> gen = gimbal::generated::gimbal_yrp<double>();
  expect_parameters(gen, ref);
  // finalize() on the generated parameters derives what the host derived.
  for (std::size_t i = 0; i < 3; ++i) {
    expect_same(gen.joint_home[i].R, ref.joint_home[i].R, "joint_home.R");
    expect_same(gen.joint_inertia[i], ref.joint_inertia[i], "joint_inertia");
  }
  // And the dynamics agree exactly (same inputs, same code).
  gimbal::Data<double, 3> d1, d2;
  const Eigen::Vector3d q(0.3, -0.2, 0.9), qd(0.1, 0.5, -0.3), qdd(1, -2, 0.5);
  gimbal::BaseMotion<double> base;
  expect_same(gimbal::rnea<double, 3>(gen, d1, base, q, qd, qdd), gimbal::rnea<double, 3>(ref, d2, base, q, qd, qdd),
              "rnea");
}

TEST(ModelHeader, FloatConstantsAreTheRoundedDoubles) {
  const Model<double, 3> ref = gimbal::host::load_urdf_file(urdf()).model<3>();
  expect_parameters(gimbal::generated::gimbal_yrp<float>(), ref);
}

int run(const std::string& args) {
  const std::string cmd = std::string(GIMBAL_CLI_EXE) + " " + args + " > /dev/null 2>&1";
  const int st = std::system(cmd.c_str());
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

TEST(ModelHeader, BadInputIsRefusedWithAnError) {
  EXPECT_EQ(run("model header --urdf /nonexistent.urdf"), 2);
  EXPECT_EQ(run("model header --urdf " + urdf() + " --name 3bad"), 2);
  EXPECT_EQ(run("model header --urdf " + urdf() + " --tool no_such_link"), 2);
  EXPECT_EQ(run("model header --urdf " + urdf() + " -o /nonexistent_dir/x.hpp"), 2);
  EXPECT_EQ(run("model header --urdf " + urdf()), 0);  // the positive control
}

namespace fs = std::filesystem;

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

using Scratch = gimbal::test::TempDir;  // a temporary directory, removed with what it holds

struct Output {
  int status = -1;
  std::string out, err;
};

Output run_captured(const Scratch& s, const std::string& args) {
  const fs::path out = s.path() / "stdout", err = s.path() / "stderr";
  const std::string cmd = std::string(GIMBAL_CLI_EXE) + " " + args + " > " + out.string() + " 2> " + err.string();
  const int st = std::system(cmd.c_str());
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, slurp(out), slurp(err)};
}

// One revolute joint; the moving link's name is given as XML attribute text.
std::string one_joint_urdf(const std::string& link_name_xml) {
  const std::string in = "<inertial><mass value=\"0.1\"/><inertia ixx=\"1e-4\" iyy=\"1e-4\" izz=\"1e-4\" "
                         "ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>";
  return "<robot name=\"r\"><link name=\"base\">" + in + "</link><link name=\"" + link_name_xml + "\">" + in +
         "</link><joint name=\"j1\" type=\"continuous\"><parent link=\"base\"/><child link=\"" + link_name_xml +
         "\"/><axis xyz=\"0 0 1\"/></joint></robot>";
}

}  // namespace

// A link name with a newline must not start a live line (here "#error") in the header, nor may
// "*/" or a backslash reach it raw: the names are escaped inside the first-line comment.
TEST(ModelHeader, NamesInTheCommentAreEscaped) {
  Scratch s;
  const fs::path urdf_path = s.path() / "evil.urdf";
  std::ofstream(urdf_path, std::ios::binary) << one_joint_urdf("arm&#10;#error injected */ \\ &quot;q&quot;&#13;");
  const Output r = run_captured(s, "model header --urdf " + urdf_path.string());
  ASSERT_EQ(r.status, 0) << r.err;
  std::istringstream lines(r.out);
  std::string first, second;
  std::getline(lines, first);
  std::getline(lines, second);
  EXPECT_EQ(first.rfind("// Generated by `gimbal model header`", 0), 0u) << first;
  EXPECT_NE(first.find("tool arm\\x0a#error injected *\\x2f \\x5c \"q\"\\x0d, 1 joints"), std::string::npos) << first;
  EXPECT_EQ(second, "#pragma once");
  EXPECT_EQ(r.out.find("\n#error"), std::string::npos);
  EXPECT_EQ(r.out.find("*/"), std::string::npos);
  EXPECT_EQ(r.out.find('\r'), std::string::npos);
}

TEST(ModelHeader, KeywordsAndReservedNamesAreRefused) {
  Scratch s;
  for (const std::string name : {"class", "int", "and", "co_await", "S", "Model", "kInf", "kParameters", "__x", "_Upper"}) {
    const Output r = run_captured(s, "model header --urdf " + urdf() + " --name " + name);
    EXPECT_EQ(r.status, 2) << name;
    EXPECT_EQ(r.out, "") << name;
    EXPECT_NE(r.err.find("--name '" + name + "'"), std::string::npos) << r.err;
  }
  EXPECT_NE(run_captured(s, "model header --urdf " + urdf() + " --name class").err.find("is a C++ keyword"),
            std::string::npos);
  EXPECT_EQ(run_captured(s, "model header --urdf " + urdf() + " --name class_").status, 0);
}

// -o naming a directory: the reason is given and no DIR.tmp is left behind.
TEST(ModelHeader, OutputThatCannotBeReplacedGivesTheReasonAndLeavesNoTemporary) {
  Scratch s;
  const fs::path dir = s.path() / "out.hpp";
  fs::create_directory(dir);
  const Output r = run_captured(s, "model header --urdf " + urdf() + " -o " + dir.string());
  EXPECT_EQ(r.status, 2);
  EXPECT_NE(r.err.find("cannot replace " + dir.string() + ": "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("directory"), std::string::npos) << r.err;  // "Is a directory"
  EXPECT_FALSE(fs::exists(dir.string() + ".tmp"));
  EXPECT_TRUE(fs::is_directory(dir));
  // And a file is written in place, with no temporary left either.
  const fs::path file = s.path() / "model.hpp";
  ASSERT_EQ(run_captured(s, "model header --urdf " + urdf() + " -o " + file.string()).status, 0);
  EXPECT_EQ(slurp(file).rfind("// Generated by", 0), 0u);
  EXPECT_FALSE(fs::exists(file.string() + ".tmp"));
}
