// Explicit instantiation of every core algorithm for GIMBAL_SCALAR and N = 1, 2, 3, 7.
// Included by instantiate_float.cpp and instantiate_double.cpp.
#include "core/dynamics.hpp"

namespace gimbal {

#define GIMBAL_INSTANTIATE_N(S, N)                                                                 \
  template struct Model<S, N>;                                                                     \
  template struct Data<S, N>;                                                                      \
  template void joint_transforms<S, N>(const Model<S, N>&, Data<S, N>&, const VecN<S, N>&);        \
  template const SE3<S>& forward_kinematics<S, N>(const Model<S, N>&, Data<S, N>&,                 \
                                                  const VecN<S, N>&);                              \
  template const Mat6N<S, N>& body_jacobian<S, N>(const Model<S, N>&, Data<S, N>&);                \
  template const Mat6N<S, N>& body_jacobian_derivative<S, N>(Data<S, N>&, const VecN<S, N>&);      \
  template Mat3N<S, N> angular_jacobian<S, N>(const Data<S, N>&);                                  \
  template Mat3N<S, N> angular_jacobian_derivative<S, N>(const Data<S, N>&);                       \
  template Vec6<S> tool_twist<S, N>(const Data<S, N>&, const Vec6<S>&, const VecN<S, N>&);         \
  template Vec3<S> base_rate_in_tool<S, N>(const Data<S, N>&, const Vec3<S>&);                     \
  template Vec3<S> base_rate_in_tool_derivative<S, N>(const Data<S, N>&, const VecN<S, N>&,        \
                                                      const Vec3<S>&, const Vec3<S>&);             \
  template VecN<S, N> friction_torque<S, N>(const Model<S, N>&, const VecN<S, N>&);                \
  template const VecN<S, N>& rnea<S, N>(const Model<S, N>&, Data<S, N>&, const BaseMotion<S>&,     \
                                        const VecN<S, N>&, const VecN<S, N>&, const VecN<S, N>&,   \
                                        const Vec6<S>&);                                           \
  template const VecN<S, N>& gravity_torque<S, N>(const Model<S, N>&, Data<S, N>&, const Mat3<S>&, \
                                                  const VecN<S, N>&);                              \
  template const VecN<S, N>& bias_torque<S, N>(const Model<S, N>&, Data<S, N>&,                    \
                                               const BaseMotion<S>&, const VecN<S, N>&,            \
                                               const VecN<S, N>&);                                 \
  template const MatN<S, N>& mass_matrix<S, N>(const Model<S, N>&, Data<S, N>&, const VecN<S, N>&); \
  template const VecN<S, N>& forward_dynamics<S, N>(const Model<S, N>&, Data<S, N>&,               \
                                                    const BaseMotion<S>&, const VecN<S, N>&,       \
                                                    const VecN<S, N>&, const VecN<S, N>&,          \
                                                    const Vec6<S>&);

// N = 1, 2, 3 and 7: the single joint, the 2- and 3-axis gimbals and the largest chain. No
// algorithm of firmware/core branches on N, so 4 to 6 add compile time to CI and no code path
// (as in firmware/control/instantiate.cpp).
GIMBAL_INSTANTIATE_N(GIMBAL_SCALAR, 1)
GIMBAL_INSTANTIATE_N(GIMBAL_SCALAR, 2)
GIMBAL_INSTANTIATE_N(GIMBAL_SCALAR, 3)
GIMBAL_INSTANTIATE_N(GIMBAL_SCALAR, 7)
#undef GIMBAL_INSTANTIATE_N

// Lie-group functions.
template struct SE3<GIMBAL_SCALAR>;
template struct BaseMotion<GIMBAL_SCALAR>;
template struct CompositeInertia<GIMBAL_SCALAR>;
namespace so3 {
template Mat3<GIMBAL_SCALAR> hat<GIMBAL_SCALAR>(const Vec3<GIMBAL_SCALAR>&);
template Vec3<GIMBAL_SCALAR> vee<GIMBAL_SCALAR>(const Mat3<GIMBAL_SCALAR>&);
template Mat3<GIMBAL_SCALAR> exp<GIMBAL_SCALAR>(const Vec3<GIMBAL_SCALAR>&);
template Vec3<GIMBAL_SCALAR> log<GIMBAL_SCALAR>(const Mat3<GIMBAL_SCALAR>&);
template Mat3<GIMBAL_SCALAR> left_jacobian<GIMBAL_SCALAR>(const Vec3<GIMBAL_SCALAR>&);
template Mat3<GIMBAL_SCALAR> left_jacobian_inverse<GIMBAL_SCALAR>(const Vec3<GIMBAL_SCALAR>&);
template Mat3<GIMBAL_SCALAR> right_jacobian<GIMBAL_SCALAR>(const Vec3<GIMBAL_SCALAR>&);
template Mat3<GIMBAL_SCALAR> right_jacobian_inverse<GIMBAL_SCALAR>(const Vec3<GIMBAL_SCALAR>&);
template Mat3<GIMBAL_SCALAR> from_quaternion_wxyz<GIMBAL_SCALAR>(const Vec4<GIMBAL_SCALAR>&);
template Vec4<GIMBAL_SCALAR> to_quaternion_wxyz<GIMBAL_SCALAR>(const Mat3<GIMBAL_SCALAR>&);
}  // namespace so3
namespace se3 {
template Mat4<GIMBAL_SCALAR> hat<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&);
template Vec6<GIMBAL_SCALAR> vee<GIMBAL_SCALAR>(const Mat4<GIMBAL_SCALAR>&);
template SE3<GIMBAL_SCALAR> exp<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&);
template Vec6<GIMBAL_SCALAR> log<GIMBAL_SCALAR>(const SE3<GIMBAL_SCALAR>&);
template SE3<GIMBAL_SCALAR> exp_unit_screw<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&, GIMBAL_SCALAR);
template Mat6<GIMBAL_SCALAR> Ad<GIMBAL_SCALAR>(const SE3<GIMBAL_SCALAR>&);
template Mat6<GIMBAL_SCALAR> Ad_inverse<GIMBAL_SCALAR>(const SE3<GIMBAL_SCALAR>&);
template Mat6<GIMBAL_SCALAR> ad<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&);
template Mat6<GIMBAL_SCALAR> left_jacobian<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&);
template Mat6<GIMBAL_SCALAR> left_jacobian_inverse<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&);
template Mat6<GIMBAL_SCALAR> right_jacobian<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&);
template Mat6<GIMBAL_SCALAR> right_jacobian_inverse<GIMBAL_SCALAR>(const Vec6<GIMBAL_SCALAR>&);
}  // namespace se3

}  // namespace gimbal
