#pragma once
/// SO(3) against Euler-angle preintegration (Knowl 8, paper Section VIII-A5):
///  - the KL divergence of each method's propagated covariance against the sample
///    covariance of Monte Carlo re-integrations (in its own coordinates), as the relative
///    pitch of the interval nears and passes 90 degrees;
///  - the rotation integration error for a constant angular velocity as a function of the
///    sampling period (exact for SO(3); first order for Euler angles).
#include <cstdint>
#include <random>
#include <vector>

#include <mvio/imu/imu_params.h>

namespace mvio {

struct EulerComparisonParams {
  std::vector<double> pitch_deg{0, 30, 60, 80, 85, 88, 89, 89.5, 89.9, 90.5, 91, 95};
  int runs = 1000;  ///< Monte Carlo runs per pitch
  std::vector<double> periods_s{0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1};
  Vec3 omega = Vec3(0.6, 0.9, -0.7);  ///< constant rate for the integration-error sweep [rad/s]
  ImuParams imu = ImuParams::paperSimulation();
  std::uint64_t seed = 1;
};

struct EulerComparisonResult {
  std::vector<double> pitch_deg, kl_so3, kl_euler;  ///< KL(sample || propagated)
  std::vector<double> period_s, error_so3_deg, error_euler_deg;
};

/// Both preintegrations of constant true readings (omega, acc) over duration_s, re-run
/// `runs` times with sampled white noise: each method's sample covariance (in its own
/// coordinates: [dtheta | dphi, dv, dp]) and its propagated covariance.
struct PreintegrationMonteCarlo {
  Mat9 euler_sample = Mat9::Zero(), so3_sample = Mat9::Zero();
  Mat9 euler_predicted, so3_predicted;
};
PreintegrationMonteCarlo preintegrationMonteCarlo(const ImuParams& imu, const Vec3& omega,
                                                  const Vec3& acc, double duration_s, double dt,
                                                  int runs, std::mt19937_64& rng);

/// KL(N(0, S0) || N(0, S1)) for covariances of equal size.
double klDivergence(const MatX& S0, const MatX& S1);

EulerComparisonResult runEulerComparison(const EulerComparisonParams& p);

}  // namespace mvio
