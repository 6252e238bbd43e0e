#include <cmath>
#include <type_traits>

#include <fmt/format.h>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/imu/preintegration.h>

namespace mvio {
namespace {

// Re-orthonormalise dR every this many steps: a product of n rotations drifts from SO(3) by
// about n * 1e-16, so this keeps it at rounding level at negligible cost.
constexpr int kNormalizeEvery = 64;

void checkReading(const Vec3& omega_b, const Vec3& acc_b, double dt) {
  constexpr const char* kWhere = "PreintegratedImu::integrate";
  if (!std::isfinite(dt) || dt <= 0.0) {
    throw InputError(kWhere, 0, "dt", fmt::format("must be finite and > 0 s, got {}", dt));
  }
  if (!omega_b.allFinite()) {
    throw InputError(kWhere, 0, "omega_b",
                     fmt::format("non-finite angular velocity ({}, {}, {})", omega_b.x(),
                                 omega_b.y(), omega_b.z()));
  }
  if (!acc_b.allFinite()) {
    throw InputError(
        kWhere, 0, "acc_b",
        fmt::format("non-finite acceleration ({}, {}, {})", acc_b.x(), acc_b.y(), acc_b.z()));
  }
}

}  // namespace

PreintegratedImu::PreintegratedImu(const ImuParams& params, const ImuBias& bias_hat,
                                   ImuCovariance model)
    : params_(params), model_(model) {
  params_.validateOrThrow("PreintegratedImu");
  reset(bias_hat);
}

void PreintegratedImu::reset(const ImuBias& bias_hat) {
  if (!bias_hat.vector().allFinite()) {
    throw InputError("PreintegratedImu", 0, "bias_hat",
                     "the bias linearisation point is not finite");
  }
  bias_hat_ = bias_hat;
  dt_ij_ = 0.0;
  num_samples_ = 0;
  dR_.setIdentity();
  dv_.setZero();
  dp_.setZero();
  cov_.setZero();
  walk_cov_.setZero();
  cross_.setZero();
  J_R_bg_.setZero();
  J_v_bg_.setZero();
  J_v_ba_.setZero();
  J_p_bg_.setZero();
  J_p_ba_.setZero();
}

void PreintegratedImu::integrate(const Vec3& omega_b, const Vec3& acc_b, double dt,
                                 double extra_gyro_variance, double extra_accel_variance) {
  checkReading(omega_b, acc_b, dt);
  if (!(extra_gyro_variance >= 0.0) || !(extra_accel_variance >= 0.0) ||
      !std::isfinite(extra_gyro_variance) || !std::isfinite(extra_accel_variance)) {
    throw InputError("PreintegratedImu::integrate", 0, "extra_variance",
                     fmt::format("extra variances {} and {} must be finite and non-negative",
                                 extra_gyro_variance, extra_accel_variance));
  }

  const Vec3 w = omega_b - bias_hat_.gyro();
  const Vec3 a = acc_b - bias_hat_.acc();
  Mat3 dRk, Jr;  // Exp(w dt) = dR_{k,k+1} and Jr^k
  expMapAndRightJacobian(w * dt, &dRk, &Jr);

  const double dt2 = dt * dt;
  const Mat3 Ra = dR_ * hat(a);  // dR_ik a^
  const Vec3 Rav = dR_ * a;      // dR_ik a

  // --- Covariance (Knowl 3), with the block structure of A written out:
  //   A = [ D      0     0 ]    D  = dR_{k,k+1}^T
  //       [ Av     I     0 ]    Av = -dR_ik a^ dt
  //       [ Av dt/2 dt I  I ]
  // Sigma' = A Sigma A^T = (A (A Sigma)^T)^T for a symmetric Sigma, each product by block rows.
  const Mat3 D = dRk.transpose();
  const Mat3 Av = -dt * Ra;
  const auto applyA = [&](const auto& S) {
    using M = std::decay_t<decltype(S)>;
    M X;
    const auto S_r = S.template topRows<3>();
    const auto S_v = S.template middleRows<3>(3);
    const auto S_p = S.template bottomRows<3>();
    const Eigen::Matrix<double, 3, M::ColsAtCompileTime> AvS = Av * S_r;
    X.template topRows<3>().noalias() = D * S_r;
    X.template middleRows<3>(3) = AvS + S_v;
    X.template bottomRows<3>() = (0.5 * dt) * AvS + dt * S_v + S_p;
    return X;
  };
  // B Sigma B^T for B = [Jr dt, 0; 0, dR dt; 0, dR dt^2/2] (the map of Knowl 3 of a
  // per-axis gyro / accelerometer rate error) and Sigma = diag(vg I, va I): since
  // dR dR^T = I the accelerometer part is a multiple of I.
  const auto addRateNoise = [&](Mat9& S, double vg, double va) {
    const double gd = vg * dt2, ad = va * dt2;
    S.topLeftCorner<3, 3>().noalias() += gd * (Jr * Jr.transpose());
    S.block<3, 3>(3, 3).diagonal().array() += ad;
    S.block<3, 3>(3, 6).diagonal().array() += 0.5 * dt * ad;
    S.block<3, 3>(6, 3).diagonal().array() += 0.5 * dt * ad;
    S.block<3, 3>(6, 6).diagonal().array() += 0.25 * dt2 * ad;
  };
  const auto symmetrised = [](const Mat9& S) -> Mat9 { return 0.5 * (S + S.transpose()); };

  if (model_ == ImuCovariance::kWithBiasRandomWalk) {
    // The rate error of this step is db_k + eta_k, where db_k = b_k - b_i is the bias
    // random walk since keyframe i (variance t_ik sigma_bw^2 per axis), correlated with
    // the previous steps' db through cross_ = Cov(r, db_k). With G = -B (the step's bias
    // sensitivity, as in the Jacobian recursion below):
    //   W'     = A W A^T + A C G^T + G C^T A^T + G Sigma_bb G^T
    //   C'     = A C + G Sigma_bb
    const double vbg = params_.gyroBiasStepVariance(dt_ij_);
    const double vba = params_.accelBiasStepVariance(dt_ij_);
    const Eigen::Matrix<double, 9, 6> Y = applyA(cross_);  // A C
    Mat9 Z;                                                 // A C G^T
    Z.leftCols<3>().noalias() = (-dt) * Y.leftCols<3>() * Jr.transpose();
    Z.middleCols<3>(3).noalias() = (-dt) * Y.rightCols<3>() * dR_.transpose();
    Z.rightCols<3>() = (0.5 * dt) * Z.middleCols<3>(3);
    Mat9 W = applyA(Mat9(applyA(walk_cov_).transpose()));
    W += Z + Z.transpose();
    addRateNoise(W, vbg, vba);
    walk_cov_ = symmetrised(W);
    cross_ = Y;
    cross_.topLeftCorner<3, 3>().noalias() -= (dt * vbg) * Jr;
    cross_.block<3, 3>(3, 3).noalias() -= (dt * vba) * dR_;
    cross_.block<3, 3>(6, 3).noalias() -= (0.5 * dt2 * vba) * dR_;
  }
  {
    Mat9 S = applyA(Mat9(applyA(cov_).transpose()));
    // + B Sigma_eta B^T with Sigma_eta = diag(sg^2, sa^2) / dt (Knowl 3).
    addRateNoise(S, params_.gyroDiscreteVariance(dt) + extra_gyro_variance,
                 params_.accelDiscreteVariance(dt) + extra_accel_variance);
    // Keep Sigma exactly symmetric against rounding.
    cov_ = symmetrised(S);
  }

  // --- Bias Jacobians (Knowl 4). Each uses the values at k, so update p, then v, then R.
  const Mat3 RaJ = Ra * J_R_bg_;
  J_p_ba_ += dt * J_v_ba_ - (0.5 * dt2) * dR_;
  J_p_bg_ += dt * J_v_bg_ - (0.5 * dt2) * RaJ;
  J_v_ba_ -= dt * dR_;
  J_v_bg_ -= dt * RaJ;
  J_R_bg_ = (dRk.transpose() * J_R_bg_).eval() - dt * Jr;

  // --- Increments (Knowl 2).
  dp_ += dt * dv_ + (0.5 * dt2) * Rav;
  dv_ += dt * Rav;
  dR_ = (dR_ * dRk).eval();
  dt_ij_ += dt;
  ++num_samples_;
  if (num_samples_ % kNormalizeEvery == 0)
    dR_ = SO3::fromQuaternion(Eigen::Quaterniond(dR_)).matrix();
}

Mat15 PreintegratedImu::combinedCovariance() const {
  MVIO_ASSERT(model_ == ImuCovariance::kWithBiasRandomWalk,
              "combinedCovariance() needs a PreintegratedImu built with "
              "ImuCovariance::kWithBiasRandomWalk");
  Mat15 S;
  S.topLeftCorner<9, 9>() = cov_ + walk_cov_;
  S.topRightCorner<9, 6>() = cross_;
  S.bottomLeftCorner<6, 9>() = cross_.transpose();
  S.bottomRightCorner<6, 6>() = params_.biasRandomWalkCovariance(dt_ij_);
  return S;
}

PreintegratedDelta PreintegratedImu::biasCorrectedDelta(const ImuBias& b) const {
  const Vec3 dbg = b.gyro() - bias_hat_.gyro();
  const Vec3 dba = b.acc() - bias_hat_.acc();
  return {SO3::fromQuaternion(Eigen::Quaterniond(dR_ * expMap(J_R_bg_ * dbg))),
          dv_ + J_v_bg_ * dbg + J_v_ba_ * dba, dp_ + J_p_bg_ * dbg + J_p_ba_ * dba};
}

NavState PreintegratedImu::predict(const NavState& x_i, const ImuBias& b_i) const {
  const PreintegratedDelta d = biasCorrectedDelta(b_i);
  const SO3& R_i = x_i.rotation();
  const Vec3& g = params_.gravity_w;
  const double t = dt_ij_;
  return NavState(R_i * d.R, x_i.position() + t * x_i.velocity() + (0.5 * t * t) * g + R_i * d.p,
                  x_i.velocity() + t * g + R_i * d.v);
}

Vec9 PreintegratedImu::residual(const Pose3& T_w_bi, const Vec3& v_i, const Pose3& T_w_bj,
                                const Vec3& v_j, const ImuBias& b_i, Mat96* J_r_Ti, Mat93* J_r_vi,
                                Mat96* J_r_Tj, Mat93* J_r_vj, Mat96* J_r_bi) const {
  const Vec3 dbg = b_i.gyro() - bias_hat_.gyro();
  const Vec3 dba = b_i.acc() - bias_hat_.acc();
  const Mat3& Ri = T_w_bi.rotation().matrix();
  const Mat3& Rj = T_w_bj.rotation().matrix();
  const Mat3 RiT = Ri.transpose();
  const Vec3& g = params_.gravity_w;
  const double t = dt_ij_;

  // Bias-corrected rotation increment dR Exp(J_R_bg dbg).
  const Vec3 phi_c = J_R_bg_ * dbg;
  const Mat3 Exp_c = expMap(phi_c);
  const Mat3 RiTRj = RiT * Rj;
  const Mat3 E = (dR_ * Exp_c).transpose() * RiTRj;  // Exp(r_R)
  const Vec3 r_R = logMap(E);

  const Vec3 dV = RiT * (v_j - v_i - t * g);
  const Vec3 dP = RiT * (T_w_bj.translation() - T_w_bi.translation() - t * v_i - (0.5 * t * t) * g);

  Vec9 r;
  r.head<3>() = r_R;
  r.segment<3>(3) = dV - (dv_ + J_v_bg_ * dbg + J_v_ba_ * dba);
  r.tail<3>() = dP - (dp_ + J_p_bg_ * dbg + J_p_ba_ * dba);

  if (!(J_r_Ti || J_r_vi || J_r_Tj || J_r_vj || J_r_bi)) return r;

  const Mat3 JrInv = rightJacobianInverse(r_R);
  if (J_r_Ti) {
    J_r_Ti->setZero();
    J_r_Ti->block<3, 3>(0, 0).noalias() = -JrInv * RiTRj.transpose();
    J_r_Ti->block<3, 3>(3, 0) = hat(dV);
    J_r_Ti->block<3, 3>(6, 0) = hat(dP);
    J_r_Ti->block<3, 3>(6, 3) = -Mat3::Identity();
  }
  if (J_r_vi) {
    J_r_vi->topRows<3>().setZero();
    J_r_vi->middleRows<3>(3) = -RiT;
    J_r_vi->bottomRows<3>() = -t * RiT;
  }
  if (J_r_Tj) {
    J_r_Tj->setZero();
    J_r_Tj->block<3, 3>(0, 0) = JrInv;
    J_r_Tj->block<3, 3>(6, 3) = RiTRj;
  }
  if (J_r_vj) {
    J_r_vj->topRows<3>().setZero();
    J_r_vj->middleRows<3>(3) = RiT;
    J_r_vj->bottomRows<3>().setZero();
  }
  if (J_r_bi) {
    J_r_bi->block<3, 3>(0, 0).noalias() = -JrInv * E.transpose() * rightJacobian(phi_c) * J_R_bg_;
    J_r_bi->block<3, 3>(0, 3).setZero();
    J_r_bi->block<3, 3>(3, 0) = -J_v_bg_;
    J_r_bi->block<3, 3>(3, 3) = -J_v_ba_;
    J_r_bi->block<3, 3>(6, 0) = -J_p_bg_;
    J_r_bi->block<3, 3>(6, 3) = -J_p_ba_;
  }
  return r;
}

}  // namespace mvio
