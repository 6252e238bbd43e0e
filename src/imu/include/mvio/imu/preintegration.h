#pragma once
/// On-manifold IMU preintegration (paper Section VI; Knowl 1-5).
///
/// Between keyframes i and j the readings are summarised, at a bias linearisation point
/// b_hat, by the increments dR_ij, dv_ij, dp_ij (Knowl 2), their 9x9 covariance in the order
/// [dphi, dv, dp] (Knowl 3) and the Jacobians of the increments with respect to the bias
/// (Knowl 4), so that a change of bias is applied to first order without integrating again.
/// Each reading is held constant over its interval dt (zero-order hold), as in the paper.
#include <mvio/geometry/nav_state.h>
#include <mvio/imu/imu_params.h>
#include <mvio/imu/imu_types.h>

namespace mvio {

/// Preintegrated increments corrected for a bias (Knowl 4).
struct PreintegratedDelta {
  SO3 R;   ///< dR_ij
  Vec3 v;  ///< dv_ij [m/s], frame i
  Vec3 p;  ///< dp_ij [m], frame i
};

/// What the propagated covariance accounts for.
enum class ImuCovariance {
  /// The white measurement noise only (Knowl 3): the bias is constant over the interval.
  /// Pairs with a separate bias random-walk factor (ImuFactor + BiasRandomWalkFactor).
  kMeasurementNoise,
  /// Also the bias random walk inside the interval and its correlation with the bias change
  /// b_j - b_i: the joint 15x15 covariance of combinedCovariance(), for CombinedImuFactor.
  /// About twice the cost per step.
  kWithBiasRandomWalk,
};

class PreintegratedImu {
 public:
  /// `params` are validated (InputError if invalid); `bias_hat` is the linearisation point.
  explicit PreintegratedImu(const ImuParams& params, const ImuBias& bias_hat = ImuBias(),
                            ImuCovariance model = ImuCovariance::kMeasurementNoise);

  /// Adds one reading held over `dt` seconds: updates the increments, the covariance
  /// (Knowl 3: Sigma <- A Sigma A^T + B Sigma_eta B^T) and the bias Jacobians (Knowl 4).
  /// Throws InputError for dt <= 0 or non-finite input; the state is then unchanged.
  /// `extra_gyro_variance`, `extra_accel_variance` [(rad/s)^2, (m/s^2)^2]: white noise on
  /// this step's rates on top of the densities' sigma^2 / dt, for a reading that was not
  /// measured but held across a gap (its error is the motion's change over the gap).
  void integrate(const Vec3& omega_b, const Vec3& acc_b, double dt,
                 double extra_gyro_variance = 0.0, double extra_accel_variance = 0.0);

  /// Clears the increments and sets a new bias linearisation point.
  void reset(const ImuBias& bias_hat);
  void reset() { reset(bias_hat_); }

  const ImuParams& params() const { return params_; }
  const ImuBias& biasHat() const { return bias_hat_; }
  double dt() const { return dt_ij_; }  ///< dt_ij [s]
  int numSamples() const { return num_samples_; }

  const Mat3& deltaR() const { return dR_; }  ///< dR_ij at b_hat
  const Vec3& deltaV() const { return dv_; }  ///< dv_ij at b_hat [m/s]
  const Vec3& deltaP() const { return dp_; }  ///< dp_ij at b_hat [m]
  /// Sigma_ij, order [dphi, dv, dp], of the white measurement noise alone (Knowl 3).
  const Mat9& covariance() const { return cov_; }
  ImuCovariance covarianceModel() const { return model_; }
  /// The covariance of the combined residual [r_dR, r_dv, r_dp, b_j - b_i] at the true
  /// states (order [dphi, dv, dp, b_g, b_a]): the bias walks from b_i during the interval,
  /// which adds to the top-left 9x9 block and correlates it with the bias change. Only
  /// with ImuCovariance::kWithBiasRandomWalk (asserted).
  Mat15 combinedCovariance() const;

  /// d dR/d b_g: dR(b_hat + db) ~= dR(b_hat) Exp(J_R_bg db_g). (d dR/d b_a = 0.)
  const Mat3& J_R_bg() const { return J_R_bg_; }
  const Mat3& J_v_bg() const { return J_v_bg_; }  ///< d dv/d b_g
  const Mat3& J_v_ba() const { return J_v_ba_; }  ///< d dv/d b_a
  const Mat3& J_p_bg() const { return J_p_bg_; }  ///< d dp/d b_g
  const Mat3& J_p_ba() const { return J_p_ba_; }  ///< d dp/d b_a

  /// The increments corrected to first order for bias `b` (Knowl 4).
  PreintegratedDelta biasCorrectedDelta(const ImuBias& b) const;

  /// The state at j from the state at i and the bias at i (inverse of the model of Knowl 2):
  /// R_j = R_i dR, v_j = v_i + g dt + R_i dv, p_j = p_i + v_i dt + g dt^2/2 + R_i dp.
  NavState predict(const NavState& x_i, const ImuBias& b_i) const;

  /// The residual r = [r_dR, r_dv, r_dp] of Knowl 2 (unwhitened) and, for each non-null
  /// pointer, its Jacobian (Knowl 5) with respect to the right perturbation of that variable:
  /// poses [dphi, dp] (R <- R Exp(dphi), p <- p + R dp), velocities additive in the world
  /// frame, bias [db_g, db_a] additive.
  Vec9 residual(const Pose3& T_w_bi, const Vec3& v_i, const Pose3& T_w_bj, const Vec3& v_j,
                const ImuBias& b_i, Mat96* J_r_Ti = nullptr, Mat93* J_r_vi = nullptr,
                Mat96* J_r_Tj = nullptr, Mat93* J_r_vj = nullptr, Mat96* J_r_bi = nullptr) const;

 private:
  ImuParams params_;
  ImuCovariance model_;
  ImuBias bias_hat_;
  double dt_ij_ = 0.0;
  int num_samples_ = 0;
  Mat3 dR_;
  Vec3 dv_;
  Vec3 dp_;
  Mat9 cov_;
  Mat9 walk_cov_;                      ///< the bias walk's part of Cov(r) (kWithBiasRandomWalk)
  Eigen::Matrix<double, 9, 6> cross_;  ///< Cov(r, b_k - b_i) (kWithBiasRandomWalk)
  Mat3 J_R_bg_, J_v_bg_, J_v_ba_, J_p_bg_, J_p_ba_;
};

}  // namespace mvio
