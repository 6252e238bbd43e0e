#pragma once
/// Preintegrated IMU factor (Knowl 2 and 5) and bias random-walk factor (Knowl 7, item 3).
/// Thin adapters: the math is in imu/preintegration.h; these bind keys and noise models.
#include <mvio/graph/factor.h>
#include <mvio/imu/preintegration.h>

namespace mvio {

/// Residual [r_dR, r_dv, r_dp] between (T_w_bi, v_i, T_w_bj, v_j, b_i), whitened by the
/// preintegrated covariance Sigma_ij.
class ImuFactor : public TypedFactor<ImuFactor, 9, Pose3, Vec3, Pose3, Vec3, ImuBias> {
 public:
  /// InputError if `pim` holds fewer than 2 samples (its covariance is then singular).
  ImuFactor(Key pose_i, Key vel_i, Key pose_j, Key vel_j, Key bias_i, PreintegratedImu pim);

  const PreintegratedImu& preintegrated() const { return pim_; }

  Vec9 evaluate(const Pose3& T_i, const Vec3& v_i, const Pose3& T_j, const Vec3& v_j,
                const ImuBias& b_i, Mat96* J_Ti, Mat93* J_vi, Mat96* J_Tj, Mat93* J_vj,
                Mat96* J_bi) const {
    return pim_.residual(T_i, v_i, T_j, v_j, b_i, J_Ti, J_vi, J_Tj, J_vj, J_bi);
  }

 private:
  PreintegratedImu pim_;
};

/// The IMU factor and the bias random walk as one factor, so that the bias walking inside
/// the interval is accounted for: r = [r_dR, r_dv, r_dp, b_j - b_i] between
/// (T_w_bi, v_i, T_w_bj, v_j, b_i, b_j), whitened by PreintegratedImu::combinedCovariance().
/// Replaces an ImuFactor plus a BiasRandomWalkFactor on the same interval.
class CombinedImuFactor : public TypedFactor<CombinedImuFactor, 15, Pose3, Vec3, Pose3, Vec3,
                                             ImuBias, ImuBias> {
 public:
  /// InputError if `pim` holds fewer than 2 samples or was not built with
  /// ImuCovariance::kWithBiasRandomWalk.
  CombinedImuFactor(Key pose_i, Key vel_i, Key pose_j, Key vel_j, Key bias_i, Key bias_j,
                    PreintegratedImu pim);

  const PreintegratedImu& preintegrated() const { return pim_; }

  Vec15 evaluate(const Pose3& T_i, const Vec3& v_i, const Pose3& T_j, const Vec3& v_j,
                 const ImuBias& b_i, const ImuBias& b_j, MatRC<15, 6>* J_Ti, MatRC<15, 3>* J_vi,
                 MatRC<15, 6>* J_Tj, MatRC<15, 3>* J_vj, MatRC<15, 6>* J_bi,
                 MatRC<15, 6>* J_bj) const;

 private:
  PreintegratedImu pim_;
};

/// r = b_j - b_i (order [b_g, b_a]) with covariance dt_ij diag(sigma_bg^2 I, sigma_ba^2 I).
class BiasRandomWalkFactor : public TypedFactor<BiasRandomWalkFactor, 6, ImuBias, ImuBias> {
 public:
  BiasRandomWalkFactor(Key bias_i, Key bias_j, double dt_ij, const ImuParams& params);

  Vec6 evaluate(const ImuBias& b_i, const ImuBias& b_j, Mat6* J_bi, Mat6* J_bj) const {
    if (J_bi) *J_bi = -Mat6::Identity();
    if (J_bj) J_bj->setIdentity();
    return b_j.vector() - b_i.vector();
  }
};

/// A prior on one variable: r = local(prior, x), Jacobian through the retraction of x.
template <class T>
class PriorFactor : public TypedFactor<PriorFactor<T>, Manifold<T>::kDim, T> {
 public:
  static constexpr int kDim = Manifold<T>::kDim;
  PriorFactor(Key key, const T& prior, NoiseModel noise)
      : TypedFactor<PriorFactor<T>, kDim, T>({key}, std::move(noise)), prior_(prior) {}

  const T& prior() const { return prior_; }
  VecN<kDim> evaluate(const T& x, MatRC<kDim, kDim>* J_x) const {
    return localWithJacobian(prior_, x, J_x);
  }

 private:
  T prior_;
};

/// A relative-pose measurement Z ~ T_i^-1 T_j (odometry, loop closures):
/// r = local(Z, T_i^-1 T_j) = [Log(R_Z^T R_i^T R_j), R_Z^T (R_i^T (p_j - p_i) - p_Z)], with
/// Jacobians through the Pose3 retraction of both poses.
class PoseBetweenFactor : public TypedFactor<PoseBetweenFactor, 6, Pose3, Pose3> {
 public:
  PoseBetweenFactor(Key pose_i, Key pose_j, const Pose3& Z, NoiseModel noise)
      : TypedFactor({pose_i, pose_j}, std::move(noise)), Z_(Z) {}
  const Pose3& measured() const { return Z_; }
  Vec6 evaluate(const Pose3& T_i, const Pose3& T_j, Mat6* J_i, Mat6* J_j) const;

 private:
  Pose3 Z_;
};

/// A prior on a full keyframe state (pose, velocity, bias), with a 15x15 covariance in the
/// order [dphi, dp, dv, db_g, db_a] so that the blocks may be correlated.
class StatePriorFactor : public TypedFactor<StatePriorFactor, 15, Pose3, Vec3, ImuBias> {
 public:
  StatePriorFactor(Key pose, Key vel, Key bias, const Pose3& T_prior, const Vec3& v_prior,
                   const ImuBias& b_prior, const Mat15& covariance);

  Vec15 evaluate(const Pose3& T, const Vec3& v, const ImuBias& b, MatRC<15, 6>* J_T,
                 MatRC<15, 3>* J_v, MatRC<15, 6>* J_b) const;

 private:
  Pose3 T_prior_;
  Vec3 v_prior_;
  ImuBias b_prior_;
};

}  // namespace mvio
