// URDF import: urdfdom parses, this file turns the chain into the seed's model
// (eq 9-13: link frames at the COM along principal axes, det P = +1; screws in {i}).
#include "host/urdf_model.hpp"

#include <console_bridge/console.h>
#include <tinyxml.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <locale>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <utility>

namespace gimbal::host {
namespace {

// Collects urdfdom's console_bridge messages so they can go into our error text
// instead of being printed half-way through a run.
class CaptureOutput : public console_bridge::OutputHandler {
 public:
  void log(const std::string& text, console_bridge::LogLevel level, const char*, int) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN) {
      if (!messages.empty()) messages += "; ";
      messages += text;
    }
  }
  std::string messages;
};

urdf::ModelInterfaceSharedPtr parse(const std::string& xml, const std::string& source) {
  static std::mutex m;  // console_bridge's handler is global
  std::lock_guard<std::mutex> lock(m);
  CaptureOutput capture;
  console_bridge::useOutputHandler(&capture);
  urdf::ModelInterfaceSharedPtr model = urdf::parseURDF(xml);
  console_bridge::restorePreviousOutputHandler();
  if (!model) {
    throw ModelError(source + ": not a valid URDF model" +
                     (capture.messages.empty() ? std::string() : ": " + capture.messages));
  }
  return model;
}

// An attribute value for a message: quoted, control characters and quotes escaped.
std::string quoted(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (u < 0x20 || u == 0x7f) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", static_cast<unsigned>(u));
      out += buf;
    } else {
      out += c;
    }
  }
  return out + "\"";
}

// A number as urdfdom reads one (classic locale, the whole text), and finite.
bool read_number(const std::string& text, double& out) {
  std::istringstream in(text);
  in.imbue(std::locale::classic());
  double x = 0;
  in >> x;
  if (in.fail() || !in.eof() || !std::isfinite(x)) return false;
  out = x;
  return true;
}

// What the URDF of one link's <inertial> says, read independently of urdfdom.
struct XmlInertial {
  double mass = 0;
  std::array<double, 6> inertia{};  // ixx ixy ixz iyy iyz izz
};

// How far from unit length a joint axis may be: CAD exporters print axes to four to six
// digits (0.7071 0 0.7071 is 1e-5 short), which is normalised; further off is a typo, refused.
constexpr double kAxisNormTolerance = 1e-3;

constexpr std::array<const char*, 6> kInertiaAttributes = {"ixx", "ixy", "ixz", "iyy", "iyz", "izz"};

// Reads <inertial> strictly; returns the reason it cannot be used, or "" when it can.
std::string read_inertial(const TiXmlElement& e, XmlInertial& out) {
  if (const TiXmlElement* origin = e.FirstChildElement("origin")) {
    for (const char* attribute : {"xyz", "rpy"}) {
      const char* value = origin->Attribute(attribute);
      if (!value) continue;  // urdfdom's default: zero
      std::istringstream words{std::string(value)};
      std::string word;
      int count = 0;
      bool numbers = true;
      double x = 0;
      while (words >> word) {
        ++count;
        numbers = numbers && read_number(word, x);
      }
      if (!numbers || count != 3)
        return std::string("origin ") + attribute + " " + quoted(value) + " is not three numbers";
    }
  }
  const TiXmlElement* mass = e.FirstChildElement("mass");
  if (!mass) return "no <mass> element";
  const char* mass_value = mass->Attribute("value");
  if (!mass_value) return "<mass> has no value attribute";
  if (!read_number(mass_value, out.mass)) return std::string("mass value ") + quoted(mass_value) + " is not a number";
  const TiXmlElement* inertia = e.FirstChildElement("inertia");
  if (!inertia) return "no <inertia> element";
  for (std::size_t k = 0; k < kInertiaAttributes.size(); ++k) {
    const char* value = inertia->Attribute(kInertiaAttributes[k]);
    if (!value) return std::string("<inertia> has no ") + kInertiaAttributes[k] + " attribute";
    if (!read_number(value, out.inertia[k]))
      return std::string("inertia ") + kInertiaAttributes[k] + " " + quoted(value) + " is not a number";
  }
  return "";
}

