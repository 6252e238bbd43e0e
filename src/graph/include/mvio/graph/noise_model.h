#pragma once
/// Gaussian noise models, applied to residuals and Jacobians in one place (whiten()).
///
/// A model stores the upper-triangular square-root information matrix W with
/// W^T W = Sigma^-1, so that ||r||^2_Sigma = ||W r||^2. Isotropic and diagonal models keep a
/// diagonal W and whiten row by row.
#include <mvio/core/types.h>

namespace mvio {

class NoiseModel {
 public:
  /// sigma for every component of a `dim`-dimensional residual.
  static NoiseModel isotropic(int dim, double sigma);
  /// One standard deviation per component.
  static NoiseModel diagonal(const VecX& sigmas);
  /// A full covariance (symmetric positive definite; InvariantError otherwise).
  static NoiseModel fromCovariance(const MatX& covariance);
  /// An upper-triangular square-root information matrix W (W^T W = Sigma^-1).
  static NoiseModel fromSqrtInformation(const MatX& W);

  int dim() const { return static_cast<int>(W_.rows()); }
  bool isDiagonal() const { return diagonal_; }
  const MatX& sqrtInformation() const { return W_; }
  MatX information() const { return W_.transpose() * W_; }
  MatX covariance() const;

  /// r <- W r
  void whitenInPlace(VecX& r) const;
  /// J <- W J (any number of columns)
  void whitenInPlace(Eigen::Ref<MatX> J) const;
  /// The cost 0.5 ||W r||^2 of residual r.
  double cost(const VecX& r) const;

 private:
  NoiseModel(MatX W, bool diagonal) : W_(std::move(W)), diagonal_(diagonal) {}
  MatX W_;
  bool diagonal_ = false;
};

}  // namespace mvio
