#include "reference_numerics.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace gimbal::test {

Eigen::Matrix<double, 6, 6> inverse(const Eigen::Matrix<double, 6, 6>& A) { return A.inverse(); }
Eigen::MatrixXd inverse(const Eigen::MatrixXd& A) { return A.inverse(); }

Eigen::VectorXd symmetric_eigenvalues(const Eigen::MatrixXd& M) {
  return Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(M, Eigen::EigenvaluesOnly).eigenvalues();
}

namespace {
template <typename S> SymmetricEigen3<S> eigen3(const Eigen::Matrix<S, 3, 3>& M) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<S, 3, 3>> eig(M);
  return {eig.eigenvectors(), eig.eigenvalues()};
}
}  // namespace
SymmetricEigen3<float> symmetric_eigen(const Eigen::Matrix<float, 3, 3>& M) { return eigen3<float>(M); }
SymmetricEigen3<double> symmetric_eigen(const Eigen::Matrix<double, 3, 3>& M) { return eigen3<double>(M); }

Eigen::Vector3d singular_values(const Eigen::Matrix3d& A) { return Eigen::JacobiSVD<Eigen::Matrix3d>(A).singularValues(); }

}  // namespace gimbal::test