// urdfdom drops an <inertial> it cannot read and still returns the model (for a link merged
// by a fixed joint that silently loses its mass). Re-reads every link's <inertial> from the
// XML, refuses one that is not well-formed, and checks urdfdom read the same numbers.
void check_inertials(const std::string& xml, const urdf::ModelInterface& model, const std::string& source) {
  TiXmlDocument doc;
  doc.Parse(xml.c_str());
  const TiXmlElement* robot = doc.Error() ? nullptr : doc.FirstChildElement("robot");
  if (!robot) throw ModelError(source + ": not a valid URDF model: cannot re-read the XML");
  for (const TiXmlElement* l = robot->FirstChildElement("link"); l; l = l->NextSiblingElement("link")) {
    const TiXmlElement* e = l->FirstChildElement("inertial");
    if (!e) continue;
    const char* name_attribute = l->Attribute("name");
    const std::string name = name_attribute ? name_attribute : "";
    XmlInertial x;
    const std::string why = read_inertial(*e, x);
    if (!why.empty()) throw ModelError(source + ": link '" + name + "': <inertial>: " + why);
    const urdf::LinkConstSharedPtr link = model.getLink(name);
    const urdf::InertialSharedPtr in = link ? link->inertial : nullptr;
    const std::array<double, 6> read =
        in ? std::array<double, 6>{in->ixx, in->ixy, in->ixz, in->iyy, in->iyz, in->izz} : std::array<double, 6>{};
    if (!in || in->mass != x.mass || read != x.inertia)
      throw ModelError(source + ": link '" + name + "': <inertial>: not read by the URDF parser (urdfdom)");
  }
}

SE3<double> to_se3(const urdf::Pose& pose) {
  double x, y, z, w;
  pose.rotation.getQuaternion(x, y, z, w);
  SE3<double> g;
  g.R = Eigen::Quaterniond(w, x, y, z).normalized().toRotationMatrix();
  g.p = Vec3<double>(pose.position.x, pose.position.y, pose.position.z);
  return g;
}

bool finite(const SE3<double>& g) { return g.R.allFinite() && g.p.allFinite(); }

// Mass, COM and inertia about the COM, all in one body's reference frame.
struct Body {
  double mass = 0;
  Vec3<double> first_moment = Vec3<double>::Zero();  // sum m c
  Mat3<double> inertia_origin = Mat3<double>::Zero();  // about the reference origin
  std::vector<std::string> links;                      // URDF links merged into it
  bool has_inertial = false;

  void add(double m, const Vec3<double>& c, const Mat3<double>& Ic) {
    mass += m;
    first_moment += m * c;
    inertia_origin += Ic + m * (c.squaredNorm() * Mat3<double>::Identity() - c * c.transpose());
  }
  Vec3<double> com() const { return mass > 0 ? Vec3<double>(first_moment / mass) : Vec3<double>::Zero(); }
  Mat3<double> inertia_com() const {
    const Vec3<double> c = com();
    return inertia_origin - mass * (c.squaredNorm() * Mat3<double>::Identity() - c * c.transpose());
  }
};

class Builder {
 public:
  Builder(const urdf::ModelInterface& model, std::string source)
      : model_(model), source_(std::move(source)) {}

