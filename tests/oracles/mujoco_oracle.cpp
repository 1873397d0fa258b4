// MuJoCo oracle: see mujoco_oracle.hpp.
//
// MuJoCo 2.2.2 facts this file relies on (each is checked by test_oracles_agree.cpp):
//  - mj_loadXML reads URDF directly; the link named "world" becomes the world body and a
//    URDF "floating" joint becomes a free joint.
//  - free joint: qpos = (world position of the body origin, quaternion wxyz),
//    qvel = (world-frame linear velocity of the body origin, body-frame angular velocity),
//    qacc = their time derivatives, generalised force = (world-frame force, body-frame torque
//    about the body origin).
//  - mj_inverse does not use xfrc_applied (its output is what qfrc_applied + J^T xfrc_applied
//    + actuation must supply), so the tip wrench is added here as -J^T F with mj_jac at the
//    tool-link origin.
//  - mj_inverse includes armature (0 here, checked) and the passive forces (joint damping,
//    +b qd in qfrc_inverse); it does not depend on the integrator setting.
//  - mj_forward overwrites qacc (mj_inverse reads it): qacc is set right before mj_inverse.
//  - mj_saveLastXML writes numbers with 6 significant digits (why no MJCF round trip).
//
// Why a floating joint in the URDF rather than six virtual joints or an MJCF round trip:
// the free joint is MuJoCo's own floating-base code path (quaternion, body-frame angular
// velocity) with no Euler-angle singularity, and adding it in the URDF keeps every number at
// full precision, while mj_saveLastXML writes MJCF with 6 significant digits.
#include "mujoco_oracle.hpp"

#include <mujoco/mujoco.h>
#include <tinyxml.h>

#include <Eigen/Eigenvalues>

#include <array>
#include <clocale>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <locale>
#include <map>
#include <sstream>
#include <stdexcept>

