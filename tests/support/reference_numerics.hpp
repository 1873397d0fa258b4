// Numerical linear algebra the core suites take their references from (general inverses,
// eigenvalues, singular values), compiled once in reference_numerics.cpp rather than in every
// suite: Eigen's LU, eigen-solver and SVD templates are among the most expensive to instantiate,
// and each suite would otherwise compile them again (CI time). The same Eigen algorithms as
// writing A.inverse() etc. in the test itself.
#pragma once

#include <Eigen/Core>

namespace gimbal::test {

/// A^{-1} of a 6 x 6 matrix (Eigen's A.inverse(): LU with partial pivoting).
Eigen::Matrix<double, 6, 6> inverse(const Eigen::Matrix<double, 6, 6>& A);
/// A^{-1} of a square dynamic-size matrix (Eigen's A.inverse()).
Eigen::MatrixXd inverse(const Eigen::MatrixXd& A);

/// Eigenvalues of a symmetric matrix, ascending (Eigen::SelfAdjointEigenSolver, EigenvaluesOnly).
Eigen::VectorXd symmetric_eigenvalues(const Eigen::MatrixXd& M);

/// Eigen-decomposition of a symmetric 3 x 3 matrix M = V diag(lambda) V^T, eigenvalues
/// ascending, by Eigen::SelfAdjointEigenSolver in the scalar S (float or double).
template <typename S> struct SymmetricEigen3 {
  Eigen::Matrix<S, 3, 3> vectors;
  Eigen::Matrix<S, 3, 1> values;
};
SymmetricEigen3<float> symmetric_eigen(const Eigen::Matrix<float, 3, 3>& M);
SymmetricEigen3<double> symmetric_eigen(const Eigen::Matrix<double, 3, 3>& M);

/// Singular values of a 3 x 3 matrix, descending (Eigen::JacobiSVD).
Eigen::Vector3d singular_values(const Eigen::Matrix3d& A);

}  // namespace gimbal::test