  UrdfChain build(const std::string& tool_name) {
    urdf::LinkConstSharedPtr root = model_.getRoot();
    if (!root) throw ModelError(source_ + ": the model has no root link");
    urdf::LinkConstSharedPtr tool = find_tool(root, tool_name);

    // Path root -> tool.
    std::vector<urdf::LinkConstSharedPtr> path;
    for (urdf::LinkConstSharedPtr l = tool; l; l = l->getParent()) path.push_back(l);
    std::reverse(path.begin(), path.end());
    std::set<std::string> on_path;
    for (const auto& l : path) on_path.insert(l->name);

    UrdfChain chain;
    chain.source = source_;
    chain.base_link = root->name;
    chain.tool_link = tool->name;

    std::vector<Body> bodies(1);
    std::vector<SE3<double>> joint_in_parent_ref;  // joint frame of joint k in the ref frame of body k-1
    std::vector<Vec3<double>> axes;
    SE3<double> ref_to_link = SE3<double>::Identity();  // current link in its body's ref frame
    merge_link(bodies.back(), *root, ref_to_link, on_path);
    for (std::size_t k = 1; k < path.size(); ++k) {
      const urdf::Link& link = *path[k];
      const urdf::Joint& joint = *link.parent_joint;
      const SE3<double> origin = to_se3(joint.parent_to_joint_origin_transform);
      if (!finite(origin)) fail_joint(joint, "origin is not finite");
      if (joint.type == urdf::Joint::FIXED) {
        ref_to_link = ref_to_link * origin;
      } else {
        check_moving_joint(joint);
        joint_in_parent_ref.push_back(ref_to_link * origin);
        // Normalised: exporters print axes to a few digits (check_moving_joint refused any
        // further from unit length than kAxisNormTolerance).
        axes.push_back(Vec3<double>(joint.axis.x, joint.axis.y, joint.axis.z).normalized());
        chain.joint_names.push_back(joint.name);
        chain.link_names.push_back(link.name);
        chain.viscous.push_back(joint.dynamics ? joint.dynamics->damping : 0.0);
        chain.coulomb.push_back(joint.dynamics ? joint.dynamics->friction : 0.0);
        const double inf = std::numeric_limits<double>::infinity();
        const bool limited = joint.type == urdf::Joint::REVOLUTE && joint.limits;
        chain.lower.push_back(limited ? joint.limits->lower : -inf);
        chain.upper.push_back(limited ? joint.limits->upper : inf);
        chain.velocity_limit.push_back(joint.limits && joint.limits->velocity > 0 ? joint.limits->velocity : inf);
        chain.effort_limit.push_back(joint.limits && joint.limits->effort > 0 ? joint.limits->effort : inf);
        bodies.emplace_back();
        ref_to_link = SE3<double>::Identity();
      }
      merge_link(bodies.back(), link, ref_to_link, on_path);
    }
    const std::size_t n = chain.joint_names.size();
    if (n == 0)
      throw ModelError(source_ + ": no revolute or continuous joint between base link '" + root->name +
                       "' and tool link '" + tool->name + "'");

    // Base: general spatial inertia about the root frame origin.
    const Body& b0 = bodies[0];
    chain.base_inertia = b0.mass > 0 ? spatial_inertia<double>(b0.mass, b0.com(), b0.inertia_com())
                                     : Mat6<double>::Zero();
    if (b0.mass > 0) check_inertia(b0, 0, chain);

    // Links: COM principal frames.
    SE3<double> prev_ref_to_com = SE3<double>::Identity();  // {0} is the root frame itself
    for (std::size_t k = 1; k <= n; ++k) {
      const Body& b = bodies[k];
      const Vec3<double> lambda = check_inertia(b, k, chain);
      Eigen::SelfAdjointEigenSolver<Mat3<double>> es(b.inertia_com());
      Mat3<double> P = es.eigenvectors();
      if (P.determinant() < 0) P.col(2) = -P.col(2);  // correction 7: det P = +1
      SE3<double> ref_to_com{P, b.com()};
      chain.com_frame.push_back(ref_to_com);
      chain.inertia.push_back(lambda);
      chain.mass.push_back(b.mass);
      chain.home.push_back(prev_ref_to_com.inverse() * joint_in_parent_ref[k - 1] * ref_to_com);
      Vec6<double> axis;
      axis << axes[k - 1], Vec3<double>::Zero();  // through the joint frame origin
      chain.screw.push_back(se3::Ad_inverse_apply<double>(ref_to_com, axis));
      prev_ref_to_com = ref_to_com;
    }
    chain.tool = prev_ref_to_com.inverse() * ref_to_link;
    return chain;
  }

 private:
  [[noreturn]] void fail_joint(const urdf::Joint& j, const std::string& why) const {
    throw ModelError(source_ + ": joint '" + j.name + "': " + why);
  }
  [[noreturn]] void fail_link(const std::string& link, const std::string& why) const {
    throw ModelError(source_ + ": link '" + link + "': " + why);
  }

