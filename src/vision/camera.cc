#include <cmath>

#include <Eigen/LU>

#include <mvio/core/assert.h>
#include <mvio/vision/camera.h>

namespace mvio {
namespace {

constexpr double kMinDepth = 1e-6;

void checkIntrinsics(int w, int h, double fx, double fy, double cx, double cy) {
  MVIO_ASSERT(w > 0 && h > 0, "image size {}x{}", w, h);
  MVIO_ASSERT(std::isfinite(fx) && std::isfinite(fy) && fx > 0 && fy > 0,
              "focal lengths must be positive ({}, {})", fx, fy);
  MVIO_ASSERT(std::isfinite(cx) && std::isfinite(cy), "principal point must be finite");
}

}  // namespace

const char* toString(ProjectionStatus s) {
  switch (s) {
    case ProjectionStatus::kOk:
      return "ok";
    case ProjectionStatus::kBehindCamera:
      return "behind camera";
    case ProjectionStatus::kOutsideImage:
      return "outside image";
    case ProjectionStatus::kNoConvergence:
      return "no convergence";
  }
  return "unknown";
}

PinholeRadtan::PinholeRadtan(int width, int height, const Intrinsics& k)
    : CameraModel(width, height), k_(k) {
  checkIntrinsics(width, height, k.fx, k.fy, k.cx, k.cy);
  MVIO_ASSERT(
      std::isfinite(k.k1) && std::isfinite(k.k2) && std::isfinite(k.p1) && std::isfinite(k.p2),
      "distortion coefficients must be finite");
}

Vec2 PinholeRadtan::distort(const Vec2& xy, Eigen::Matrix2d* J) const {
  const double x = xy.x(), y = xy.y();
  const double x2 = x * x, y2 = y * y, xy_ = x * y, r2 = x2 + y2;
  const double radial = 1.0 + k_.k1 * r2 + k_.k2 * r2 * r2;
  const Vec2 d(x * radial + 2.0 * k_.p1 * xy_ + k_.p2 * (r2 + 2.0 * x2),
               y * radial + k_.p1 * (r2 + 2.0 * y2) + 2.0 * k_.p2 * xy_);
  if (J) {
    const double dradial_dr2 = k_.k1 + 2.0 * k_.k2 * r2;  // d radial / d r^2; d r^2/dx = 2x
    (*J)(0, 0) = radial + x * dradial_dr2 * 2.0 * x + 2.0 * k_.p1 * y + k_.p2 * 6.0 * x;
    (*J)(0, 1) = x * dradial_dr2 * 2.0 * y + 2.0 * k_.p1 * x + k_.p2 * 2.0 * y;
    (*J)(1, 0) = y * dradial_dr2 * 2.0 * x + k_.p1 * 2.0 * x + 2.0 * k_.p2 * y;
    (*J)(1, 1) = radial + y * dradial_dr2 * 2.0 * y + k_.p1 * 6.0 * y + 2.0 * k_.p2 * x;
  }
  return d;
}

ProjectionStatus PinholeRadtan::project(const Vec3& p, Vec2* uv, MatRC<2, 3>* J) const {
  if (!(p.z() > kMinDepth)) return ProjectionStatus::kBehindCamera;
  const double iz = 1.0 / p.z();
  const Vec2 x(p.x() * iz, p.y() * iz);
  Eigen::Matrix2d Jd;
  const Vec2 d = distort(x, J ? &Jd : nullptr);
  *uv = Vec2(k_.fx * d.x() + k_.cx, k_.fy * d.y() + k_.cy);
  if (J) {
    MatRC<2, 3> Jx;  // d(x, y) / d p
    Jx << iz, 0.0, -x.x() * iz, 0.0, iz, -x.y() * iz;
    *J = Eigen::DiagonalMatrix<double, 2>(k_.fx, k_.fy) * Jd * Jx;
  }
  return inImage(*uv) ? ProjectionStatus::kOk : ProjectionStatus::kOutsideImage;
}

ProjectionStatus PinholeRadtan::unproject(const Vec2& uv, Vec3* bearing) const {
  const Vec2 target((uv.x() - k_.cx) / k_.fx, (uv.y() - k_.cy) / k_.fy);
  Vec2 x = target;  // Gauss-Newton on distort(x) = target
  for (int it = 0; it < 20; ++it) {
    Eigen::Matrix2d J;
    const Vec2 e = distort(x, &J) - target;
    if (e.squaredNorm() < 1e-24) break;
    x -= J.lu().solve(e);
  }
  if (!x.allFinite() || (distort(x) - target).norm() > 1e-9)
    return ProjectionStatus::kNoConvergence;
  *bearing = Vec3(x.x(), x.y(), 1.0).normalized();
  return ProjectionStatus::kOk;
}

Equidistant::Equidistant(int width, int height, const Intrinsics& k)
    : CameraModel(width, height), k_(k) {
  checkIntrinsics(width, height, k.fx, k.fy, k.cx, k.cy);
  MVIO_ASSERT(
      std::isfinite(k.k1) && std::isfinite(k.k2) && std::isfinite(k.k3) && std::isfinite(k.k4),
      "distortion coefficients must be finite");
}

ProjectionStatus Equidistant::project(const Vec3& p, Vec2* uv, MatRC<2, 3>* J) const {
  if (!(p.z() > kMinDepth)) return ProjectionStatus::kBehindCamera;
  const double r2 = p.x() * p.x() + p.y() * p.y();
  const double r = std::sqrt(r2);
  const double th = std::atan2(r, p.z());
  const double t2 = th * th;
  const double poly = 1.0 + t2 * (k_.k1 + t2 * (k_.k2 + t2 * (k_.k3 + t2 * k_.k4)));
  const double thd = th * poly;
  // s = theta_d / r, with its limit 1/z (times poly -> 1) at the optical axis.
  double s;
  if (r > 1e-9 * p.z()) {
    s = thd / r;
  } else {
    s = 1.0 / p.z();
  }
  *uv = Vec2(k_.fx * s * p.x() + k_.cx, k_.fy * s * p.y() + k_.cy);
  if (J) {
    // d theta_d / d theta
    const double dthd =
        1.0 + t2 * (3.0 * k_.k1 + t2 * (5.0 * k_.k2 + t2 * (7.0 * k_.k3 + t2 * 9.0 * k_.k4)));
    const double n2 = r2 + p.z() * p.z();
    Vec3 ds;  // d s / d p
    if (r > 1e-9 * p.z()) {
      // theta = atan2(r, z): dtheta/dx = x z / (r n2), dtheta/dz = -r / n2; dr/dx = x / r.
      const Vec3 dth(p.x() * p.z() / (r * n2), p.y() * p.z() / (r * n2), -r / n2);
      const Vec3 dr(p.x() / r, p.y() / r, 0.0);
      ds = (dthd * dth * r - thd * dr) / r2;
    } else {
      ds = Vec3(0.0, 0.0, -1.0 / (p.z() * p.z()));  // s = 1/z + O(r^2)
    }
    MatRC<2, 3> Jn;  // d (s x, s y) / d p
    Jn.row(0) = p.x() * ds.transpose();
    Jn.row(1) = p.y() * ds.transpose();
    Jn(0, 0) += s;
    Jn(1, 1) += s;
    J->row(0) = k_.fx * Jn.row(0);
    J->row(1) = k_.fy * Jn.row(1);
  }
  return inImage(*uv) ? ProjectionStatus::kOk : ProjectionStatus::kOutsideImage;
}

ProjectionStatus Equidistant::unproject(const Vec2& uv, Vec3* bearing) const {
  const Vec2 m((uv.x() - k_.cx) / k_.fx, (uv.y() - k_.cy) / k_.fy);
  const double thd = m.norm();
  if (thd < 1e-12) {
    *bearing = Vec3::UnitZ();
    return ProjectionStatus::kOk;
  }
  // Newton on theta (1 + k1 theta^2 + ...) = theta_d.
  double th = thd;
  for (int it = 0; it < 20; ++it) {
    const double t2 = th * th;
    const double f = th * (1.0 + t2 * (k_.k1 + t2 * (k_.k2 + t2 * (k_.k3 + t2 * k_.k4)))) - thd;
    const double df =
        1.0 + t2 * (3.0 * k_.k1 + t2 * (5.0 * k_.k2 + t2 * (7.0 * k_.k3 + t2 * 9.0 * k_.k4)));
    if (std::abs(f) < 1e-14) break;
    th -= f / df;
  }
  if (!std::isfinite(th) || th < 0.0 || th >= M_PI / 2.0) return ProjectionStatus::kNoConvergence;
  const Vec2 dir = m / thd;
  *bearing = Vec3(std::sin(th) * dir.x(), std::sin(th) * dir.y(), std::cos(th));
  return ProjectionStatus::kOk;
}

}  // namespace mvio
