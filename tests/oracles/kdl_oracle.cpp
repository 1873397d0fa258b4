// KDL oracle: see kdl_oracle.hpp.
//
// KDL facts this file relies on:
//  - A segment's pose is joint.pose(q) * f_tip; a URDF joint becomes
//    Joint(name, F_origin.p, F_origin.M * axis, RotAxis) (axis through the joint origin, in
//    the parent frame) and f_tip = F_origin, so pose(q) = F_origin * Rot(axis, q): the
//    segment's tip frame is the child link frame (this is what kdl_parser does).
//  - RigidBodyInertia(m, c, Ic) takes the rotational inertia about the COM, in the segment's
//    tip frame; the URDF tensor, given in the inertial frame, is rotated into it first
//    (kdl_parser's "workaround" with a zero-mass RigidBodyInertia rotated by origin.M).
//  - Fixed URDF joints become Joint::None (= Fixed) segments that carry their link's inertia.
//  - ChainIdSolver_RNE's f_ext[i] is the wrench the environment applies to segment i, in the
//    segment's tip frame, about its origin (it is subtracted in the forward sweep).
//  - JntToCoriolis returns C(q, qd) qd (not the matrix).
//  - Code that includes KDL headers must not be built with AVX (-mavx / -march=native): the
//    packaged library uses Eigen with 16-byte alignment and mixed alignment segfaults.
#if defined(__AVX__)
#error "kdl_oracle.cpp must not be compiled with AVX (Eigen alignment mismatch with liborocos-kdl)"
#endif

#include "kdl_oracle.hpp"

#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainidsolver_recursive_newton_euler.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <kdl/rigidbodyinertia.hpp>
#include <kdl/rotationalinertia.hpp>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <stdexcept>

namespace gimbal::oracle {
namespace {

KDL::Vector to_kdl(const urdf::Vector3& v) { return KDL::Vector(v.x, v.y, v.z); }

KDL::Frame to_kdl(const urdf::Pose& p) {
  return KDL::Frame(KDL::Rotation::Quaternion(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w),
                    to_kdl(p.position));
}

KDL::Joint to_kdl(const urdf::Joint& j) {
  const KDL::Frame F = to_kdl(j.parent_to_joint_origin_transform);
  switch (j.type) {
    case urdf::Joint::FIXED:
      return KDL::Joint(j.name, KDL::Joint::None);
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
      return KDL::Joint(j.name, F.p, F.M * to_kdl(j.axis), KDL::Joint::RotAxis);
    default:
      throw std::runtime_error("joint " + j.name + ": type not supported by the oracle");
  }
}

KDL::RigidBodyInertia to_kdl(const urdf::Inertial& i) {
  const KDL::Frame origin = to_kdl(i.origin);
  const KDL::RotationalInertia I_inertial(i.ixx, i.iyy, i.izz, i.ixy, i.ixz, i.iyz);
  // Rotate the tensor from the inertial frame into the link frame (a zero-mass body keeps
  // the rotational inertia about its own origin, which is the COM).
  const KDL::RotationalInertia I_link =
      (origin.M * KDL::RigidBodyInertia(0, KDL::Vector::Zero(), I_inertial)).getRotationalInertia();
  return KDL::RigidBodyInertia(i.mass, origin.p, I_link);
}

Eigen::Matrix3d to_eigen(const KDL::Rotation& R) {
  Eigen::Matrix3d M;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) M(r, c) = R(r, c);
  return M;
}

}  // namespace

struct KdlOracle::Impl {
  KDL::Chain chain;
  std::vector<std::string> joints;
  std::string base, tool;
  Eigen::VectorXd damping;

  unsigned n() const { return chain.getNrOfJoints(); }

  KDL::JntArray to_jnt(const Eigen::VectorXd& v) const {
    if (v.size() != static_cast<Eigen::Index>(n())) throw std::invalid_argument("wrong number of joints");
    KDL::JntArray a(n());
    a.data = v;
    return a;
  }
  static KDL::Vector gravity_in_base(const Eigen::Vector4d& quat, const Eigen::Vector3d& g) {
    const Eigen::Matrix3d R = Eigen::Quaterniond(quat(0), quat(1), quat(2), quat(3)).normalized().toRotationMatrix();
    const Eigen::Vector3d gb = R.transpose() * g;
    return KDL::Vector(gb.x(), gb.y(), gb.z());
  }
};

KdlOracle::KdlOracle(const std::string& urdf_path, const std::string& tool_link) : impl_(std::make_unique<Impl>()) {
  const urdf::ModelInterfaceSharedPtr model = urdf::parseURDFFile(urdf_path);
  if (!model) throw std::runtime_error(urdf_path + ": urdfdom cannot parse it");
  urdf::LinkConstSharedPtr link = model->getRoot();
  if (!link) throw std::runtime_error(urdf_path + ": no root link");
  impl_->base = link->name;
  // The root link's inertia is the vehicle's; KDL's fixed base ignores it (kdl_parser warns).
  while (link->name != tool_link && !link->child_joints.empty()) {
    if (link->child_joints.size() != 1) throw std::runtime_error(urdf_path + ": link " + link->name + " branches");
    const urdf::JointSharedPtr& j = link->child_joints.front();
    const urdf::LinkConstSharedPtr child = model->getLink(j->child_link_name);
    const KDL::RigidBodyInertia I = child->inertial ? to_kdl(*child->inertial) : KDL::RigidBodyInertia::Zero();
    impl_->chain.addSegment(KDL::Segment(child->name, to_kdl(*j), to_kdl(j->parent_to_joint_origin_transform), I));
    if (j->type != urdf::Joint::FIXED) {
      impl_->joints.push_back(j->name);
      impl_->damping.conservativeResize(static_cast<Eigen::Index>(impl_->joints.size()));
      impl_->damping(impl_->damping.size() - 1) = j->dynamics ? j->dynamics->damping : 0.0;
    }
    link = child;
  }
  if (!tool_link.empty() && link->name != tool_link)
    throw std::runtime_error(urdf_path + ": tool link " + tool_link + " not on the chain");
  impl_->tool = link->name;
}

