// URDF import: frames of seed 2.1 (eq 9-13), fixed-link merging, and the errors a bad
// model gets (naming the link or joint and the reason).
#include "core/dynamics.hpp"
#include "host/urdf_model.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>

#include <string>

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
