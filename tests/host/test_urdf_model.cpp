// URDF import: frames of seed 2.1 (eq 9-13), fixed-link merging, and the errors a bad
// model gets (naming the link or joint and the reason).
#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <pthread.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

using gimbal::host::load_urdf_file;
using gimbal::host::load_urdf_string;
using gimbal::host::ModelError;

namespace {

std::string make_link(const std::string& name, const std::string& inertial) {
  return "<link name=\"" + name + "\">" + inertial + "</link>";
}
std::string inertial(double m, const std::string& xyz, const std::string& rpy, double ixx, double iyy,
                     double izz, double ixy = 0, double ixz = 0, double iyz = 0) {
  return "<inertial><origin xyz=\"" + xyz + "\" rpy=\"" + rpy + "\"/><mass value=\"" + std::to_string(m) +
         "\"/><inertia ixx=\"" + std::to_string(ixx) + "\" iyy=\"" + std::to_string(iyy) + "\" izz=\"" +
         std::to_string(izz) + "\" ixy=\"" + std::to_string(ixy) + "\" ixz=\"" + std::to_string(ixz) +
         "\" iyz=\"" + std::to_string(iyz) + "\"/></inertial>";
}
std::string make_joint(const std::string& name, const std::string& type, const std::string& parent,
                  const std::string& child, const std::string& xyz, const std::string& axis,
                  const std::string& extra = "<limit lower=\"-1\" upper=\"1\" effort=\"2\" velocity=\"3\"/>") {
  return "<joint name=\"" + name + "\" type=\"" + type + "\"><parent link=\"" + parent + "\"/><child link=\"" +
         child + "\"/><origin xyz=\"" + xyz + "\" rpy=\"0 0 0\"/><axis xyz=\"" + axis + "\"/>" + extra +
         "</joint>";
}
std::string robot(const std::string& body) { return "<robot name=\"r\">" + body + "</robot>"; }

// A pendulum: base, one revolute joint about y, a point-ish bob 0.5 m below, a fixed tool.
std::string pendulum(const std::string& joint_type = "revolute", const std::string& axis = "0 1 0",
                     double mass = 2.0) {
  return robot(make_link("base", inertial(1.0, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
               make_link("arm", inertial(mass, "0 0 -0.5", "0 0 0", 0.001, 0.002, 0.003)) +
               make_link("tool", "") + make_joint("j1", joint_type, "base", "arm", "0 0 1", axis) +
               make_joint("jt", "fixed", "arm", "tool", "0 0 -0.6", "1 0 0", ""));
}

void expect_error(const std::string& xml, const std::string& needle1, const std::string& needle2) {
  try {
    (void)load_urdf_string(xml, "", "bad.urdf");
    FAIL() << "no error; expected one naming " << needle1;
  } catch (const ModelError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bad.urdf"), std::string::npos) << what;
    EXPECT_NE(what.find(needle1), std::string::npos) << what;
    EXPECT_NE(what.find(needle2), std::string::npos) << what;
  }
}

}  // namespace

TEST(UrdfModel, PendulumGravityTorqueMatchesHandCalculation) {
  const auto chain = load_urdf_string(pendulum());
  ASSERT_EQ(chain.joints(), 1);
  EXPECT_EQ(chain.base_link, "base");
  EXPECT_EQ(chain.tool_link, "tool");
  const auto model = chain.model<1>();
  gimbal::Data<double, 1> data;
  // Swinging the bob by q about +y moves it to x = -0.5 sin q; gravity torque about +y
  // that the motor must supply is m g 0.5 sin q (the bob pulls back toward -q).
  for (double q : {0.0, 0.3, -1.2, 2.5}) {
    Eigen::Matrix<double, 1, 1> qv(q);
    gimbal::gravity_torque(model, data, gimbal::Mat3<double>::Identity(), qv);
    EXPECT_NEAR(data.gravity(0), 2.0 * 9.81 * 0.5 * std::sin(q), 1e-12) << q;
    gimbal::mass_matrix(model, data, qv);
    EXPECT_NEAR(data.M(0, 0), 0.002 + 2.0 * 0.25, 1e-12);
  }
  // Tool frame: 1 m up, then 0.6 m down the arm.
  gimbal::forward_kinematics(model, data, Eigen::Matrix<double, 1, 1>(0.0));
  EXPECT_NEAR((data.tool.p - gimbal::Vec3<double>(0, 0, 0.4)).norm(), 0, 1e-15);
  EXPECT_NEAR((data.tool.R - gimbal::Mat3<double>::Identity()).norm(), 0, 1e-15);
  EXPECT_DOUBLE_EQ(model.lower(0), -1);
  EXPECT_DOUBLE_EQ(model.upper(0), 1);
  EXPECT_DOUBLE_EQ(model.effort_limit(0), 2);
  EXPECT_DOUBLE_EQ(model.velocity_limit(0), 3);
}

TEST(UrdfModel, LinkFramesArePrincipalWithProperRotation) {  // eq 9-11, correction 7
  // Full inertia tensors with products of inertia, rotated inertial frames.
  const std::string xml =
      robot(make_link("base", inertial(1.0, "0.1 0 0", "0.2 0.3 0.4", 0.02, 0.03, 0.04)) +
            make_link("a", inertial(1.5, "0.1 -0.2 0.05", "0.5 -0.4 1.1", 0.05, 0.04, 0.07, 0.01, -0.005, 0.008)) +
            make_link("b", inertial(0.7, "0 0.3 0", "0 0 0", 0.02, 0.03, 0.035, -0.004, 0.002, 0.001)) +
            make_joint("j1", "continuous", "base", "a", "0 0 0.2", "0 0 1", "") +
            make_joint("j2", "continuous", "a", "b", "0.3 0 0", "0.6 0.8 0", ""));
  const auto chain = load_urdf_string(xml);
  ASSERT_EQ(chain.joints(), 2);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto& P = chain.com_frame[k].R;
    EXPECT_NEAR(P.determinant(), 1.0, 1e-12);
    EXPECT_NEAR((P.transpose() * P - gimbal::Mat3<double>::Identity()).norm(), 0, 1e-12);
    EXPECT_NEAR(chain.screw[k].head<3>().norm(), 1.0, 1e-12);
  }
  // Link b's inertia in its URDF frame is reproduced by P diag(lambda) P^T.
  gimbal::Mat3<double> Ib;
  Ib << 0.02, -0.004, 0.002, -0.004, 0.03, 0.001, 0.002, 0.001, 0.035;
  const auto& P = chain.com_frame[1].R;
  EXPECT_NEAR((P * chain.inertia[1].asDiagonal() * P.transpose() - Ib).norm(), 0, 1e-15);
  EXPECT_NEAR((chain.com_frame[1].p - gimbal::Vec3<double>(0, 0.3, 0)).norm(), 0, 1e-15);
}

TEST(UrdfModel, FixedChildrenAreMergedIntoTheirParent) {
  // The same body split into two links joined by a fixed joint gives the same dynamics.
  const std::string split =
      robot(make_link("base", inertial(1.0, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
            make_link("a", inertial(1.0, "0 0 -0.5", "0 0 0", 0.01, 0.01, 0.01)) +
            make_link("a2", inertial(1.0, "0 0 -0.5", "0 0 0", 0.01, 0.01, 0.01)) + make_link("tool", "") +
            make_link("sensor", inertial(0.1, "0.2 0 0", "0 0 0", 1e-4, 1e-4, 1e-4)) +
            make_joint("j1", "revolute", "base", "a", "0 0 1", "0 1 0") +
            make_joint("f1", "fixed", "a", "a2", "0 0 -1", "1 0 0", "") +
            make_joint("f2", "fixed", "base", "sensor", "0 0 0", "1 0 0", "") +
            make_joint("jt", "fixed", "a2", "tool", "0 0 0", "1 0 0", ""));
  const auto chain = load_urdf_string(split);
  ASSERT_EQ(chain.joints(), 1);
  EXPECT_EQ(chain.tool_link, "tool");  // sensor is a leaf too, but after no moving joint
  EXPECT_DOUBLE_EQ(chain.mass[0], 2.0);
  EXPECT_NEAR((chain.com_frame[0].p - gimbal::Vec3<double>(0, 0, -1.0)).norm(), 0, 1e-15);
  // Rod of two point-ish masses 0.5 m from the COM: 0.01 * 2 + 2 * 1 * 0.25 about x and y.
  EXPECT_NEAR(chain.inertia[0].maxCoeff(), 0.52, 1e-12);
  EXPECT_NEAR(chain.base_inertia(3, 3), 1.1, 1e-15);  // base mass + sensor
}

// An axis printed to five digits (as CAD exporters write them) is normalised, and the model is
// the exact axis's: the bob swings about (0, 1, 1) / sqrt 2 through the same rotation. Further
// from unit length than 1e-3 is refused (NamesTheJointOrLinkAndTheReason).
TEST(UrdfModel, AnAxisPrintedToFewDigitsIsNormalised) {
  const auto rounded = load_urdf_string(pendulum("revolute", "0 0.70711 0.70711")).model<1>();
  const auto exact = load_urdf_string(pendulum("revolute", "0 0.70710678118654752 0.70710678118654752")).model<1>();
  gimbal::Data<double, 1> a, b;
  for (double q : {0.3, -0.9}) {
    const Eigen::Matrix<double, 1, 1> qv(q);
    gimbal::forward_kinematics(rounded, a, qv);
    gimbal::forward_kinematics(exact, b, qv);
    EXPECT_LT((a.tool.R - b.tool.R).norm(), 1e-15) << q;
    EXPECT_LT((a.tool.p - b.tool.p).norm(), 1e-15) << q;
    // A rotation by q about the unit axis: the tool's z turns by q about it, not by 1.0000012 q.
    const gimbal::Vec3<double> u(0, std::sqrt(0.5), std::sqrt(0.5));
    EXPECT_NEAR(std::acos(std::clamp(a.tool.R.col(0).dot(gimbal::Vec3<double>::UnitX()), -1.0, 1.0)), std::abs(q), 1e-14);
    EXPECT_LT((a.tool.R * u - u).norm(), 1e-15) << q;
  }
  expect_error(pendulum("revolute", "0 0.7 0.7"), "joint 'j1'", "not a unit vector");  // 1e-2 short
}

TEST(UrdfModel, WrongJointCountForN) {
  const auto chain = load_urdf_string(pendulum(), "", "pendulum.urdf");
  try {
    (void)chain.model<3>();
    FAIL();
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("1 moving joints, the model is built for 3"), std::string::npos) << e.what();
  }
}

TEST(UrdfModelErrors, NamesTheJointOrLinkAndTheReason) {
  expect_error(pendulum("prismatic"), "joint 'j1'", "prismatic is not supported");
  expect_error(pendulum("floating"), "joint 'j1'", "not supported");
  expect_error(pendulum("revolute", "0 1 0.1"), "joint 'j1'", "not a unit vector");
  expect_error(pendulum("revolute", "0 1 0", 0.0), "link 'arm'", "zero mass");
  expect_error(robot(make_link("base", "") + make_link("arm", "") + make_joint("j1", "revolute", "base", "arm", "0 0 0", "1 0 0")),
               "link 'arm'", "no <inertial>");
  expect_error(robot(make_link("base", "") + make_link("arm", inertial(1, "0 0 0", "0 0 0", 0.01, -0.02, 0.01)) +
                     make_joint("j1", "revolute", "base", "arm", "0 0 0", "1 0 0")),
               "link 'arm'", "not positive semi-definite");
  expect_error(robot(make_link("base", "") + make_link("arm", inertial(1, "0 0 0", "0 0 0", 0.01, 0.01, 0.05)) +
                     make_joint("j1", "revolute", "base", "arm", "0 0 0", "1 0 0")),
               "link 'arm'", "triangle inequality");
  expect_error(robot(make_link("base", "") + make_link("arm", inertial(0, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
                     make_joint("j1", "revolute", "base", "arm", "0 0 0", "1 0 0")),
               "link 'arm'", "zero mass");
  expect_error(robot(make_link("base", "") + make_link("arm", inertial(-1, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
                     make_joint("j1", "revolute", "base", "arm", "0 0 0", "1 0 0")),
               "link 'arm'", "negative mass");
  // A mimic joint (coupled to another, not a motor of its own).
  expect_error(robot(make_link("base", "") + make_link("a", inertial(1, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
                     make_link("b", inertial(1, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
                     make_joint("ja", "revolute", "base", "a", "0 0 0", "1 0 0") +
                     make_joint("jb", "continuous", "a", "b", "0 0 0.1", "0 1 0", "<mimic joint=\"ja\" multiplier=\"2\"/>")),
               "joint 'jb'", "<mimic joint=\"ja\"> is not supported");
  // A tree: two moving branches.
  expect_error(robot(make_link("base", "") + make_link("a", inertial(1, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
                     make_link("b", inertial(1, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
                     make_joint("ja", "revolute", "base", "a", "0 0 0", "1 0 0") +
                     make_joint("jb", "revolute", "base", "b", "0 0 0", "1 0 0")),
               "several tool candidates", "'a'");
  expect_error(robot(make_link("base", "")), "no revolute or continuous joint", "base");
  expect_error("<robot name=\"r\"><link name=\"a\"/><joint name=\"j\" type=\"revolute\"></robot>",
               "not a valid URDF", "");
  expect_error("this is not xml", "not a valid URDF", "");
  expect_error(robot(make_link("base", "") + make_link("arm", inertial(1, "0 0 nan", "0 0 0", 0.01, 0.01, 0.01)) +
                     make_joint("j1", "revolute", "base", "arm", "0 0 0", "1 0 0")),
               "bad.urdf", "");
}

TEST(UrdfModelErrors, NamedToolAndMissingFile) {
  EXPECT_THROW((void)load_urdf_string(pendulum(), "nope"), ModelError);
  try {
    (void)load_urdf_file("/nonexistent/model.urdf");
    FAIL();
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/model.urdf: cannot open"), std::string::npos);
  }
  // A tree whose branch moves: naming the tool does not make it a chain.
  const std::string tree =
      robot(make_link("base", "") + make_link("a", inertial(1, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
            make_link("b", inertial(1, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) +
            make_joint("ja", "revolute", "base", "a", "0 0 0", "1 0 0") + make_joint("jb", "revolute", "base", "b", "0 0 0", "1 0 0"));
  try {
    (void)load_urdf_string(tree, "a", "bad.urdf");
    FAIL();
  } catch (const ModelError& e) {
    EXPECT_NE(std::string(e.what()).find("not a chain: link 'base' branches into link 'b'"), std::string::npos)
        << e.what();
  }
}

namespace {

// base -j1 (revolute)-> arm -f (fixed)-> cam: cam is a payload merged into arm.
std::string payload_robot(const std::string& arm_inertial, const std::string& cam_inertial) {
  return robot(make_link("base", inertial(1.0, "0 0 0", "0 0 0", 0.01, 0.01, 0.01)) + make_link("arm", arm_inertial) +
               make_link("cam", cam_inertial) + make_joint("j1", "revolute", "base", "arm", "0 0 -0.05", "0 1 0") +
               make_joint("f", "fixed", "arm", "cam", "0.1 0 0", "0 0 1", ""));
}

const std::string kGoodInertial =
    "<inertial><origin xyz=\"0 0 -0.01\" rpy=\"0 0 0\"/><mass value=\"0.5\"/>"
    "<inertia ixx=\"1e-3\" iyy=\"1e-3\" izz=\"1e-3\" ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>";

std::string replaced(std::string s, const std::string& from, const std::string& to) {
  const auto at = s.find(from);
  if (at == std::string::npos) throw std::logic_error("no '" + from + "' in the text");
  return s.replace(at, from.size(), to);
}

}  // namespace

// urdfdom drops an <inertial> it cannot read and still returns the model; on a fixed payload
// that silently lost the payload's mass. Each bad attribute is refused by file, link and value.
TEST(UrdfModelErrors, UnreadableInertialIsRefusedOnFixedAndMovingLinks) {
  const auto good = load_urdf_string(payload_robot(kGoodInertial, kGoodInertial));
  ASSERT_EQ(good.joints(), 1);
  EXPECT_DOUBLE_EQ(good.mass[0], 1.0);  // arm + cam
  struct Bad {
    std::string from, to, message;
  };
  const std::vector<Bad> bad{
      {"value=\"0.5\"", "value=\"0,5\"", "<inertial>: mass value \"0,5\" is not a number"},
      {"value=\"0.5\"", "value=\"nan\"", "mass value \"nan\" is not a number"},
      {"value=\"0.5\"", "value=\"inf\"", "mass value \"inf\" is not a number"},
      {"value=\"0.5\"", "value=\"heavy\"", "mass value \"heavy\" is not a number"},
      {"value=\"0.5\"", "value=\"\"", "mass value \"\" is not a number"},
      {"value=\"0.5\"", "value=\"0.5 \"", "mass value \"0.5 \" is not a number"},
      {"<mass value=\"0.5\"/>", "<mass/>", "<mass> has no value attribute"},
      {"<mass value=\"0.5\"/>", "", "no <mass> element"},
      {"ixx=\"1e-3\"", "ixx=\"1e-3x\"", "inertia ixx \"1e-3x\" is not a number"},
      {"iyz=\"0\"", "iyz=\"nan\"", "inertia iyz \"nan\" is not a number"},
      {"izz=\"1e-3\"", "", "<inertia> has no izz attribute"},
      {"xyz=\"0 0 -0.01\"", "xyz=\"0 0\"", "origin xyz \"0 0\" is not three numbers"},
      {"rpy=\"0 0 0\"", "rpy=\"0 0 x\"", "origin rpy \"0 0 x\" is not three numbers"},
  };
  for (const auto& b : bad) {
    const std::string broken = replaced(kGoodInertial, b.from, b.to);
    SCOPED_TRACE(broken);
    expect_error(payload_robot(kGoodInertial, broken), "bad.urdf: link 'cam': ", b.message);  // fixed payload
    expect_error(payload_robot(broken, kGoodInertial), "bad.urdf: link 'arm': ", b.message);  // moving link
  }
}

namespace {

// base -j1-> l0 -fixed-> l1 -fixed-> ... -fixed-> l<n>: one moving joint, n fixed ones.
std::string deep_fixed_chain(int n) {
  const std::string in = "<inertial><mass value=\"0.001\"/><inertia ixx=\"1e-6\" iyy=\"1e-6\" izz=\"1e-6\" "
                         "ixy=\"0\" ixz=\"0\" iyz=\"0\"/></inertial>";
  std::string s = "<robot name=\"deep\"><link name=\"base\"/><link name=\"l0\">" + in +
                  "</link><joint name=\"j1\" type=\"continuous\"><parent link=\"base\"/><child link=\"l0\"/>"
                  "<axis xyz=\"0 0 1\"/></joint>";
  for (int i = 1; i <= n; ++i) {
    const std::string l = "l" + std::to_string(i), p = "l" + std::to_string(i - 1);
    s += "<link name=\"" + l + "\">" + in + "</link><joint name=\"f" + std::to_string(i) +
         "\" type=\"fixed\"><parent link=\"" + p + "\"/><child link=\"" + l +
         "\"/><origin xyz=\"0 0 0.001\"/></joint>";
  }
  return s + "</robot>";
}

struct DeepLoad {
  std::string xml, error;
  int joints = 0;
  std::string tool;
  double mass = 0;
};

void* load_deep(void* arg) {
  auto& d = *static_cast<DeepLoad*>(arg);
  try {
    const auto chain = load_urdf_string(d.xml);
    d.joints = chain.joints();
    d.tool = chain.tool_link;
    d.mass = chain.mass.empty() ? 0.0 : chain.mass[0];
  } catch (const std::exception& e) {
    d.error = e.what();
  }
  return nullptr;
}

}  // namespace

// The tree walks (finding the tool, merging fixed links) and freeing urdfdom's model are
// iterative: 30,000 fixed links load on a 1 MiB stack, where one call frame per link would
// overflow it (the probe's 300,000-link chain crashed the default 8 MiB one).
TEST(UrdfModel, DeepFixedChainLoadsOnASmallStack) {
  constexpr int kFixed = 30000;
  DeepLoad d;
  d.xml = deep_fixed_chain(kFixed);
  pthread_attr_t attr;
  ASSERT_EQ(pthread_attr_init(&attr), 0);
  ASSERT_EQ(pthread_attr_setstacksize(&attr, std::size_t{1} << 20), 0);
  pthread_t thread;
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(pthread_create(&thread, &attr, load_deep, &d), 0);
  ASSERT_EQ(pthread_join(thread, nullptr), 0);
  pthread_attr_destroy(&attr);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(d.error, "");
  EXPECT_EQ(d.joints, 1);
  EXPECT_EQ(d.tool, "l" + std::to_string(kFixed));
  EXPECT_NEAR(d.mass, 0.001 * (kFixed + 1), 1e-9);
  EXPECT_LT(seconds, 10.0);  // linear: the path is built without quadratic inserts
}