  urdf::LinkConstSharedPtr find_tool(const urdf::LinkConstSharedPtr& root, const std::string& name) const {
    if (!name.empty()) {
      urdf::LinkConstSharedPtr l = model_.getLink(name);
      if (!l) throw ModelError(source_ + ": tool link '" + name + "' is not in the model");
      return l;
    }
    // The leaf with the most moving joints above it; it must be unique.
    std::vector<std::pair<int, urdf::LinkConstSharedPtr>> leaves;
    collect_leaves(root, 0, leaves);
    int best = -1;
    for (const auto& [d, l] : leaves) best = std::max(best, d);
    std::vector<urdf::LinkConstSharedPtr> top;
    for (const auto& [d, l] : leaves)
      if (d == best) top.push_back(l);
    if (top.size() > 1) {
      std::string names;
      for (const auto& l : top) names += (names.empty() ? "'" : ", '") + l->name + "'";
      throw ModelError(source_ + ": the tree has several tool candidates (" + names +
                       "), each after " + std::to_string(best) + " moving joints; name the tool link");
    }
    return top.front();
  }

  // Iterative (explicit stack, depth-first, children in order): a chain of many thousands of
  // fixed links must not overflow the call stack.
  static void collect_leaves(const urdf::LinkConstSharedPtr& root, int depth,
                             std::vector<std::pair<int, urdf::LinkConstSharedPtr>>& out) {
    std::vector<std::pair<int, urdf::LinkConstSharedPtr>> stack{{depth, root}};
    while (!stack.empty()) {
      const auto [d, l] = std::move(stack.back());
      stack.pop_back();
      if (l->child_links.empty()) out.emplace_back(d, l);
      for (auto c = l->child_links.rbegin(); c != l->child_links.rend(); ++c)
        stack.emplace_back(d + ((*c)->parent_joint->type == urdf::Joint::FIXED ? 0 : 1), *c);
    }
  }

  void check_moving_joint(const urdf::Joint& j) const {
    switch (j.type) {
      case urdf::Joint::REVOLUTE:
      case urdf::Joint::CONTINUOUS: break;
      case urdf::Joint::PRISMATIC: fail_joint(j, "type prismatic is not supported (revolute, continuous or fixed only)");
      case urdf::Joint::FLOATING: fail_joint(j, "type floating is not supported (revolute, continuous or fixed only)");
      case urdf::Joint::PLANAR: fail_joint(j, "type planar is not supported (revolute, continuous or fixed only)");
      default: fail_joint(j, "unknown joint type (revolute, continuous or fixed only)");
    }
    const Vec3<double> a(j.axis.x, j.axis.y, j.axis.z);
    if (!a.allFinite()) fail_joint(j, "axis is not finite");
    if (!(std::abs(a.norm() - 1.0) <= kAxisNormTolerance)) {
      std::ostringstream os;
      os.precision(17);
      os << "axis (" << a.x() << " " << a.y() << " " << a.z() << ") is not a unit vector (norm " << a.norm()
         << "; within " << kAxisNormTolerance << " of 1 it is normalised)";
      fail_joint(j, os.str());
    }
    if (j.type == urdf::Joint::REVOLUTE && j.limits && !(j.limits->lower <= j.limits->upper))
      fail_joint(j, "limit lower > upper");
    // A mimic joint is not a degree of freedom of its own: modelled as one, the dynamics, the
    // joint count and every q vector would be wrong without a word.
    if (j.mimic) fail_joint(j, "<mimic joint=\"" + j.mimic->joint_name + "\"> is not supported (each moving joint is a motor)");
    if (j.dynamics && (!(j.dynamics->damping >= 0) || !(j.dynamics->friction >= 0)))
      fail_joint(j, "dynamics damping and friction must be >= 0");
  }

  // Adds link (at ref_to_link in the body's reference frame) and every link hanging off it
  // by fixed joints outside the base-to-tool path. Iterative, like collect_leaves.
  void merge_link(Body& body, const urdf::Link& top, const SE3<double>& top_in_ref,
                  const std::set<std::string>& on_path) const {
    std::vector<std::pair<const urdf::Link*, SE3<double>>> stack{{&top, top_in_ref}};
    while (!stack.empty()) {
      const urdf::Link& link = *stack.back().first;
      const SE3<double> ref_to_link = stack.back().second;
      stack.pop_back();
      merge_inertial(body, link, ref_to_link);
      for (auto it = link.child_links.rbegin(); it != link.child_links.rend(); ++it) {
        const urdf::Link& c = **it;
        if (on_path.count(c.name)) continue;
        const urdf::Joint& j = *c.parent_joint;
        if (j.type != urdf::Joint::FIXED)
          throw ModelError(source_ + ": not a chain: link '" + link.name + "' branches into link '" + c.name +
                           "' through the moving joint '" + j.name + "' off the base-to-tool path");
        stack.emplace_back(&c, ref_to_link * to_se3(j.parent_to_joint_origin_transform));
      }
    }
  }

