#include <algorithm>
#include <cmath>

#include <Eigen/QR>

#include <mvio/core/assert.h>
#include <mvio/factors/structureless_vision_factor.h>

namespace mvio {

StructurelessVisionFactor::StructurelessVisionFactor(std::vector<Key> pose_keys,
                                                     std::vector<Vec2> xy, double sigma,
                                                     const Pose3& T_b_c,
                                                     const TriangulationOptions& options)
    : Factor(pose_keys,
             NoiseModel::isotropic(std::max<int>(1, 2 * static_cast<int>(xy.size()) - 3), 1.0)),
      xy_(std::move(xy)),
      sigma_(sigma),
      T_b_c_(T_b_c),
      options_(options) {
  MVIO_ASSERT(xy_.size() >= 2, "a structureless factor needs at least 2 observations, got {}",
              xy_.size());
  MVIO_ASSERT(keys().size() == xy_.size(), "{} keys for {} observations", keys().size(),
              xy_.size());
  MVIO_ASSERT(std::isfinite(sigma_) && sigma_ > 0.0, "observation sigma must be positive");
  for (const Vec2& z : xy_) MVIO_ASSERT(z.allFinite(), "non-finite observation");
  std::vector<Key> sorted = keys();
  std::sort(sorted.begin(), sorted.end());
  MVIO_ASSERT(std::adjacent_find(sorted.begin(), sorted.end()) == sorted.end(),
              "a landmark is observed at most once per keyframe");
}

StructurelessVisionFactor::Blocks StructurelessVisionFactor::linearizeBlocks(
    const Values& x) const {
  const std::size_t n = xy_.size();
  std::vector<Pose3> T_w_b(n), T_w_c(n);
  for (std::size_t i = 0; i < n; ++i) {
    T_w_b[i] = x.at<Pose3>(keys()[i]);
    T_w_c[i] = T_w_b[i] * T_b_c_;
  }
  Blocks B;
  B.landmark = triangulate(T_w_c, xy_, options_);
  if (!B.landmark.valid()) return B;
  const Vec3& p = B.landmark.p_w;
  const Mat3 R_cb = T_b_c_.rotation().matrix().transpose();
  B.F.resize(n);
  B.E.resize(n);
  B.e.resize(n);
  const double w = 1.0 / sigma_;
  for (std::size_t i = 0; i < n; ++i) {
    const Mat3 R_bw = T_w_b[i].rotation().matrix().transpose();
    const Vec3 q = R_bw * (p - T_w_b[i].translation());  // point in the body frame
    const Vec3 pc = R_cb * (q - T_b_c_.translation());   // point in the camera frame
    const double iz = 1.0 / pc.z();
    MatRC<2, 3> Jpi;  // d (x/z, y/z) / d p_c
    Jpi << iz, 0.0, -pc.x() * iz * iz, 0.0, iz, -pc.y() * iz * iz;
    const MatRC<2, 3> JpiR = w * (Jpi * R_cb);
    B.e[i] = w * (Vec2(pc.x() * iz, pc.y() * iz) - xy_[i]);
    // q(R Exp(dphi), t + R dt) = q + hat(q) dphi - dt.
    B.F[i].leftCols<3>() = JpiR * hat(q);
    B.F[i].rightCols<3>() = -JpiR;
    B.E[i] = JpiR * R_bw;
  }
  return B;
}

StructurelessVisionFactor::Linearization StructurelessVisionFactor::linearizeFull(
    const Values& x) const {
  const std::size_t n = xy_.size();
  const Blocks B = linearizeBlocks(x);
  Linearization L;
  L.landmark = B.landmark;
  if (!L.landmark.valid()) return L;
  L.e.resize(2 * n);
  L.F = MatX::Zero(2 * n, 6 * n);
  L.E.resize(2 * n, 3);
  for (std::size_t i = 0; i < n; ++i) {
    L.e.segment<2>(2 * i) = B.e[i];
    L.F.block<2, 6>(2 * i, 6 * i) = B.F[i];
    L.E.block<2, 3>(2 * i, 0) = B.E[i];
  }
  return L;
}

VecX StructurelessVisionFactor::unwhitenedError(const Values& x, std::vector<MatX>* J) const {
  const std::size_t n = xy_.size();
  const int m = residualDim();
  const Linearization L = linearizeFull(x);
  last_ = L.landmark;
  VecX r = VecX::Zero(m);
  if (J) J->assign(n, MatX::Zero(m, 6));
  if (!L.landmark.valid()) return r;
  // Left null space of E by Householder QR, E = Q [R; 0]: the last 2n - 3 rows of Q^T e and
  // Q^T F are E_perp^T e and E_perp^T F. Q^T is applied as Householder reflections, never
  // formed (it is 2n x 2n).
  Eigen::HouseholderQR<MatX> qr(L.E);
  MatX eF(2 * n, 1 + 6 * n);
  eF.col(0) = L.e;
  eF.rightCols(6 * n) = L.F;
  eF.applyOnTheLeft(qr.householderQ().adjoint());
  r = eF.col(0).tail(m);
  if (J) {
    for (std::size_t i = 0; i < n; ++i) (*J)[i] = eF.block(3, 1 + 6 * i, m, 6);
  }
  if (!r.allFinite()) {  // not expected after a valid triangulation; never pass NaN on
    last_.status = TriangulationStatus::kDegenerate;
    r.setZero();
    if (J) J->assign(n, MatX::Zero(m, 6));
  }
  return r;
}

bool StructurelessVisionFactor::linearizeHessian(const Values& x, MatX* H, VecX* g) const {
  const std::size_t n = xy_.size();
  const Blocks B = linearizeBlocks(x);
  last_ = B.landmark;
  if (!B.landmark.valid()) {  // no information
    H->setZero(6 * n, 6 * n);
    g->setZero(6 * n);
    return true;
  }
  Mat3 EtE = Mat3::Zero();
  Vec3 Ete = Vec3::Zero();
  std::vector<MatRC<6, 3>> FtE(n);
  for (std::size_t i = 0; i < n; ++i) {
    EtE += B.E[i].transpose() * B.E[i];
    Ete += B.E[i].transpose() * B.e[i];
    FtE[i] = B.F[i].transpose() * B.E[i];
  }
  const Mat3 M = EtE.inverse();
  const Vec3 MEte = M * Ete;
  // Every block is written once (no zeroing of the 6n x 6n matrix first); the upper
  // triangle is the transpose of the lower one.
  H->resize(6 * n, 6 * n);
  g->resize(6 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const MatRC<6, 3> FtEM = FtE[i] * M;
    g->segment<6>(6 * i) = FtE[i] * MEte - B.F[i].transpose() * B.e[i];
    for (std::size_t j = 0; j < i; ++j) {
      const Mat6 Hij = -FtEM * FtE[j].transpose();
      H->block<6, 6>(6 * i, 6 * j) = Hij;
      H->block<6, 6>(6 * j, 6 * i) = Hij.transpose();
    }
    H->block<6, 6>(6 * i, 6 * i) = B.F[i].transpose() * B.F[i] - FtEM * FtE[i].transpose();
  }
  if (robustLoss().type != RobustLoss::Type::kNone) {
    // ||E_perp^T e||^2 = e^T e - (E^T e)^T M (E^T e).
    double ete = 0.0;
    for (const Vec2& ei : B.e) ete += ei.squaredNorm();
    const double e2 = std::max(0.0, ete - Ete.dot(MEte));
    const double w = robustLoss().weight(std::sqrt(e2));
    *H *= w;
    *g *= w;
  }
  if (!std::isfinite(H->sum()) || !std::isfinite(g->sum())) {  // a NaN or inf anywhere
    last_.status = TriangulationStatus::kDegenerate;
    H->setZero();
    g->setZero();
  }
  return true;
}

}  // namespace mvio
