#include <fmt/format.h>

#include <mvio/core/error.h>
#include <mvio/factors/imu_factor.h>

namespace mvio {

namespace {

// With one held sample dp = dv dt / 2 exactly, so Sigma_ij has rank 6: refuse it clearly.
const PreintegratedImu& checkedForFactor(const PreintegratedImu& pim) {
  if (pim.numSamples() < 2) {
    throw InputError("ImuFactor", 0, "",
                     fmt::format("a preintegrated IMU factor needs at least 2 IMU samples between "
                                 "the keyframes, got {} (one sample gives a singular covariance)",
                                 pim.numSamples()));
  }
  return pim;
}

}  // namespace

ImuFactor::ImuFactor(Key pose_i, Key vel_i, Key pose_j, Key vel_j, Key bias_i, PreintegratedImu pim)
    : TypedFactor({pose_i, vel_i, pose_j, vel_j, bias_i},
                  NoiseModel::fromCovariance(checkedForFactor(pim).covariance())),
      pim_(std::move(pim)) {}

namespace {
const PreintegratedImu& checkedForCombined(const PreintegratedImu& pim) {
  checkedForFactor(pim);
  if (pim.covarianceModel() != ImuCovariance::kWithBiasRandomWalk) {
    throw InputError("CombinedImuFactor", 0, "",
                     "the preintegration must propagate the bias random walk "
                     "(ImuCovariance::kWithBiasRandomWalk)");
  }
  return pim;
}
}  // namespace

CombinedImuFactor::CombinedImuFactor(Key pose_i, Key vel_i, Key pose_j, Key vel_j, Key bias_i,
                                     Key bias_j, PreintegratedImu pim)
    : TypedFactor({pose_i, vel_i, pose_j, vel_j, bias_i, bias_j},
                  NoiseModel::fromCovariance(checkedForCombined(pim).combinedCovariance())),
      pim_(std::move(pim)) {}

Vec15 CombinedImuFactor::evaluate(const Pose3& T_i, const Vec3& v_i, const Pose3& T_j,
                                  const Vec3& v_j, const ImuBias& b_i, const ImuBias& b_j,
                                  MatRC<15, 6>* J_Ti, MatRC<15, 3>* J_vi, MatRC<15, 6>* J_Tj,
                                  MatRC<15, 3>* J_vj, MatRC<15, 6>* J_bi,
                                  MatRC<15, 6>* J_bj) const {
  Mat96 A_Ti, A_Tj, A_bi;
  Mat93 A_vi, A_vj;
  Vec15 r;
  r.head<9>() = pim_.residual(T_i, v_i, T_j, v_j, b_i, J_Ti ? &A_Ti : nullptr,
                              J_vi ? &A_vi : nullptr, J_Tj ? &A_Tj : nullptr,
                              J_vj ? &A_vj : nullptr, J_bi ? &A_bi : nullptr);
  r.tail<6>() = b_j.vector() - b_i.vector();
  if (J_Ti) *J_Ti << A_Ti, Mat6::Zero();
  if (J_vi) *J_vi << A_vi, MatRC<6, 3>::Zero();
  if (J_Tj) *J_Tj << A_Tj, Mat6::Zero();
  if (J_vj) *J_vj << A_vj, MatRC<6, 3>::Zero();
  if (J_bi) *J_bi << A_bi, -Mat6::Identity();
  if (J_bj) *J_bj << Mat96::Zero(), Mat6::Identity();
  return r;
}

BiasRandomWalkFactor::BiasRandomWalkFactor(Key bias_i, Key bias_j, double dt_ij,
                                           const ImuParams& params)
    : TypedFactor({bias_i, bias_j},
                  NoiseModel::fromCovariance(params.biasRandomWalkCovariance(dt_ij))) {
  MVIO_ASSERT(dt_ij > 0.0, "bias random walk over dt = {} s; need dt > 0", dt_ij);
}

Vec6 PoseBetweenFactor::evaluate(const Pose3& T_i, const Pose3& T_j, Mat6* J_i, Mat6* J_j) const {
  const Mat3& Ri = T_i.rotation().matrix();
  const Mat3& Rj = T_j.rotation().matrix();
  const Mat3 RzT = Z_.rotation().matrix().transpose();
  const Mat3 RiTRj = Ri.transpose() * Rj;
  const Vec3 dp = Ri.transpose() * (T_j.translation() - T_i.translation());
  Vec6 r;
  r.head<3>() = logMap(RzT * RiTRj);
  r.tail<3>() = RzT * (dp - Z_.translation());
  if (J_i || J_j) {
    const Mat3 JrInv = rightJacobianInverse(r.head<3>());
    if (J_i) {
      J_i->setZero();
      J_i->topLeftCorner<3, 3>() = -JrInv * RiTRj.transpose();
      J_i->bottomLeftCorner<3, 3>() = RzT * hat(dp);
      J_i->bottomRightCorner<3, 3>() = -RzT;
    }
    if (J_j) {
      J_j->setZero();
      J_j->topLeftCorner<3, 3>() = JrInv;
      J_j->bottomRightCorner<3, 3>() = RzT * RiTRj;
    }
  }
  return r;
}

StatePriorFactor::StatePriorFactor(Key pose, Key vel, Key bias, const Pose3& T_prior,
                                   const Vec3& v_prior, const ImuBias& b_prior,
                                   const Mat15& covariance)
    : TypedFactor({pose, vel, bias}, NoiseModel::fromCovariance(covariance)),
      T_prior_(T_prior),
      v_prior_(v_prior),
      b_prior_(b_prior) {}

Vec15 StatePriorFactor::evaluate(const Pose3& T, const Vec3& v, const ImuBias& b, MatRC<15, 6>* J_T,
                                 MatRC<15, 3>* J_v, MatRC<15, 6>* J_b) const {
  Vec15 r;
  Mat6 J_pose;
  r.head<6>() = T_prior_.local(T, J_T ? &J_pose : nullptr);
  r.segment<3>(6) = v - v_prior_;
  r.tail<6>() = b.vector() - b_prior_.vector();
  if (J_T) {
    J_T->setZero();
    J_T->topRows<6>() = J_pose;
  }
  if (J_v) {
    J_v->setZero();
    J_v->middleRows<3>(6).setIdentity();
  }
  if (J_b) {
    J_b->setZero();
    J_b->bottomRows<6>().setIdentity();
  }
  return r;
}

}  // namespace mvio