namespace gimbal::oracle {
namespace {

using RowMatrix = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

std::string fmt17(double x) {
  std::ostringstream os;
  os.imbue(std::locale::classic());
  os.precision(17);
  os << x;
  return os.str();
}

std::string fmt_vec(const Eigen::Vector3d& v) { return fmt17(v.x()) + " " + fmt17(v.y()) + " " + fmt17(v.z()); }

Eigen::Vector3d parse_vec3(const char* text, const Eigen::Vector3d& fallback) {
  if (text == nullptr) return fallback;
  std::istringstream is(text);
  is.imbue(std::locale::classic());
  Eigen::Vector3d v;
  if (!(is >> v.x() >> v.y() >> v.z())) throw std::runtime_error(std::string("bad vector '") + text + "'");
  return v;
}

double parse_double(const TiXmlElement* e, const char* name, double fallback) {
  const char* t = e ? e->Attribute(name) : nullptr;
  if (t == nullptr) return fallback;
  std::istringstream is(t);
  is.imbue(std::locale::classic());
  double x = 0;
  if (!(is >> x)) throw std::runtime_error(std::string("bad number '") + t + "'");
  return x;
}

// URDF rpy: R = Rz(yaw) Ry(pitch) Rx(roll).
Eigen::Matrix3d rpy_to_matrix(const Eigen::Vector3d& rpy) {
  return (Eigen::AngleAxisd(rpy.z(), Eigen::Vector3d::UnitZ()) * Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d matrix_to_rpy(const Eigen::Matrix3d& R) {
  const double pitch = std::atan2(-R(2, 0), std::hypot(R(0, 0), R(1, 0)));
  return Eigen::Vector3d(std::atan2(R(2, 1), R(2, 2)), pitch, std::atan2(R(1, 0), R(0, 0)));
}

struct LinkInertial {
  double mass = 0;
  Eigen::Vector3d com = Eigen::Vector3d::Zero();
  Eigen::Matrix3d inertia = Eigen::Matrix3d::Zero();  // about the COM, in the link frame
};

// Diagonalises an inertial in place: origin rpy -> principal frame, inertia -> principal
// moments. Among the 24 proper relabellings of the principal axes, the one with the smallest
// |sin pitch| is written, so that rpy is well conditioned. Returns the link-frame data of the
// original element for the import self-check.
LinkInertial read_and_diagonalise(TiXmlElement* inertial, bool diagonalise) {
  TiXmlElement* origin = inertial->FirstChildElement("origin");
  TiXmlElement* mass = inertial->FirstChildElement("mass");
  TiXmlElement* inertia = inertial->FirstChildElement("inertia");
  if (mass == nullptr || inertia == nullptr) throw std::runtime_error("inertial without mass or inertia");
  const Eigen::Vector3d xyz = parse_vec3(origin ? origin->Attribute("xyz") : nullptr, Eigen::Vector3d::Zero());
  const Eigen::Vector3d rpy = parse_vec3(origin ? origin->Attribute("rpy") : nullptr, Eigen::Vector3d::Zero());
  Eigen::Matrix3d I;
  I(0, 0) = parse_double(inertia, "ixx", 0);
  I(1, 1) = parse_double(inertia, "iyy", 0);
  I(2, 2) = parse_double(inertia, "izz", 0);
  I(0, 1) = I(1, 0) = parse_double(inertia, "ixy", 0);
  I(0, 2) = I(2, 0) = parse_double(inertia, "ixz", 0);
  I(1, 2) = I(2, 1) = parse_double(inertia, "iyz", 0);
  const Eigen::Matrix3d R0 = rpy_to_matrix(rpy);

  LinkInertial out;
  out.mass = parse_double(mass, "value", 0);
  out.com = xyz;
  out.inertia = R0 * I * R0.transpose();
  if (!diagonalise) return out;

  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(I);
  if (eig.info() != Eigen::Success) throw std::runtime_error("inertia eigen-decomposition failed");
  Eigen::Matrix3d V = eig.eigenvectors();
  if (V.determinant() < 0) V.col(0) = -V.col(0);
  const Eigen::Matrix3d Rp = R0 * V;  // principal axes in the link frame
  const Eigen::Vector3d lambda = eig.eigenvalues();

  double best = std::numeric_limits<double>::infinity();
  Eigen::Matrix3d best_R = Rp;
  Eigen::Vector3d best_l = lambda;
  const std::array<std::array<int, 3>, 6> perms{{{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}}};
  for (const auto& p : perms) {
    for (int signs = 0; signs < 8; ++signs) {
      Eigen::Matrix3d P = Eigen::Matrix3d::Zero();
      for (int j = 0; j < 3; ++j) P(p[static_cast<size_t>(j)], j) = (signs >> j) & 1 ? -1.0 : 1.0;
      if (P.determinant() < 0) continue;
      const Eigen::Matrix3d Rt = Rp * P;
      if (std::abs(Rt(2, 0)) < best - 1e-12) {
        best = std::abs(Rt(2, 0));
        best_R = Rt;
        for (int j = 0; j < 3; ++j) best_l(j) = lambda(p[static_cast<size_t>(j)]);
      }
    }
  }
  const Eigen::Vector3d new_rpy = matrix_to_rpy(best_R);
  if ((rpy_to_matrix(new_rpy) - best_R).norm() > 1e-14)
    throw std::runtime_error("principal frame does not survive the rpy round trip");

  if (origin == nullptr) {
    inertial->InsertBeforeChild(mass, TiXmlElement("origin"));
    origin = inertial->FirstChildElement("origin");
  }
  origin->SetAttribute("xyz", fmt_vec(xyz));
  origin->SetAttribute("rpy", fmt_vec(new_rpy));
  inertia->SetAttribute("ixx", fmt17(best_l(0)));
  inertia->SetAttribute("iyy", fmt17(best_l(1)));
  inertia->SetAttribute("izz", fmt17(best_l(2)));
  inertia->SetAttribute("ixy", "0");
  inertia->SetAttribute("ixz", "0");
  inertia->SetAttribute("iyz", "0");
  return out;
}

struct Preprocessed {
  std::string text;
  std::string base_link, tool_link;
  std::vector<std::string> joints;  // moving joints, chain order
  std::map<std::string, LinkInertial> inertials;
};

Preprocessed preprocess(const std::string& path, const std::string& tool_link, bool diagonalise) {
  TiXmlDocument doc;
  if (!doc.LoadFile(path.c_str())) throw std::runtime_error(path + ": cannot read URDF: " + doc.ErrorDesc());
  TiXmlElement* robot = doc.RootElement();
  if (robot == nullptr || std::string(robot->Value()) != "robot") throw std::runtime_error(path + ": no <robot>");

  Preprocessed out;
  // Drop any MuJoCo block of the file: the oracle's compiler settings must win.
  while (TiXmlElement* mj = robot->FirstChildElement("mujoco")) robot->RemoveChild(mj);

  std::map<std::string, std::string> parent_of;             // child link -> parent link
  std::map<std::string, std::vector<TiXmlElement*>> joints_of;  // parent link -> joints
  std::vector<std::string> links;
  for (TiXmlElement* j = robot->FirstChildElement("joint"); j; j = j->NextSiblingElement("joint")) {
    const TiXmlElement* p = j->FirstChildElement("parent");
    const TiXmlElement* c = j->FirstChildElement("child");
    if (!p || !c || !p->Attribute("link") || !c->Attribute("link"))
      throw std::runtime_error(path + ": joint without parent or child");
    parent_of[c->Attribute("link")] = p->Attribute("link");
    joints_of[p->Attribute("link")].push_back(j);
  }
  for (TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    const char* name = l->Attribute("name");
    if (name == nullptr) throw std::runtime_error(path + ": link without a name");
    if (std::string(name) == "world")
      throw std::runtime_error(path + ": has a link named 'world'; the oracle adds its own");
    links.emplace_back(name);
    // No geometry: nothing can collide or contribute inertia.
    while (TiXmlElement* v = l->FirstChildElement("visual")) l->RemoveChild(v);
    while (TiXmlElement* v = l->FirstChildElement("collision")) l->RemoveChild(v);
    if (TiXmlElement* inertial = l->FirstChildElement("inertial"))
      out.inertials[name] = read_and_diagonalise(inertial, diagonalise);
  }
  for (const auto& l : links)
    if (parent_of.count(l) == 0) {
      if (!out.base_link.empty()) throw std::runtime_error(path + ": more than one root link");
      out.base_link = l;
    }
  if (out.base_link.empty()) throw std::runtime_error(path + ": no root link");

  // Walk the chain root -> tool.
  std::string link = out.base_link;
  while (link != tool_link) {
    const auto it = joints_of.find(link);
    if (it == joints_of.end() || it->second.empty()) {
      if (!tool_link.empty()) throw std::runtime_error(path + ": tool link " + tool_link + " not on the chain");
      break;
    }
    if (it->second.size() != 1) throw std::runtime_error(path + ": link " + link + " branches");
    const TiXmlElement* j = it->second.front();
    const std::string type = j->Attribute("type") ? j->Attribute("type") : "";
    if (type == "revolute" || type == "continuous")
      out.joints.emplace_back(j->Attribute("name"));
    else if (type != "fixed")
      throw std::runtime_error(path + ": joint type '" + type + "' is not supported by the oracle");
    link = j->FirstChildElement("child")->Attribute("link");
  }
  out.tool_link = link;

  // world link + free joint to the root link.
  TiXmlElement world("link");
  world.SetAttribute("name", "world");
  robot->InsertEndChild(world);
  TiXmlElement free("joint");
  free.SetAttribute("name", "oracle_base_free");
  free.SetAttribute("type", "floating");
  TiXmlElement parent("parent"), child("child");
  parent.SetAttribute("link", "world");
  child.SetAttribute("link", out.base_link);
  free.InsertEndChild(parent);
  free.InsertEndChild(child);
  robot->InsertEndChild(free);

  TiXmlElement mujoco("mujoco");
  TiXmlElement compiler("compiler");
  compiler.SetAttribute("angle", "radian");
  compiler.SetAttribute("fusestatic", "false");
  compiler.SetAttribute("inertiafromgeom", "false");
  compiler.SetAttribute("balanceinertia", "false");
  compiler.SetAttribute("boundmass", "0");
  compiler.SetAttribute("boundinertia", "0");
  compiler.SetAttribute("discardvisual", "true");
  compiler.SetAttribute("settotalmass", "-1");
  mujoco.InsertEndChild(compiler);
  if (robot->FirstChild())
    robot->InsertBeforeChild(robot->FirstChild(), mujoco);
  else
    robot->InsertEndChild(mujoco);

  TiXmlPrinter printer;
  doc.Accept(&printer);
  out.text = printer.CStr();
  return out;
}

mjModel* load_text(const std::string& text, const std::string& what) {
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* name = "oracle_model.urdf";
  if (mj_makeEmptyFileVFS(vfs.get(), name, static_cast<int>(text.size())) != 0)
    throw std::runtime_error(what + ": MuJoCo VFS full");
  const int idx = mj_findFileVFS(vfs.get(), name);
  std::memcpy(vfs->filedata[idx], text.data(), text.size());
  char err[1024] = "";
  mjModel* m = mj_loadXML(name, vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (m == nullptr) throw std::runtime_error(what + ": MuJoCo: " + err);
  return m;
}

int body_id(const mjModel* m, const std::string& name) {
  const int id = mj_name2id(m, mjOBJ_BODY, name.c_str());
  if (id < 0) throw std::runtime_error("MuJoCo model has no body " + name);
  return id;
}

// Largest difference between MuJoCo's compiled inertial data and the URDF's: relative for
// the mass and the rotational inertia (Frobenius norm), absolute for the COM [m].
double inertia_error(const mjModel* m, const std::map<std::string, LinkInertial>& inertials) {
  double err = 0;
  for (const auto& [name, li] : inertials) {
    const int b = body_id(m, name);
    const auto k = static_cast<size_t>(b);
    const Eigen::Quaterniond iq(m->body_iquat[4 * k], m->body_iquat[4 * k + 1], m->body_iquat[4 * k + 2],
                                m->body_iquat[4 * k + 3]);
    const Eigen::Matrix3d Ri = iq.normalized().toRotationMatrix();
    const Eigen::Vector3d d(m->body_inertia[3 * k], m->body_inertia[3 * k + 1], m->body_inertia[3 * k + 2]);
    const Eigen::Matrix3d I = Ri * d.asDiagonal() * Ri.transpose();
    const Eigen::Vector3d c(m->body_ipos[3 * k], m->body_ipos[3 * k + 1], m->body_ipos[3 * k + 2]);
    err = std::max(err, std::abs(m->body_mass[k] - li.mass) / li.mass);
    err = std::max(err, (c - li.com).norm());
    err = std::max(err, (I - li.inertia).norm() / li.inertia.norm());
  }
  return err;
}

}  // namespace

MujocoOracle::MujocoOracle(const std::string& urdf_path, const std::string& tool_link, bool diagonalise_inertias) {
  Preprocessed pre = preprocess(urdf_path, tool_link, diagonalise_inertias);
  urdf_text_ = std::move(pre.text);
  base_link_ = pre.base_link;
  tool_link_ = pre.tool_link;
  joint_names_ = pre.joints;
  m_ = load_text(urdf_text_, urdf_path);
  // Joint limits, contacts and frictionloss (the URDF's Coulomb friction) are constraints:
  // none of them belongs to the rigid-body inverse dynamics.
  m_->opt.disableflags |= mjDSBL_CONSTRAINT;
  d_ = mj_makeData(m_);

  const int free_joint = mj_name2id(m_, mjOBJ_JOINT, "oracle_base_free");
  if (free_joint < 0 || m_->jnt_type[free_joint] != mjJNT_FREE) throw std::runtime_error(urdf_path + ": no free joint");
  free_qpos_ = m_->jnt_qposadr[free_joint];
  free_dof_ = m_->jnt_dofadr[free_joint];
  base_body_ = body_id(m_, base_link_);
  tool_body_ = body_id(m_, tool_link_);
  if (m_->jnt_bodyid[free_joint] != base_body_) throw std::runtime_error(urdf_path + ": free joint not on the base");
  for (const auto& j : joint_names_) {
    const int id = mj_name2id(m_, mjOBJ_JOINT, j.c_str());
    if (id < 0 || m_->jnt_type[id] != mjJNT_HINGE) throw std::runtime_error(urdf_path + ": MuJoCo lost joint " + j);
    qpos_adr_.push_back(m_->jnt_qposadr[id]);
    dof_adr_.push_back(m_->jnt_dofadr[id]);
  }
  if (m_->nv != 6 + dof()) throw std::runtime_error(urdf_path + ": unexpected number of MuJoCo dofs");
  for (int i = 0; i < m_->nv; ++i)
    if (m_->dof_armature[i] != 0) throw std::runtime_error(urdf_path + ": MuJoCo added armature");
  import_inertia_error_ = inertia_error(m_, pre.inertials);
}

MujocoOracle::~MujocoOracle() {
  if (d_) mj_deleteData(d_);
  if (m_) mj_deleteModel(m_);
}

double MujocoOracle::raw_import_inertia_error(const std::string& urdf_path) {
  const Preprocessed pre = preprocess(urdf_path, "", false);
  mjModel* m = load_text(pre.text, urdf_path);
  const double e = inertia_error(m, pre.inertials);
  mj_deleteModel(m);
  return e;
}

Eigen::VectorXd MujocoOracle::damping() const {
  Eigen::VectorXd b(dof());
  for (int i = 0; i < dof(); ++i) b(i) = m_->dof_damping[dof_adr_[static_cast<size_t>(i)]];
  return b;
}

double MujocoOracle::total_mass() const {
  double mt = 0;
  for (int b = 0; b < m_->nbody; ++b) mt += m_->body_mass[b];
  return mt;
}

void MujocoOracle::set_state(const State& s, bool with_qacc) {
  if (s.q.size() != dof() || s.qd.size() != dof() || (with_qacc && s.qdd.size() != dof()))
    throw std::invalid_argument("state has the wrong number of joints");
  const Eigen::Quaterniond quat = Eigen::Quaterniond(s.base_quaternion_wxyz(0), s.base_quaternion_wxyz(1),
                                                     s.base_quaternion_wxyz(2), s.base_quaternion_wxyz(3))
                                      .normalized();
  const Eigen::Matrix3d R = quat.toRotationMatrix();
  const Eigen::Vector3d w = s.base_twist.head<3>(), v = s.base_twist.tail<3>();
  const Eigen::Vector3d wd = s.base_twist_dot.head<3>(), vd = s.base_twist_dot.tail<3>();

  mjtNum* qpos = d_->qpos + free_qpos_;
  qpos[0] = s.base_position.x();
  qpos[1] = s.base_position.y();
  qpos[2] = s.base_position.z();
  qpos[3] = quat.w();
  qpos[4] = quat.x();
  qpos[5] = quat.y();
  qpos[6] = quat.z();
  Eigen::Map<Eigen::Vector3d>(d_->qvel + free_dof_) = R * v;  // world velocity of the origin
  Eigen::Map<Eigen::Vector3d>(d_->qvel + free_dof_ + 3) = w;  // body-frame angular velocity
  for (int i = 0; i < dof(); ++i) {
    const auto k = static_cast<size_t>(i);
    d_->qpos[qpos_adr_[k]] = s.q(i);
    d_->qvel[dof_adr_[k]] = s.qd(i);
  }
  if (with_qacc) {
    // d/dt (R v) = R (vdot + omega x v); d/dt of the body-frame angular velocity = wd.
    Eigen::Map<Eigen::Vector3d>(d_->qacc + free_dof_) = R * (vd + w.cross(v));
    Eigen::Map<Eigen::Vector3d>(d_->qacc + free_dof_ + 3) = wd;
    for (int i = 0; i < dof(); ++i) d_->qacc[dof_adr_[static_cast<size_t>(i)]] = s.qdd(i);
  }
  for (int k = 0; k < 3; ++k) m_->opt.gravity[k] = s.gravity(k);
  mju_zero(d_->qfrc_applied, m_->nv);
  mju_zero(d_->xfrc_applied, 6 * m_->nbody);
}

Eigen::VectorXd MujocoOracle::inverse_impl(const State& s, Vector6d* base_wrench, bool damping) {
  if (damping)
    m_->opt.disableflags &= ~static_cast<int>(mjDSBL_PASSIVE);
  else
    m_->opt.disableflags |= mjDSBL_PASSIVE;
  set_state(s, true);  // qacc set right before mj_inverse (mj_forward would overwrite it)
  mj_inverse(m_, d_);
  m_->opt.disableflags &= ~static_cast<int>(mjDSBL_PASSIVE);

  const auto nv = static_cast<Eigen::Index>(m_->nv);
  Eigen::VectorXd gen = Eigen::Map<const Eigen::VectorXd>(d_->qfrc_inverse, nv);
  if (!s.tip_wrench.isZero(0)) {
    // The environment's wrench on the tool link: its generalised force J^T F is supplied by
    // the environment, so the actuators and the vehicle supply that much less.
    RowMatrix jacp(3, nv), jacr(3, nv);
    const auto t = static_cast<size_t>(tool_body_);
    mj_jac(m_, d_, jacp.data(), jacr.data(), d_->xpos + 3 * t, tool_body_);
    const Eigen::Matrix3d Rt = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d_->xmat + 9 * t);
    const Eigen::Vector3d moment_world = Rt * s.tip_wrench.head<3>();
    const Eigen::Vector3d force_world = Rt * s.tip_wrench.tail<3>();
    gen -= jacp.transpose() * force_world + jacr.transpose() * moment_world;
  }
  Eigen::VectorXd tau(dof());
  for (int i = 0; i < dof(); ++i) tau(i) = gen(dof_adr_[static_cast<size_t>(i)]);
  if (base_wrench != nullptr) {
    const Eigen::Matrix3d R = s.base_rotation();
    base_wrench->head<3>() = gen.segment<3>(free_dof_ + 3);               // body torque about the origin
    base_wrench->tail<3>() = R.transpose() * gen.segment<3>(free_dof_);  // world force -> {0}
  }
  return tau;
}

Eigen::VectorXd MujocoOracle::inverse_dynamics(const State& s, Vector6d* base_wrench) {
  return inverse_impl(s, base_wrench, true);
}

Eigen::VectorXd MujocoOracle::inverse_dynamics_no_damping(const State& s, Vector6d* base_wrench) {
  return inverse_impl(s, base_wrench, false);
}

Eigen::MatrixXd MujocoOracle::mass_matrix(const Eigen::VectorXd& q) {
  State s = State::at_rest(dof());
  s.q = q;
  set_state(s, false);
  mj_fwdPosition(m_, d_);
  RowMatrix M(m_->nv, m_->nv);
  mj_fullM(m_, M.data(), d_->qM);
  Eigen::MatrixXd out(dof(), dof());
  for (int i = 0; i < dof(); ++i)
    for (int j = 0; j < dof(); ++j) out(i, j) = M(dof_adr_[static_cast<size_t>(i)], dof_adr_[static_cast<size_t>(j)]);
  return out;
}

Eigen::VectorXd MujocoOracle::bias(const State& s) {
  State b = s;
  b.qdd = Eigen::VectorXd::Zero(dof());
  b.tip_wrench.setZero();
  return inverse_impl(b, nullptr, false);
}

Eigen::VectorXd MujocoOracle::gravity_torque(const Eigen::VectorXd& q, const Eigen::Vector4d& base_quaternion_wxyz,
                                             const Eigen::Vector3d& gravity) {
  State s = State::at_rest(dof());
  s.q = q;
  s.base_quaternion_wxyz = base_quaternion_wxyz;
  s.gravity = gravity;
  return inverse_impl(s, nullptr, false);
}

Eigen::Matrix4d MujocoOracle::tool_pose(const Eigen::VectorXd& q) {
  State s = State::at_rest(dof());
  s.q = q;
  set_state(s, false);
  mj_kinematics(m_, d_);
  const auto t = static_cast<size_t>(tool_body_);
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.topLeftCorner<3, 3>() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d_->xmat + 9 * t);
  T.topRightCorner<3, 1>() = Eigen::Map<const Eigen::Vector3d>(d_->xpos + 3 * t);
  return T;
}

Vector6d MujocoOracle::momentum(const State& s) {
  set_state(s, false);
  mj_forward(m_, d_);
  Vector6d h = Vector6d::Zero();
  for (int b = 1; b < m_->nbody; ++b) {
    const auto k = static_cast<size_t>(b);
    mjtNum vel[6];
    mj_objectVelocity(m_, d_, mjOBJ_BODY, b, vel, 0);  // [angular; linear at the COM], world
    const Eigen::Vector3d w(vel[0], vel[1], vel[2]), vc(vel[3], vel[4], vel[5]);
    const Eigen::Vector3d x = Eigen::Map<const Eigen::Vector3d>(d_->xipos + 3 * k);
    const Eigen::Matrix3d Ri = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d_->ximat + 9 * k);
    const Eigen::Vector3d d = Eigen::Map<const Eigen::Vector3d>(m_->body_inertia + 3 * k);
    const Eigen::Vector3d p = m_->body_mass[k] * vc;
    h.head<3>() += x.cross(p) + Ri * d.asDiagonal() * Ri.transpose() * w;
    h.tail<3>() += p;
  }
  return h;
}

Eigen::Vector3d MujocoOracle::center_of_mass_world(const State& s) {
  set_state(s, false);
  mj_kinematics(m_, d_);
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (int b = 1; b < m_->nbody; ++b) {
    const auto k = static_cast<size_t>(b);
    c += m_->body_mass[k] * Eigen::Map<const Eigen::Vector3d>(d_->xipos + 3 * k);
  }
  return c / total_mass();
}

Vector6d MujocoOracle::gravity_wrench_world(const State& s) {
  set_state(s, false);
  mj_kinematics(m_, d_);
  Vector6d f = Vector6d::Zero();
  for (int b = 1; b < m_->nbody; ++b) {
    const auto k = static_cast<size_t>(b);
    const Eigen::Vector3d fg = m_->body_mass[k] * s.gravity;
    f.head<3>() += Eigen::Map<const Eigen::Vector3d>(d_->xipos + 3 * k).cross(fg);
    f.tail<3>() += fg;
  }
  return f;
}

}  // namespace gimbal::oracle
