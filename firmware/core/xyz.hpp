// Plain scalar 3-vectors and 3 x 3 matrices by columns for the per-tick recursions.
#pragma once

#include "lie.hpp"

namespace gimbal::detail {

// Plain scalar 3-vector for the per-tick recursion: Eigen's 3-vectors of doubles become
// 2-lane SSE2 packets plus a scalar lane, and the shuffles cost more than they save
// (docs/performance.md); three named scalars let the compiler keep everything in registers.
// Own namespace: its cross() and operators are found by argument-dependent lookup only.
namespace xyz3 {
template <typename S> struct Xyz {
  S x, y, z;
};
template <typename S> inline Xyz<S> xyz(const Vec3<S>& a) { return {a(0), a(1), a(2)}; }
template <typename S> inline Xyz<S> xyz(const Vec6<S>& a, int o) { return {a(o), a(o + 1), a(o + 2)}; }
template <typename S> inline Xyz<S> operator+(const Xyz<S>& a, const Xyz<S>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <typename S> inline Xyz<S> operator-(const Xyz<S>& a, const Xyz<S>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <typename S> inline Xyz<S> operator*(S s, const Xyz<S>& a) { return {s * a.x, s * a.y, s * a.z}; }
template <typename S> inline Xyz<S> cross(const Xyz<S>& a, const Xyz<S>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
// A 3 x 3 matrix by its columns.
template <typename S> struct Cols {
  Xyz<S> c0, c1, c2;
};
template <typename S> inline Cols<S> cols(const Mat3<S>& A) {
  return {{A(0, 0), A(1, 0), A(2, 0)}, {A(0, 1), A(1, 1), A(2, 1)}, {A(0, 2), A(1, 2), A(2, 2)}};
}
template <typename S> inline S dot(const Xyz<S>& a, const Xyz<S>& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
// A x and A^T x.
template <typename S> inline Xyz<S> operator*(const Cols<S>& A, const Xyz<S>& x) {
  return {A.c0.x * x.x + A.c1.x * x.y + A.c2.x * x.z, A.c0.y * x.x + A.c1.y * x.y + A.c2.y * x.z,
          A.c0.z * x.x + A.c1.z * x.y + A.c2.z * x.z};
}
template <typename S> inline Xyz<S> mul_transpose(const Cols<S>& A, const Xyz<S>& x) {
  return {dot(A.c0, x), dot(A.c1, x), dot(A.c2, x)};
}
template <typename S> inline void store(Vec6<S>& out, const Xyz<S>& a, const Xyz<S>& b) {
  out(0) = a.x;
  out(1) = a.y;
  out(2) = a.z;
  out(3) = b.x;
  out(4) = b.y;
  out(5) = b.z;
}
template <typename S> inline void store(Mat3<S>& out, const Cols<S>& A) {
  out(0, 0) = A.c0.x, out(1, 0) = A.c0.y, out(2, 0) = A.c0.z;
  out(0, 1) = A.c1.x, out(1, 1) = A.c1.y, out(2, 1) = A.c1.z;
  out(0, 2) = A.c2.x, out(1, 2) = A.c2.y, out(2, 2) = A.c2.z;
}
}  // namespace xyz3
using xyz3::Xyz;
using xyz3::Cols;
using xyz3::xyz;
using xyz3::cols;
using xyz3::store;

}  // namespace gimbal::detail
