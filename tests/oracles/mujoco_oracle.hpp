// MuJoCo (2.2.2) as a test oracle for the moving-base dynamics of a URDF chain.
//
// Test-only. Written against MuJoCo's own API, never against firmware/core: the point is an
// independent implementation. MuJoCo types stay out of this header.
//
// How the URDF reaches MuJoCo (see mujoco_oracle.cpp for the details and the reasons):
//  1. The URDF text is preprocessed (TinyXML, the parser urdfdom itself uses):
//     - every <inertial> is diagonalised here with Eigen's SelfAdjointEigenSolver and
//       rewritten as rpy + principal moments, because MuJoCo's compile-time diagonalisation
//       of a full inertia tensor is only accurate to about 1e-9 (measured: see
//       test_oracles_agree.cpp, MujocoImport.*);
//     - a link named "world" and a "floating" joint world -> root link are added: MuJoCo's
//       URDF importer maps the link "world" onto its world body and the floating joint onto
//       a free joint, so the root link becomes a free-floating body, at full precision
//       (mj_saveLastXML prints 6 significant digits, so an MJCF round trip is not an option);
//     - a <mujoco><compiler .../></mujoco> block fixes the import: fusestatic="false" (the
//       tool link stays a body of its own, no merged inertia to re-diagonalise),
//       inertiafromgeom="false", balanceinertia="false", boundmass/boundinertia 0,
//       discardvisual="true"; visuals and collisions are removed.
//  2. mj_loadXML reads that text from a MuJoCo virtual file system.
//  3. The constraint solver is disabled (joint limits, contacts, and the URDF's Coulomb
//     friction, which MuJoCo imports as frictionloss: a constraint), so qfrc_inverse is
//     M qacc + c + g + damping qd exactly.
#pragma once

#include "oracle_types.hpp"

#include <memory>
#include <string>
#include <vector>

struct mjModel_;
struct mjData_;

namespace gimbal::oracle {

/// The model always has the free base; a fixed base is the special case of zero base twist
/// and twist_dot (the joint torques are the same), its orientation given by the quaternion.
/// Not thread-safe (one mjData per oracle).
class MujocoOracle {
 public:
  /// Loads the URDF (the chain runs from the root link to tool_link, or to the only leaf).
  /// diagonalise_inertias = false hands MuJoCo the full tensors (its own compile-time
  /// diagonalisation, about 1e-9 accurate): only for measuring that error.
  /// \throws std::runtime_error when the file cannot be read or is not a serial chain.
  explicit MujocoOracle(const std::string& urdf_path, const std::string& tool_link = "",
                        bool diagonalise_inertias = true);
  ~MujocoOracle();
  MujocoOracle(const MujocoOracle&) = delete;
  MujocoOracle& operator=(const MujocoOracle&) = delete;

  /// Number of joints of the chain (the free joint of the base excluded).
  int dof() const { return static_cast<int>(joint_names_.size()); }
  const std::vector<std::string>& joint_names() const { return joint_names_; }
  const std::string& base_link() const { return base_link_; }
  const std::string& tool_link() const { return tool_link_; }

  /// Viscous damping of the chain joints as MuJoCo holds it (dof_damping) [N m s/rad].
  Eigen::VectorXd damping() const;
  /// Total mass of all bodies, base included [kg].
  double total_mass() const;

  /// Inverse dynamics on a moving base (mj_inverse with the free joint's acceleration set
  /// from the base motion): actuator torques tau = M qdd + c + g + damping qd - J^T tip_wrench.
  /// \param[out] base_wrench if given: the wrench the vehicle applies to the root link,
  ///   [moment; force] in {0}, moment about the origin of {0}.
  Eigen::VectorXd inverse_dynamics(const State& s, Vector6d* base_wrench = nullptr);
  /// The same without MuJoCo's passive forces (no damping term).
  Eigen::VectorXd inverse_dynamics_no_damping(const State& s, Vector6d* base_wrench = nullptr);

  /// Joint block of MuJoCo's joint-space inertia (mj_fullM of qM), dof x dof.
  Eigen::MatrixXd mass_matrix(const Eigen::VectorXd& q);
  /// c + g on the moving base: inverse dynamics with qdd = 0, no damping, no tip wrench.
  Eigen::VectorXd bias(const State& s);
  /// g(q) for a base at rest with orientation base_quaternion_wxyz.
  Eigen::VectorXd gravity_torque(const Eigen::VectorXd& q, const Eigen::Vector4d& base_quaternion_wxyz,
                                 const Eigen::Vector3d& gravity = Eigen::Vector3d(0, 0, -9.81));

  /// Pose of the tool link frame in the root link frame (4x4 homogeneous), MuJoCo kinematics.
  Eigen::Matrix4d tool_pose(const Eigen::VectorXd& q);

  /// Momentum of the whole system (all bodies) in the world frame, [angular about the world
  /// origin; linear], from MuJoCo's forward kinematics and velocities (not from mj_inverse).
  Vector6d momentum(const State& s);
  /// Centre of mass of the whole system (all bodies) in the world, MuJoCo kinematics.
  Eigen::Vector3d center_of_mass_world(const State& s);
  /// Total gravity wrench on all bodies in the world frame, [moment about the world origin;
  /// force], for the positions of s.
  Vector6d gravity_wrench_world(const State& s);

  /// Self-check of the import: the largest difference between the inertial data MuJoCo
  /// compiled (mass, COM, rotational inertia rebuilt from body_inertia/body_iquat) and the
  /// URDF's, over all links: relative for mass and inertia tensor, absolute for the COM [m].
  double import_inertia_error() const { return import_inertia_error_; }
  /// The same for MuJoCo's own import of the raw URDF (full tensors diagonalised by
  /// MuJoCo's compiler): what the preprocessing avoids.
  static double raw_import_inertia_error(const std::string& urdf_path);

  /// The URDF text handed to MuJoCo.
  const std::string& preprocessed_urdf() const { return urdf_text_; }

  /// Raw MuJoCo objects, for benchmarks that time MuJoCo's own calls.
  mjModel_* mj_model() const { return m_; }
  mjData_* mj_data() const { return d_; }
  /// qpos / qvel addresses of the chain joints and of the free joint.
  const std::vector<int>& qpos_addresses() const { return qpos_adr_; }
  const std::vector<int>& dof_addresses() const { return dof_adr_; }
  int free_qpos_address() const { return free_qpos_; }
  int free_dof_address() const { return free_dof_; }

 private:
  void set_state(const State& s, bool with_qacc);
  Eigen::VectorXd inverse_impl(const State& s, Vector6d* base_wrench, bool damping);

  mjModel_* m_ = nullptr;
  mjData_* d_ = nullptr;
  std::string urdf_text_;
  std::string base_link_, tool_link_;
  std::vector<std::string> joint_names_;
  std::vector<int> qpos_adr_, dof_adr_;
  int base_body_ = -1, tool_body_ = -1, free_qpos_ = 0, free_dof_ = 0;
  double import_inertia_error_ = 0;
};

}  // namespace gimbal::oracle
