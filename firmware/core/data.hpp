// Per-call buffers of the kinematics and dynamics algorithms (Pinocchio's Data).
#pragma once

#include "model.hpp"

#include <Eigen/Cholesky>

namespace gimbal {

/// Buffers written by the algorithms; allocate one per thread of control, once.
/// Every member has fixed size: using it never touches the heap.
template <typename S, int N> struct Data {
  /// g_{J_{i-1},J_i}(q): eq 18 between the joint-aligned frames of Model::finalize (index i-1).
  std::array<SE3<S>, std::size_t(N)> joint{};
  /// g_{0,J_i}(q): joint frames seen from the base (forward_kinematics).
  std::array<SE3<S>, std::size_t(N)> link{};
  /// g_{0,t}(q): tool frame seen from the base (forward_kinematics).
  SE3<S> tool{};
  /// Body Jacobian J^b of the tool (eq 8), 6 x N, rows [omega; v].
  Mat6N<S, N> body_jacobian = Mat6N<S, N>::Zero();
  /// Time derivative of the body Jacobian, 6 x N.
  Mat6N<S, N> body_jacobian_dot = Mat6N<S, N>::Zero();

  /// Link body twists V_{b_i}, accelerations V-dot_{b_i} (gravity folded in) and
  /// wrenches F_{i-1,i} that link i-1 applies to link i (eq 20, 28, 37), all expressed in
  /// the joint frame {J_i}. With T_i = model.joint_frame = g_{i,J_i}, Ad_{T_i} maps the twists
  /// and accelerations to {i} and Ad_{T_i}^{-T} the wrenches (tests/core check both).
  std::array<Vec6<S>, std::size_t(N)> twist{};
  std::array<Vec6<S>, std::size_t(N)> accel{};
  std::array<Vec6<S>, std::size_t(N)> wrench{};

  /// Joint torques from rnea [N m] and the wrench the vehicle applies to the base,
  /// [moment; force] in {0} about its origin (eq 41) [N m, N].
  VecN<S, N> tau = VecN<S, N>::Zero();
  Vec6<S> base_wrench = Vec6<S>::Zero();

  /// Joint-space inertia M(q) (eq 73a), bias c + g, gravity g (eq 73b-c).
  MatN<S, N> M = MatN<S, N>::Zero();
  VecN<S, N> bias = VecN<S, N>::Zero();
  VecN<S, N> gravity = VecN<S, N>::Zero();
  /// Joint accelerations from forward_dynamics (eq 75) [rad/s^2].
  VecN<S, N> qdd = VecN<S, N>::Zero();
  Eigen::LLT<MatN<S, N>> llt{};
};

}  // namespace gimbal
