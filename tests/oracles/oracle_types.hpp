// Shared types of the test oracles (MuJoCo, Orocos KDL): plain Eigen, no project headers,
// so that the oracles stay independent of firmware/core.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace gimbal::oracle {

using Vector6d = Eigen::Matrix<double, 6, 1>;

/// One state of a chain on a moving base, in the project's conventions (docs: DESIGN.md):
///  - base {0} = URDF root link frame; base_twist = [omega; v], the body-frame angular
///    velocity and the velocity of the root frame ORIGIN, both in {0};
///    base_twist_dot = d/dt of those body coordinates (world acceleration of the origin is
///    R (vdot + omega x v)).
///  - tip_wrench = wrench the environment applies to the tool link, [moment; force] in the
///    tool-link frame, moment about the tool-link origin.
///  - joint order = chain order, base to tool.
struct State {
  Eigen::VectorXd q, qd, qdd;
  Eigen::Vector3d base_position = Eigen::Vector3d::Zero();
  Eigen::Vector4d base_quaternion_wxyz = Eigen::Vector4d(1, 0, 0, 0);
  Vector6d base_twist = Vector6d::Zero();
  Vector6d base_twist_dot = Vector6d::Zero();
  Eigen::Vector3d gravity = Eigen::Vector3d(0, 0, -9.81);
  Vector6d tip_wrench = Vector6d::Zero();

  /// A state with n joints, everything at rest, base at the world origin.
  static State at_rest(Eigen::Index n) {
    State s;
    s.q = Eigen::VectorXd::Zero(n);
    s.qd = Eigen::VectorXd::Zero(n);
    s.qdd = Eigen::VectorXd::Zero(n);
    return s;
  }
  /// Base rotation R_{s,0} from the (normalised) quaternion.
  Eigen::Matrix3d base_rotation() const {
    return Eigen::Quaterniond(base_quaternion_wxyz(0), base_quaternion_wxyz(1), base_quaternion_wxyz(2),
                              base_quaternion_wxyz(3))
        .normalized()
        .toRotationMatrix();
  }
};

}  // namespace gimbal::oracle
