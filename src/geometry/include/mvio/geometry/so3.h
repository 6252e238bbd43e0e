#pragma once
/// SO(3): rotations, the exponential and logarithm maps and their right Jacobians
/// (paper Section III, Knowl 3 and 5). Right perturbations throughout: R <- R Exp(dphi).
#include <Eigen/Geometry>

#include <mvio/core/types.h>

namespace mvio {

/// phi^ (the skew-symmetric matrix with hat(a) b = a x b).
inline Mat3 hat(const Vec3& phi) {
  Mat3 m;
  m << 0.0, -phi.z(), phi.y(),  //
      phi.z(), 0.0, -phi.x(),   //
      -phi.y(), phi.x(), 0.0;
  return m;
}

/// Inverse of hat: the vector of the skew-symmetric part of `m`.
inline Vec3 vee(const Mat3& m) {
  return Vec3(m(2, 1) - m(1, 2), m(0, 2) - m(2, 0), m(1, 0) - m(0, 1)) * 0.5;
}

/// Exp(phi) = exp(phi^) by Rodrigues' formula, exact (series) near phi = 0.
Mat3 expMap(const Vec3& phi);

/// Log(R), with |phi| in [0, pi]. Computed through the quaternion (Shepperd's method), so it
/// keeps full precision near 0 and near pi, where it returns the correct axis (at exactly pi
/// either sign of the axis is a valid logarithm). `R` must be a rotation matrix.
Vec3 logMap(const Mat3& R);

/// Right Jacobian Jr(phi): Exp(phi + d) ~= Exp(phi) Exp(Jr(phi) d)   (paper eq. after Knowl 3).
Mat3 rightJacobian(const Vec3& phi);

/// Inverse right Jacobian: Log(Exp(phi) Exp(d)) ~= phi + Jr^-1(phi) d   (Knowl 5).
/// Finite for |phi| < 2 pi, including at pi.
Mat3 rightJacobianInverse(const Vec3& phi);

/// Exp(phi) together with Jr(phi), sharing the trigonometry (used in the preintegration step).
void expMapAndRightJacobian(const Vec3& phi, Mat3* R, Mat3* Jr);

/// A rotation. Invariant: the stored matrix is orthonormal with determinant +1 (to rounding).
/// Products of many rotations drift from this slowly; normalized() restores it.
class SO3 {
 public:
  static constexpr int kDim = 3;
  using Tangent = Vec3;

  SO3() : R_(Mat3::Identity()) {}

  /// From a matrix that must already be a rotation (|R^T R - I| <= 1e-6, det > 0); it is
  /// re-orthonormalised. Throws InvariantError otherwise. Use projected() for arbitrary input.
  static SO3 fromMatrix(const Mat3& R);
  /// The rotation nearest to `M` in the Frobenius norm (SVD), for matrices far from SO(3).
  static SO3 projected(const Mat3& M);
  /// From any non-zero quaternion (normalised here). Component order is Eigen's (w, x, y, z).
  static SO3 fromQuaternion(const Eigen::Quaterniond& q);
  static SO3 exp(const Vec3& phi) { return SO3(expMap(phi), Unchecked{}); }

  Vec3 log() const { return logMap(R_); }
  const Mat3& matrix() const { return R_; }
  Eigen::Quaterniond quaternion() const;

  SO3 inverse() const { return SO3(R_.transpose(), Unchecked{}); }
  SO3 operator*(const SO3& other) const { return SO3(R_ * other.R_, Unchecked{}); }
  Vec3 operator*(const Vec3& v) const { return R_ * v; }
  /// Restores the invariant after long products (nearest rotation via the quaternion).
  SO3 normalized() const;

  /// Right retraction R Exp(d) and its inverse Log(R^-1 other).
  SO3 retract(const Vec3& d) const { return SO3(R_ * expMap(d), Unchecked{}); }
  /// Log(R^-1 other); J_other (if non-null) = d local / d(right perturbation of other)
  /// = Jr^-1(local).
  Vec3 local(const SO3& other, Mat3* J_other = nullptr) const {
    const Vec3 d = logMap(R_.transpose() * other.R_);
    if (J_other) *J_other = rightJacobianInverse(d);
    return d;
  }

 private:
  struct Unchecked {};
  SO3(const Mat3& R, Unchecked) : R_(R) {}
  Mat3 R_;
};

}  // namespace mvio
