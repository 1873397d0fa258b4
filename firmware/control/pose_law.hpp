// The SO(3) pose P-law of seed 3.1: eq 86 (error in the spatial frame) or eq 97 (error in the
// tool frame), both returning the commanded body rate of the tool.
#pragma once

#include "config.hpp"
#include "setpoint.hpp"

namespace gimbal::control {

template <typename S> struct PoseCommand {
  Vec3<S> rate = Vec3<S>::Zero();      ///< omega_c: commanded body rate of the tool, in {t} [rad/s]
  Vec3<S> rate_dot = Vec3<S>::Zero();  ///< its feed-forward derivative R_t^T w_d-dot [rad/s^2]
  Vec3<S> error = Vec3<S>::Zero();     ///< e_R (eq 78 or 91) as used, antipodal branch resolved
  S angle = S(0);                      ///< |e_R|: angle between desired and estimated orientation [rad]
};

template <typename S> class PoseController {
 public:
  void configure(PoseLaw law, S gain, S max_rate) {
    law_ = law;
    k_ = gain;
    max_rate_ = max_rate;
    reset();
  }
  void reset() { previous_.setZero(); }

  /// R_t: estimated tool orientation; ref: R_d, w_d (spatial) and its derivative.
  PoseCommand<S> compute(const Mat3<S>& R_t, const Reference<S>& ref) {
    PoseCommand<S> out;
    const bool tool = law_ == PoseLaw::tool;
    const Mat3<S> Re = tool ? mul_transpose<S>(R_t, ref.R)      // eq 89
                            : mul_by_transpose<S>(ref.R, R_t);  // eq 76
    Vec3<S> e = so3::log<S>(Re);  // eq 78 / 91
    const S n = e.norm();
    // Correction 5: the law holds for |e_R| < pi. At the cut locus log's axis may flip between
    // ticks; keep turning the way we were (the other branch has norm 2 pi - n).
    const S pi = S(3.14159265358979323846);
    if (n > pi - S(0.2) && e.dot(previous_) < S(0)) e *= (n - S(2) * pi) / n;
    previous_ = e;
    Vec3<S> ke = k_ * e;
    const S kn = ke.norm();
    if (kn > max_rate_) ke *= max_rate_ / kn;
    if (tool) {
      const Vec3<S> wd = mul_transpose<S>(ref.R, ref.rate);  // eq 90: body rate of R_d
      out.rate = mul<S>(Re, Vec3<S>(wd + ke));               // eq 97
    } else {
      out.rate = mul_transpose<S>(R_t, mul_transpose<S>(Re, Vec3<S>(ref.rate + ke)));  // eq 86, spatial -> body
    }
    out.rate_dot = mul_transpose<S>(R_t, ref.rate_dot);
    out.error = e;
    out.angle = n;
    return out;
  }

 private:
  PoseLaw law_ = PoseLaw::tool;
  S k_ = S(0), max_rate_ = S(0);
  Vec3<S> previous_ = Vec3<S>::Zero();
};

}  // namespace gimbal::control
