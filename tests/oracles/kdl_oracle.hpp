// Orocos KDL as a test oracle for the fixed-base dynamics of a URDF chain.
//
// Test-only, written against KDL's own API, never against firmware/core. The KDL::Chain is
// built from urdfdom the way kdl_parser does it (kdl_oracle.cpp); KDL types stay out of
// this header.
//
// KDL handles a fixed base only: the base pose enters through the direction of gravity in
// the base frame (R^T g); a base twist must be zero, and of the base acceleration only the
// linear part is allowed (folded into gravity: a base accelerating with a is the same as
// gravity g - R a). The URDF's viscous damping is not part of KDL's dynamics and is added as
// +b qd in inverse_dynamics (the same convention as MuJoCo); Coulomb friction is ignored.
#pragma once

#include "oracle_types.hpp"

#include <memory>
#include <string>
#include <vector>

namespace KDL {
class Chain;
}

namespace gimbal::oracle {

class KdlOracle {
 public:
  /// \throws std::runtime_error when the URDF cannot be read or is not a serial chain.
  explicit KdlOracle(const std::string& urdf_path, const std::string& tool_link = "");
  ~KdlOracle();
  KdlOracle(const KdlOracle&) = delete;
  KdlOracle& operator=(const KdlOracle&) = delete;

  int dof() const;
  const std::vector<std::string>& joint_names() const;
  const std::string& base_link() const;
  const std::string& tool_link() const;
  /// URDF <dynamics damping> of the chain joints [N m s/rad].
  Eigen::VectorXd damping() const;

  /// ChainIdSolver_RNE: tau = M qdd + c + g - J^T tip_wrench + damping qd.
  /// \throws std::invalid_argument for a nonzero base twist or base angular acceleration.
  Eigen::VectorXd inverse_dynamics(const State& s);
  /// ChainDynParam::JntToMass.
  Eigen::MatrixXd mass_matrix(const Eigen::VectorXd& q);
  /// ChainDynParam::JntToCoriolis: the vector C(q, qd) qd.
  Eigen::VectorXd coriolis(const Eigen::VectorXd& q, const Eigen::VectorXd& qd);
  /// ChainDynParam::JntToGravity for a base at rest with the given orientation.
  Eigen::VectorXd gravity_torque(const Eigen::VectorXd& q, const Eigen::Vector4d& base_quaternion_wxyz,
                                 const Eigen::Vector3d& gravity = Eigen::Vector3d(0, 0, -9.81));
  /// ChainFkSolverPos_recursive: pose of the tool link in the root link frame (4x4).
  Eigen::Matrix4d tool_pose(const Eigen::VectorXd& q);
  /// ChainJntToJacSolver: tool Jacobian, rows [omega; v] of the tool-link origin, both in
  /// the root frame (KDL's reference point = the tool origin).
  Eigen::MatrixXd tool_jacobian(const Eigen::VectorXd& q);

  /// The chain as built from the URDF, for benchmarks that time KDL's own solvers.
  const KDL::Chain& chain() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace gimbal::oracle
