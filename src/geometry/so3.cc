#include <cmath>

#include <Eigen/SVD>

#include <mvio/core/assert.h>
#include <mvio/geometry/so3.h>

namespace mvio {
namespace {

// Below this angle the trigonometric coefficients are evaluated by their Taylor series; the
// first omitted term is then at most about 2e-16 relative (t^6/5040 for sin t / t), and the
// closed forms would lose digits to cancellation.
constexpr double kSmallAngle = 1e-2;

// sin(t)/t, (1 - cos t)/t^2 and (t - sin t)/t^3 for t = |phi|.
struct ExpCoefficients {
  double a;  // sin t / t
  double b;  // (1 - cos t) / t^2
  double c;  // (t - sin t) / t^3
};

ExpCoefficients expCoefficients(double t2) {
  if (t2 < kSmallAngle * kSmallAngle) {
    return {1.0 - t2 / 6.0 * (1.0 - t2 / 20.0), 0.5 - t2 / 24.0 * (1.0 - t2 / 30.0),
            1.0 / 6.0 - t2 / 120.0 * (1.0 - t2 / 42.0)};
  }
  const double t = std::sqrt(t2);
  const double s = std::sin(t);
  const double half_s = std::sin(0.5 * t);
  // 1 - cos t = 2 sin^2(t/2): no cancellation.
  return {s / t, 2.0 * half_s * half_s / t2, (t - s) / (t2 * t)};
}

// R = I + a hat + b hat^2, written out with hat^2 = phi phi^T - t^2 I.
Mat3 rodrigues(const Vec3& phi, double t2, double a, double b) {
  Mat3 R = b * (phi * phi.transpose());
  const double diag = 1.0 - b * t2;
  R(0, 0) += diag;
  R(1, 1) += diag;
  R(2, 2) += diag;
  const Vec3 ap = a * phi;
  R(0, 1) -= ap.z();
  R(1, 0) += ap.z();
  R(0, 2) += ap.y();
  R(2, 0) -= ap.y();
  R(1, 2) -= ap.x();
  R(2, 1) += ap.x();
  return R;
}

// J = I - b hat + c hat^2 (Jr), written out the same way.
Mat3 rightJacobianFromCoefficients(const Vec3& phi, double t2, double b, double c) {
  Mat3 J = c * (phi * phi.transpose());
  const double diag = 1.0 - c * t2;
  J(0, 0) += diag;
  J(1, 1) += diag;
  J(2, 2) += diag;
  const Vec3 bp = b * phi;
  J(0, 1) += bp.z();
  J(1, 0) -= bp.z();
  J(0, 2) -= bp.y();
  J(2, 0) += bp.y();
  J(1, 2) += bp.x();
  J(2, 1) -= bp.x();
  return J;
}

}  // namespace

Mat3 expMap(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  const ExpCoefficients k = expCoefficients(t2);
  return rodrigues(phi, t2, k.a, k.b);
}

void expMapAndRightJacobian(const Vec3& phi, Mat3* R, Mat3* Jr) {
  const double t2 = phi.squaredNorm();
  const ExpCoefficients k = expCoefficients(t2);
  *R = rodrigues(phi, t2, k.a, k.b);
  *Jr = rightJacobianFromCoefficients(phi, t2, k.b, k.c);
}

Mat3 rightJacobian(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  const ExpCoefficients k = expCoefficients(t2);
  return rightJacobianFromCoefficients(phi, t2, k.b, k.c);
}

Mat3 rightJacobianInverse(const Vec3& phi) {
  const double t2 = phi.squaredNorm();
  // d = (1 - (t/2) cot(t/2)) / t^2, which equals 1/t^2 - (1 + cos t) / (2 t sin t) and stays
  // finite at t = pi (d = 1/pi^2); it is singular only at t = 2 pi.
  double d;
  if (t2 < kSmallAngle * kSmallAngle) {
    d = 1.0 / 12.0 + t2 / 720.0 + t2 * t2 / 30240.0;
  } else {
    const double t = std::sqrt(t2);
    const double half = 0.5 * t;
    d = (1.0 - half * std::cos(half) / std::sin(half)) / t2;
  }
  // Jr^-1 = I + 1/2 hat + d hat^2.
  Mat3 J = d * (phi * phi.transpose());
  const double diag = 1.0 - d * t2;
  J(0, 0) += diag;
  J(1, 1) += diag;
  J(2, 2) += diag;
  const Vec3 hp = 0.5 * phi;
  J(0, 1) -= hp.z();
  J(1, 0) += hp.z();
  J(0, 2) += hp.y();
  J(2, 0) -= hp.y();
  J(1, 2) -= hp.x();
  J(2, 1) += hp.x();
  return J;
}

Vec3 logMap(const Mat3& R) {
  // Shepperd's method (Eigen) keeps full precision for every angle.
  Eigen::Quaterniond q(R);
  q.normalize();
  double w = q.w();
  Vec3 v = q.vec();
  if (w < 0.0) {  // q and -q are the same rotation; w >= 0 gives the angle in [0, pi].
    w = -w;
    v = -v;
  }
  const double n2 = v.squaredNorm();
  const double n = std::sqrt(n2);
  // theta = 2 atan2(n, w); phi = theta / n * v. For small n, theta / n = 2/w - 2 n^2/(3 w^3).
  double scale;
  if (n < 1e-6) {
    scale = 2.0 / w - 2.0 * n2 / (3.0 * w * w * w);
  } else {
    scale = 2.0 * std::atan2(n, w) / n;
  }
  return scale * v;
}

SO3 SO3::fromMatrix(const Mat3& R) {
  const double orth_err = (R.transpose() * R - Mat3::Identity()).norm();
  MVIO_ASSERT(std::isfinite(orth_err) && orth_err <= 1e-6 && R.determinant() > 0.0,
              "not a rotation matrix (|R^T R - I| = {:.3g}, det = {:.6g})", orth_err,
              R.determinant());
  return SO3(R, Unchecked{}).normalized();
}

SO3 SO3::projected(const Mat3& M) {
  MVIO_ASSERT(M.allFinite(), "cannot project a non-finite matrix onto SO(3)");
  Eigen::JacobiSVD<Mat3> svd(M, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 U = svd.matrixU();
  const Mat3& V = svd.matrixV();
  if ((U * V.transpose()).determinant() < 0.0) U.col(2) = -U.col(2);
  return SO3(U * V.transpose(), Unchecked{});
}

SO3 SO3::fromQuaternion(const Eigen::Quaterniond& q) {
  const double n = q.norm();
  MVIO_ASSERT(std::isfinite(n) && n > 1e-12, "quaternion of norm {} is not a rotation", n);
  return SO3(q.normalized().toRotationMatrix(), Unchecked{});
}

Eigen::Quaterniond SO3::quaternion() const {
  Eigen::Quaterniond q(R_);
  q.normalize();
  return q;
}

SO3 SO3::normalized() const { return SO3(quaternion().toRotationMatrix(), Unchecked{}); }

}  // namespace mvio
