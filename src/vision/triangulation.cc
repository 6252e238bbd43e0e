#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

#include <mvio/vision/triangulation.h>

namespace mvio {

const char* toString(TriangulationStatus s) {
  switch (s) {
    case TriangulationStatus::kValid:
      return "valid";
    case TriangulationStatus::kTooFewViews:
      return "too few views";
    case TriangulationStatus::kDegenerate:
      return "degenerate (too little parallax)";
    case TriangulationStatus::kBehindCamera:
      return "behind camera";
    case TriangulationStatus::kTooFar:
      return "too far";
    case TriangulationStatus::kOutlier:
      return "outlier";
  }
  return "unknown";
}

TriangulationResult triangulate(const std::vector<Pose3>& T_w_c, const std::vector<Vec2>& xy,
                                const TriangulationOptions& o) {
  TriangulationResult res;
  const std::size_t n = T_w_c.size();
  if (n < 2 || xy.size() != n) return res;

  // Bearings in the world frame and the largest angle between any two.
  std::vector<Mat3> Rt(n);  // R_c_w of each view
  std::vector<Vec3> b(n);
  for (std::size_t i = 0; i < n; ++i) {
    Rt[i] = T_w_c[i].rotation().matrix().transpose();
    b[i] = Rt[i].transpose() * Vec3(xy[i].x(), xy[i].y(), 1.0).normalized();
  }
  double min_cos = 1.0;
  for (std::size_t i = 0; i < n; ++i) {
    for (std::size_t j = i + 1; j < n; ++j) min_cos = std::min(min_cos, b[i].dot(b[j]));
  }
  res.parallax_deg = std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180.0 / M_PI;
  if (!(res.parallax_deg >= o.min_parallax_deg)) {
    res.status = TriangulationStatus::kDegenerate;
    return res;
  }

  // Linear: minimise sum_i |(I - b_i b_i^T)(p - c_i)|^2.
  Mat3 A = Mat3::Zero();
  Vec3 rhs = Vec3::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    const Mat3 P = Mat3::Identity() - b[i] * b[i].transpose();
    A += P;
    rhs += P * T_w_c[i].translation();
  }
  Eigen::LDLT<Mat3> ldlt(A);
  Vec3 p = ldlt.solve(rhs);
  if (ldlt.info() != Eigen::Success || !p.allFinite()) {
    res.status = TriangulationStatus::kDegenerate;
    return res;
  }

  // Gauss-Newton on the normalised reprojection error.
  for (int it = 0; it < o.refinement_iterations; ++it) {
    Mat3 H = Mat3::Zero();
    Vec3 g = Vec3::Zero();
    bool ok = true;
    for (std::size_t i = 0; i < n && ok; ++i) {
      const Vec3 q = Rt[i] * (p - T_w_c[i].translation());
      if (!(q.z() > 1e-6)) {
        ok = false;
        break;
      }
      const double iz = 1.0 / q.z();
      const Vec2 e(q.x() * iz - xy[i].x(), q.y() * iz - xy[i].y());
      MatRC<2, 3> Jq;
      Jq << iz, 0.0, -q.x() * iz * iz, 0.0, iz, -q.y() * iz * iz;
      const MatRC<2, 3> J = Jq * Rt[i];
      H += J.transpose() * J;
      g += J.transpose() * e;
    }
    if (!ok) break;  // judged below
    const Vec3 step = H.ldlt().solve(-g);
    if (!step.allFinite()) break;
    p += step;
    // Converged well below the noise: a landmark off its optimum by d changes a structureless
    // factor's residual by O(|d|^2) only (its null-space projection cancels the first order).
    if (step.norm() < o.step_tolerance * (p - T_w_c[0].translation()).norm()) break;
  }

  res.p_w = p;
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 q = Rt[i] * (p - T_w_c[i].translation());
    if (!(q.z() > 1e-6)) {
      res.status = TriangulationStatus::kBehindCamera;
      return res;
    }
    const double err = (Vec2(q.x() / q.z(), q.y() / q.z()) - xy[i]).norm();
    res.max_reprojection_error = std::max(res.max_reprojection_error, err);
  }
  if (!p.allFinite()) {
    res.status = TriangulationStatus::kDegenerate;
  } else if ((p - T_w_c[0].translation()).norm() > o.max_distance) {
    res.status = TriangulationStatus::kTooFar;
  } else if (res.max_reprojection_error > o.max_reprojection_error) {
    res.status = TriangulationStatus::kOutlier;
  } else {
    res.status = TriangulationStatus::kValid;
  }
  return res;
}

}  // namespace mvio
