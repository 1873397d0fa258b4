// Shared helpers of the core suites: typed-test cases and their names, comparisons with
// an explicit tolerance that report the worst entry, an independent matrix exponential.
#pragma once

#include "core/lie.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <sstream>
#include <string>
#include <type_traits>
#include <vector>

namespace gimbal::test {

constexpr double kPi = 3.14159265358979323846;

template <typename S> constexpr const char* scalar_name() {
  return std::is_same_v<S, float> ? "float" : "double";
}

/// One typed-test case: the scalar under test and the number of joints.
template <typename S, int N> struct Case {
  using Scalar = S;
  static constexpr int n = N;
};

/// gtest name generators (also the third argument TYPED_TEST_SUITE needs under -Wpedantic).
struct ScalarNames {
  template <typename T> static std::string GetName(int) { return scalar_name<T>(); }
};
struct CaseNames {
  template <typename T> static std::string GetName(int) {
    return std::string(scalar_name<typename T::Scalar>()) + "_N" + std::to_string(T::n);
  }
};

/// Entries of a matrix expression as doubles, column by column (evaluated once, fixed size:
/// keeps the template instantiations of the comparisons small).
template <typename A> std::vector<double> entries(const Eigen::MatrixBase<A>& a) {
  const auto pa = a.eval();
  std::vector<double> v;
  v.reserve(static_cast<std::size_t>(pa.rows() * pa.cols()));
  for (Eigen::Index j = 0; j < pa.cols(); ++j)
    for (Eigen::Index i = 0; i < pa.rows(); ++i) v.push_back(static_cast<double>(pa(i, j)));
  return v;
}

inline double max_abs(const std::vector<double>& a) {
  double m = 0;
  for (double x : a) m = std::max(m, std::abs(x));
  return m;
}
template <typename A> double max_abs(const Eigen::MatrixBase<A>& a) { return max_abs(entries(a)); }
template <typename A, typename B>
double max_abs_diff(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b) {
  const std::vector<double> va = entries(a), vb = entries(b);
  double m = 0;
  for (std::size_t k = 0; k < va.size(); ++k) m = std::max(m, std::abs(va[k] - vb[k]));
  return m;
}

namespace detail {
inline ::testing::AssertionResult near_entries(const std::vector<double>& a, const std::vector<double>& b,
                                               Eigen::Index rows, double tol, double floor) {
  if (a.size() != b.size()) return ::testing::AssertionFailure() << "size mismatch";
  double err = 0;
  bool finite = true;
  for (std::size_t k = 0; k < a.size(); ++k) {
    finite = finite && std::isfinite(a[k]);
    err = std::max(err, std::abs(a[k] - b[k]));
  }
  const double scale = std::max(max_abs(b), floor);
  if (finite && err <= tol * scale) return ::testing::AssertionSuccess();
  std::ostringstream os;
  os.precision(17);
  os << (finite ? "" : "non-finite value; ") << "max |a - b| = " << err << " > tol * scale = " << tol << " * "
     << scale;
  const auto print = [&](const char* name, const std::vector<double>& v) {
    os << "\n" << name << " (column-major, " << rows << " rows):";
    for (std::size_t k = 0; k < v.size(); ++k) os << (k % std::size_t(rows) == 0 ? "\n  " : " ") << v[k];
  };
  print("a", a);
  print("b", b);
  return ::testing::AssertionFailure() << os.str();
}
}  // namespace detail

/// |a - b|_max <= tol * max(|b|_max, floor): a relative test on the scale of the reference b,
/// with a floor so that references near zero are compared absolutely (floor = 1: absolute
/// below 1, relative above). Non-finite values of a fail.
template <typename A, typename B>
::testing::AssertionResult near(const Eigen::MatrixBase<A>& a, const Eigen::MatrixBase<B>& b, double tol,
                                double floor = 1.0) {
  if (a.rows() != b.rows() || a.cols() != b.cols()) return ::testing::AssertionFailure() << "size mismatch";
  return detail::near_entries(entries(a), entries(b), a.rows(), tol, floor);
}

/// The same for scalars.
inline ::testing::AssertionResult near(double a, double b, double tol, double floor = 1.0) {
  return detail::near_entries({a}, {b}, 1, tol, floor);
}

/// Matrix exponential by scaling and squaring of a 20-term Taylor series, in double: an
/// implementation independent of Rodrigues' formula (accurate to ~1e-15 relative).
template <int R> Eigen::Matrix<double, R, R> expm(const Eigen::Matrix<double, R, R>& A) {
  const double norm = A.cwiseAbs().rowwise().sum().maxCoeff();
  int s = 0;
  while (norm / std::ldexp(1.0, s) > 0.25) ++s;
  const Eigen::Matrix<double, R, R> B = A / std::ldexp(1.0, s);
  Eigen::Matrix<double, R, R> term = Eigen::Matrix<double, R, R>::Identity();
  Eigen::Matrix<double, R, R> sum = term;
  for (int k = 1; k <= 20; ++k) {
    term = term * B / double(k);
    sum += term;
  }
  for (int k = 0; k < s; ++k) sum = sum * sum;
  return sum;
}

/// Round a double value through the scalar S and back: the exact input the S-typed code sees.
template <typename S, typename Derived> auto through(const Eigen::MatrixBase<Derived>& x) {
  return x.template cast<S>().template cast<double>().eval();
}
template <typename S> SE3<double> through(const SE3<double>& g) { return g.cast<S>().template cast<double>(); }
template <typename S> double through(double x) { return static_cast<double>(static_cast<S>(x)); }

}  // namespace gimbal::test
