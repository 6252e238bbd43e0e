#include <cmath>

#include <Eigen/Cholesky>

#include <mvio/core/assert.h>
#include <mvio/graph/noise_model.h>

namespace mvio {

NoiseModel NoiseModel::isotropic(int dim, double sigma) {
  MVIO_ASSERT(dim > 0, "noise model dimension must be positive, got {}", dim);
  return diagonal(VecX::Constant(dim, sigma));
}

NoiseModel NoiseModel::diagonal(const VecX& sigmas) {
  MVIO_ASSERT(sigmas.size() > 0, "empty noise model");
  for (Eigen::Index i = 0; i < sigmas.size(); ++i) {
    MVIO_ASSERT(std::isfinite(sigmas[i]) && sigmas[i] > 0.0,
                "sigma {} must be finite and positive, got {}", i, sigmas[i]);
  }
  return NoiseModel(sigmas.cwiseInverse().asDiagonal().toDenseMatrix(), true);
}

NoiseModel NoiseModel::fromCovariance(const MatX& covariance) {
  MVIO_ASSERT(covariance.rows() == covariance.cols() && covariance.rows() > 0,
              "covariance must be square and non-empty ({}x{})", covariance.rows(),
              covariance.cols());
  MVIO_ASSERT(covariance.allFinite(), "covariance has non-finite entries");
  const double asym = (covariance - covariance.transpose()).cwiseAbs().maxCoeff();
  MVIO_ASSERT(asym <= 1e-9 * covariance.cwiseAbs().maxCoeff(),
              "covariance is not symmetric (max |C - C^T| = {:.3g})", asym);
  // Sigma^-1 = W^T W with W upper triangular: Cholesky of the information, via that of Sigma:
  // Sigma = L L^T  =>  Sigma^-1 = L^-T L^-1, so W = L^-1 (lower) is not upper triangular.
  // Use the reversed-order trick: with P the exchange matrix, P Sigma P = L' L'^T gives
  // W = P L'^-1 P, which is upper triangular.
  const Eigen::Index n = covariance.rows();
  const MatX reversed = covariance.reverse();
  Eigen::LLT<MatX> llt(reversed);
  MVIO_ASSERT(llt.info() == Eigen::Success, "covariance is not positive definite");
  const MatX Linv = llt.matrixL().solve(MatX::Identity(n, n));
  MatX W = Linv.reverse();
  // Exact zeros below the diagonal.
  for (Eigen::Index c = 0; c < n; ++c) W.col(c).tail(n - c - 1).setZero();
  return NoiseModel(std::move(W), false);
}

NoiseModel NoiseModel::fromSqrtInformation(const MatX& W) {
  MVIO_ASSERT(W.rows() == W.cols() && W.rows() > 0, "sqrt information must be square");
  MVIO_ASSERT(W.allFinite(), "sqrt information has non-finite entries");
  MVIO_ASSERT(W.isUpperTriangular(0.0), "sqrt information must be upper triangular");
  for (Eigen::Index i = 0; i < W.rows(); ++i) {
    MVIO_ASSERT(W(i, i) != 0.0, "sqrt information is singular at row {}", i);
  }
  return NoiseModel(W, W.isDiagonal(0.0));
}

MatX NoiseModel::covariance() const {
  const Eigen::Index n = W_.rows();
  const MatX Winv = W_.triangularView<Eigen::Upper>().solve(MatX::Identity(n, n));
  return Winv * Winv.transpose();
}

void NoiseModel::whitenInPlace(VecX& r) const {
  MVIO_ASSERT(r.size() == W_.rows(), "residual of size {} for a noise model of size {}", r.size(),
              W_.rows());
  if (diagonal_) {
    r.array() *= W_.diagonal().array();
  } else {
    r = W_.triangularView<Eigen::Upper>() * r;
  }
}

void NoiseModel::whitenInPlace(Eigen::Ref<MatX> J) const {
  MVIO_ASSERT(J.rows() == W_.rows(), "Jacobian with {} rows for a noise model of size {}", J.rows(),
              W_.rows());
  if (diagonal_) {
    J = W_.diagonal().asDiagonal() * J;
  } else {
    J = (W_.triangularView<Eigen::Upper>() * J).eval();
  }
}

double NoiseModel::cost(const VecX& r) const {
  VecX w = r;
  whitenInPlace(w);
  return 0.5 * w.squaredNorm();
}

}  // namespace mvio
