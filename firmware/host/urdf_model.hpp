// URDF import (host only): a URDF chain -> the seed's model (section 2.1, eq 9-13).
#pragma once

#include "core/model.hpp"

#include <stdexcept>
#include <string>
#include <vector>

namespace gimbal::host {

/// A model file that cannot become a chain; what() names the file, the link or joint, and why.
class ModelError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Dimension-free description of a chain read from URDF, in the seed's frames.
/// model<N>() gives the fixed-size Model; it throws ModelError when N differs from joints().
struct UrdfChain {
  std::string source;                    ///< file name (or "<string>") for messages
  std::string base_link, tool_link;      ///< URDF names of {0} and {t}
  std::vector<std::string> joint_names;  ///< the N moving joints, base to tool
  std::vector<std::string> link_names;   ///< the N moving links (child of each joint)

  Mat6<double> base_inertia = Mat6<double>::Zero();
  std::vector<SE3<double>> home;          ///< g_{i-1,i}(0)
  std::vector<Vec6<double>> screw;        ///< A_{b_i} in {i}
  std::vector<Vec3<double>> inertia;      ///< principal moments
  std::vector<double> mass;
  /// g_{urdf_i, i}: the COM principal frame {i} in the URDF frame of link i (R = P, det +1).
  std::vector<SE3<double>> com_frame;
  SE3<double> tool;                       ///< g_{N,t}
  std::vector<double> viscous, coulomb, lower, upper, velocity_limit, effort_limit;

  int joints() const { return static_cast<int>(joint_names.size()); }

  template <int N> Model<double, N> model() const;
};

/// Reads a URDF file. The root link is the base; the tool is tool_link or, when that is
/// empty, the leaf with the most moving joints above it (it must be unique). Links hanging
/// off the base-to-tool path by fixed joints are merged into their parent; a branch with a
/// moving joint off that path (including links past a tool named mid-chain) is an error.
/// Every link's <inertial> is re-read from the XML (urdfdom drops one it cannot read, which
/// on a fixed payload would silently lose its mass): a missing or non-numeric mass, inertia
/// or origin value is refused ("link 'cam': <inertial>: mass value \"0,5\" is not a number").
/// The tree walks are iterative: a chain of any length loads without deep recursion.
/// \throws ModelError naming the file, link or joint and the reason.
UrdfChain load_urdf_file(const std::string& path, const std::string& tool_link = "");
/// The same for URDF text in memory.
UrdfChain load_urdf_string(const std::string& xml, const std::string& tool_link = "",
                           const std::string& source = "<string>");

template <int N> Model<double, N> UrdfChain::model() const {
  if (joints() != N)
    throw ModelError(source + ": the chain " + base_link + " -> " + tool_link + " has " +
                     std::to_string(joints()) + " moving joints, the model is built for " +
                     std::to_string(N));
  Model<double, N> m;
  m.base_inertia = base_inertia;
  for (int i = 0; i < N; ++i) {
    const auto k = static_cast<std::size_t>(i);
    m.home[k] = home[k];
    m.screw.col(i) = screw[k];
    m.inertia.col(i) = inertia[k];
    m.mass(i) = mass[k];
    m.viscous(i) = viscous[k];
    m.coulomb(i) = coulomb[k];
    m.lower(i) = lower[k];
    m.upper(i) = upper[k];
    m.velocity_limit(i) = velocity_limit[k];
    m.effort_limit(i) = effort_limit[k];
  }
  m.tool = tool;
  m.finalize();
  return m;
}

}  // namespace gimbal::host
