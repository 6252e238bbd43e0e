#pragma once
/// Robust losses rho(e) on the whitened residual norm e = ||W r||, applied by iteratively
/// reweighted least squares: linearize() scales the whitened residual and Jacobian by
/// sqrt(w(e)), w(e) = rho'(e) / e, and the factor's error becomes rho(e) instead of e^2/2.
namespace mvio {

struct RobustLoss {
  enum class Type { kNone, kHuber, kCauchy };
  Type type = Type::kNone;
  double k = 1.0;  ///< threshold in whitened units (sigmas)

  static RobustLoss none() { return {}; }
  /// rho = e^2/2 for e <= k, k (e - k/2) beyond: quadratic near zero, linear in the tails.
  static RobustLoss huber(double k) { return {Type::kHuber, k}; }
  /// rho = k^2/2 log(1 + e^2/k^2): the influence of large residuals falls to zero.
  static RobustLoss cauchy(double k) { return {Type::kCauchy, k}; }

  double cost(double e) const;
  /// rho'(e) / e, in (0, 1].
  double weight(double e) const;
};

}  // namespace mvio