  // Adds one link's own inertial (at ref_to_link in the body's reference frame).
  void merge_inertial(Body& body, const urdf::Link& link, const SE3<double>& ref_to_link) const {
    body.links.push_back(link.name);
    if (!link.inertial) return;
    const urdf::Inertial& in = *link.inertial;
    const SE3<double> frame = ref_to_link * to_se3(in.origin);
    Mat3<double> I;
    I << in.ixx, in.ixy, in.ixz, in.ixy, in.iyy, in.iyz, in.ixz, in.iyz, in.izz;
    if (!std::isfinite(in.mass) || !I.allFinite() || !finite(frame)) fail_link(link.name, "inertial is not finite");
    if (in.mass < 0) fail_link(link.name, "negative mass");
    if (in.mass > 0 || !I.isZero()) {
      body.has_inertial = true;
      if (!(in.mass > 0)) fail_link(link.name, "zero mass");
      const Eigen::SelfAdjointEigenSolver<Mat3<double>> es(I);
      // A single link may be a point mass; the merged moving body must be definite.
      if (es.eigenvalues().minCoeff() < -1e-12 * std::max(1.0, es.eigenvalues().cwiseAbs().maxCoeff()))
        fail_link(link.name, "inertia tensor is not positive semi-definite (eigenvalues " +
                                 vec_string(es.eigenvalues()) + ")");
      body.add(in.mass, frame.p, frame.R * I * frame.R.transpose());
    }
  }

  static std::string vec_string(const Vec3<double>& v) {
    std::ostringstream os;
    os.precision(6);
    os << v.x() << ", " << v.y() << ", " << v.z();
    return os.str();
  }

  // Validates a merged moving body and returns its principal moments (ascending).
  Vec3<double> check_inertia(const Body& b, std::size_t k, const UrdfChain& chain) const {
    const std::string who = k == 0 ? chain.base_link : chain.link_names[k - 1];
    const std::string moved = k == 0 ? "" : " (moved by joint '" + chain.joint_names[k - 1] + "')";
    if (!b.has_inertial) fail_link(who, "has no <inertial>" + moved + "; a moving link needs mass and inertia");
    if (!(b.mass > 0)) fail_link(who, "zero mass" + moved);
    const Eigen::SelfAdjointEigenSolver<Mat3<double>> es(b.inertia_com());
    const Vec3<double> l = es.eigenvalues();
    if (!(l.minCoeff() > 0))
      fail_link(who, "inertia about the COM is not positive definite" + moved + " (principal moments " + vec_string(l) + ")");
    if (l(0) + l(1) < l(2) * (1 - 1e-9))
      fail_link(who, "principal moments violate the triangle inequality" + moved + " (" + vec_string(l) + ")");
    return l;
  }

  const urdf::ModelInterface& model_;
  std::string source_;
};

}  // namespace

namespace {
// Each urdfdom link owns its children: freeing the model from the root would destroy a long
// chain with one nested destructor call per link (a stack overflow at some 10^5 links).
// Cutting those edges first leaves every link owned by the model's map alone: freed flat.
class FlatRelease {
 public:
  explicit FlatRelease(urdf::ModelInterface& model) : model_(model) {}
  ~FlatRelease() {
    for (auto& named : model_.links_)
      if (named.second) named.second->child_links.clear();
  }
  FlatRelease(const FlatRelease&) = delete;
  FlatRelease& operator=(const FlatRelease&) = delete;

 private:
  urdf::ModelInterface& model_;
};
}  // namespace

UrdfChain load_urdf_string(const std::string& xml, const std::string& tool_link, const std::string& source) {
  urdf::ModelInterfaceSharedPtr model = parse(xml, source);
  const FlatRelease release(*model);  // declared after model: runs before model is freed
  check_inertials(xml, *model, source);
  return Builder(*model, source).build(tool_link);
}

UrdfChain load_urdf_file(const std::string& path, const std::string& tool_link) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw ModelError(path + ": is a directory, not a model file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ModelError(path + ": cannot open the model file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ModelError(path + ": cannot read the model file");
  return load_urdf_string(text.str(), tool_link, path);
}

}  // namespace gimbal::host
