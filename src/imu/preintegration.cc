#include <cmath>

#include <fmt/format.h>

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

PreintegratedImu::PreintegratedImu(const ImuParams& params, const ImuBias& bias_hat)
    : params_(params) {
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
  J_R_bg_.setZero();
  J_v_bg_.setZero();
  J_v_ba_.setZero();
  J_p_bg_.setZero();
  J_p_ba_.setZero();
}

void PreintegratedImu::integrate(const Vec3& omega_b, const Vec3& acc_b, double dt) {
  checkReading(omega_b, acc_b, dt);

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
  // First X = A Sigma by block rows, then Sigma' = X A^T by block columns.
  {
    const Mat3 D = dRk.transpose();
    const Mat3 Av = -dt * Ra;
    Mat9 X;
    const auto S_r = cov_.topRows<3>();
    const auto S_v = cov_.middleRows<3>(3);
    const auto S_p = cov_.bottomRows<3>();
    const Eigen::Matrix<double, 3, 9> AvS = Av * S_r;
    X.topRows<3>().noalias() = D * S_r;
    X.middleRows<3>(3) = AvS + S_v;
    X.bottomRows<3>() = (0.5 * dt) * AvS + dt * S_v + S_p;

    const Eigen::Matrix<double, 9, 3> XrAvT = X.leftCols<3>() * Av.transpose();
    cov_.leftCols<3>().noalias() = X.leftCols<3>() * D.transpose();
    cov_.middleCols<3>(3) = XrAvT + X.middleCols<3>(3);
    cov_.rightCols<3>() = (0.5 * dt) * XrAvT + dt * X.middleCols<3>(3) + X.rightCols<3>();

    // + B Sigma_eta B^T with B = [Jr dt, 0; 0, dR dt; 0, dR dt^2/2] and Sigma_eta =
    // diag(sg^2, sa^2)/dt. Since dR dR^T = I the accelerometer part is a multiple of I.
    const double gyro_var_dt2 = params_.gyroDiscreteVariance(dt) * dt2;  // (Jr dt) S (Jr dt)^T
    const double sa2dt = params_.accelDiscreteVariance(dt) * dt2;        // (dR dt) S (dR dt)^T
    cov_.topLeftCorner<3, 3>().noalias() += gyro_var_dt2 * (Jr * Jr.transpose());
    cov_.block<3, 3>(3, 3).diagonal().array() += sa2dt;
    cov_.block<3, 3>(3, 6).diagonal().array() += 0.5 * dt * sa2dt;
    cov_.block<3, 3>(6, 3).diagonal().array() += 0.5 * dt * sa2dt;
    cov_.block<3, 3>(6, 6).diagonal().array() += 0.25 * dt2 * sa2dt;
    // Keep Sigma exactly symmetric against rounding.
    cov_ = 0.5 * (cov_ + cov_.transpose()).eval();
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
