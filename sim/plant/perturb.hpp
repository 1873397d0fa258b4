// Model mismatch: the plant the simulator integrates differs from the nominal model the
// controller was given.
#pragma once

#include "core/model.hpp"
#include "random.hpp"

namespace gimbal::sim {

template <typename S> struct MismatchConfig {
  /// Each principal moment of each link scaled by (1 + u), u ~ U[-f, f] independently.
  /// Afterwards the triangle inequality of the three moments is restored by lowering the
  /// largest to the sum of the other two if needed (a physical rigid body satisfies it).
  S inertia_fraction = S(0.2);
  /// Each link mass scaled by (1 + u), u ~ U[-f, f] (the principal moments are not rescaled with it).
  S mass_fraction = S(0);
  /// Each link's centre of mass moved by d, each component of d ~ U[-c, c] [m] in the link's
  /// principal frame {i}. The geometry (joint axes, the tool frame) is unchanged: {i} moves to
  /// the new COM, so home_i, the screw of joint i, home_{i+1} (or the tool) are re-expressed.
  S com_offset_m = S(0);
};

/// The perturbed copy of nominal (finalised). Draws 3 + 1 + 3 numbers per link from rng,
/// in link order, whatever the fractions are (so a zero fraction does not shift the others).
template <typename S, int N>
Model<S, N> perturb_model(const Model<S, N>& nominal, const MismatchConfig<S>& config, Rng& rng) {
  Model<S, N> m = nominal;
  for (int i = 0; i < N; ++i) {
    const auto k = std::size_t(i);
    Vec3<S> I = m.inertia.col(i);
    for (int a = 0; a < 3; ++a)
      I(a) *= S(1.0 + double(config.inertia_fraction) * rng.uniform(-1.0, 1.0));
    int big = 0;
    I.maxCoeff(&big);
    const S others = I.sum() - I(big);
    if (I(big) > others) I(big) = others;
    m.inertia.col(i) = I;
    m.mass(i) *= S(1.0 + double(config.mass_fraction) * rng.uniform(-1.0, 1.0));
    Vec3<S> d;
    for (int a = 0; a < 3; ++a) d(a) = S(double(config.com_offset_m) * rng.uniform(-1.0, 1.0));
    if (config.com_offset_m > S(0)) {
      // New frame {i'} = {i} translated by d: g_{i-1,i'} = g_{i-1,i} T, A' = Ad_T^{-1} A,
      // g_{i',i+1} = T^{-1} g_{i,i+1}.
      SE3<S> T;
      T.p = d;
      m.home[k] = m.home[k] * T;
      m.screw.col(i) = se3::Ad_inverse_apply<S>(T, Vec6<S>(m.screw.col(i)));
      if (i + 1 < N)
        m.home[k + 1] = T.inverse() * m.home[k + 1];
      else
        m.tool = T.inverse() * m.tool;
    }
  }
  m.finalize();
  return m;
}

}  // namespace gimbal::sim
