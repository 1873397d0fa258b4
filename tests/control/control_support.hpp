// Shared helpers of the control suites: the 3-axis gimbal model, a default configuration,
// synthetic sensor inputs.
#pragma once

#include "control/controller.hpp"
#include "../core/random_model.hpp"
#ifdef GIMBAL_GENERATED_MODEL
#include "model_gimbal_yrp.hpp"  // cross builds: `gimbal model header` of the same URDF
#else
#include "host/urdf_model.hpp"
#endif

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

namespace gimbal::test {

/// sim/models/gimbal_yrp.urdf: loaded by the host's URDF reader, or (cross builds, which have
/// no urdfdom for the target) the constants the host tool generated from it.
inline const Model<double, 3>& gimbal_model() {
#ifdef GIMBAL_GENERATED_MODEL
  static const Model<double, 3> m = generated::gimbal_yrp<double>();
#else
  static const Model<double, 3> m =
      host::load_urdf_file(std::string(GIMBAL_SOURCE_DIR) + "/sim/models/gimbal_yrp.urdf").model<3>();
#endif
  return m;
}

/// Tolerance per scalar: float results are checked at about 1e4 ulp, double at 1e7 ulp
/// (closed-loop and finite-difference checks accumulate round-off and truncation).
template <typename S> constexpr double loose() { return std::is_same_v<S, float> ? 2e-3 : 1e-8; }

constexpr std::int64_t kMs = 1'000'000;

/// A resting tool: accelerometer +g up in the tool frame of orientation R (tool in world).
template <typename S> hal::ImuSample<S> resting_imu(const Mat3<double>& R, std::int64_t t_ns,
                                                   const Vec3<double>& bias = Vec3<double>::Zero()) {
  hal::ImuSample<S> s;
  s.gyro = bias.cast<S>();
  s.accel = (R.transpose() * Vec3<double>(0, 0, 9.81)).cast<S>();
  s.timestamp_ns = t_ns;
  s.valid = true;
  return s;
}

template <typename S, int N> hal::JointStates<S, N> resting_joints(const VecN<double, N>& q, std::int64_t t_ns) {
  hal::JointStates<S, N> j{};
  for (int i = 0; i < N; ++i) {
    j[std::size_t(i)].position = S(q(i));
    j[std::size_t(i)].velocity = S(0);
    j[std::size_t(i)].temperature = S(40);
    j[std::size_t(i)].timestamp_ns = t_ns;
    j[std::size_t(i)].valid = true;
  }
  return j;
}

}  // namespace gimbal::test