KdlOracle::~KdlOracle() = default;

const KDL::Chain& KdlOracle::chain() const { return impl_->chain; }

int KdlOracle::dof() const { return static_cast<int>(impl_->n()); }
const std::vector<std::string>& KdlOracle::joint_names() const { return impl_->joints; }
const std::string& KdlOracle::base_link() const { return impl_->base; }
const std::string& KdlOracle::tool_link() const { return impl_->tool; }
Eigen::VectorXd KdlOracle::damping() const { return impl_->damping; }

Eigen::VectorXd KdlOracle::inverse_dynamics(const State& s) {
  if (!s.base_twist.isZero(0) || !s.base_twist_dot.head<3>().isZero(0))
    throw std::invalid_argument("KDL oracle: fixed base only (zero base twist and angular acceleration)");
  // Gravity in {0}, with the base's linear acceleration folded in (equivalence principle).
  const Eigen::Matrix3d R = s.base_rotation();
  const Eigen::Vector3d g0 = R.transpose() * s.gravity - s.base_twist_dot.tail<3>();
  KDL::ChainIdSolver_RNE solver(impl_->chain, KDL::Vector(g0.x(), g0.y(), g0.z()));
  const KDL::JntArray q = impl_->to_jnt(s.q), qd = impl_->to_jnt(s.qd), qdd = impl_->to_jnt(s.qdd);
  KDL::Wrenches f_ext(impl_->chain.getNrOfSegments(), KDL::Wrench::Zero());
  // The tool link is the last segment (its tip frame is the tool-link frame).
  f_ext.back() = KDL::Wrench(KDL::Vector(s.tip_wrench(3), s.tip_wrench(4), s.tip_wrench(5)),
                             KDL::Vector(s.tip_wrench(0), s.tip_wrench(1), s.tip_wrench(2)));
  KDL::JntArray tau(impl_->n());
  if (solver.CartToJnt(q, qd, qdd, f_ext, tau) < 0) throw std::runtime_error("KDL ChainIdSolver_RNE failed");
  return tau.data + impl_->damping.cwiseProduct(s.qd);
}

Eigen::MatrixXd KdlOracle::mass_matrix(const Eigen::VectorXd& q) {
  KDL::ChainDynParam dyn(impl_->chain, KDL::Vector::Zero());
  KDL::JntSpaceInertiaMatrix M(static_cast<int>(impl_->n()));
  if (dyn.JntToMass(impl_->to_jnt(q), M) < 0) throw std::runtime_error("KDL JntToMass failed");
  return M.data;
}

Eigen::VectorXd KdlOracle::coriolis(const Eigen::VectorXd& q, const Eigen::VectorXd& qd) {
  KDL::ChainDynParam dyn(impl_->chain, KDL::Vector::Zero());
  KDL::JntArray c(impl_->n());
  if (dyn.JntToCoriolis(impl_->to_jnt(q), impl_->to_jnt(qd), c) < 0) throw std::runtime_error("KDL JntToCoriolis failed");
  return c.data;
}

Eigen::VectorXd KdlOracle::gravity_torque(const Eigen::VectorXd& q, const Eigen::Vector4d& base_quaternion_wxyz,
                                          const Eigen::Vector3d& gravity) {
  KDL::ChainDynParam dyn(impl_->chain, Impl::gravity_in_base(base_quaternion_wxyz, gravity));
  KDL::JntArray g(impl_->n());
  if (dyn.JntToGravity(impl_->to_jnt(q), g) < 0) throw std::runtime_error("KDL JntToGravity failed");
  return g.data;
}

Eigen::Matrix4d KdlOracle::tool_pose(const Eigen::VectorXd& q) {
  KDL::ChainFkSolverPos_recursive fk(impl_->chain);
  KDL::Frame F;
  if (fk.JntToCart(impl_->to_jnt(q), F) < 0) throw std::runtime_error("KDL JntToCart failed");
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = to_eigen(F.M);
  T.topRightCorner<3, 1>() = Eigen::Vector3d(F.p.x(), F.p.y(), F.p.z());
  return T;
}

Eigen::MatrixXd KdlOracle::tool_jacobian(const Eigen::VectorXd& q) {
  KDL::ChainJntToJacSolver jac(impl_->chain);
  KDL::Jacobian J(impl_->n());
  if (jac.JntToJac(impl_->to_jnt(q), J) < 0) throw std::runtime_error("KDL JntToJac failed");
  Eigen::MatrixXd out(6, dof());
  out.topRows<3>() = J.data.bottomRows<3>();  // KDL rows are [v; omega]
  out.bottomRows<3>() = J.data.topRows<3>();
  return out;
}

}  // namespace gimbal::oracle
