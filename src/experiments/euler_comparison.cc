#include <cmath>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include <mvio/core/random.h>
#include <mvio/experiments/euler_comparison.h>
#include <mvio/imu/euler_preintegration.h>
#include <mvio/imu/preintegration.h>

namespace mvio {

double klDivergence(const MatX& S0, const MatX& S1) {
  const Eigen::LDLT<MatX> l1(S1);
  const double k = static_cast<double>(S0.rows());
  return 0.5 * (l1.solve(S0).trace() - k + std::log(S1.determinant() / S0.determinant()));
}

PreintegrationMonteCarlo preintegrationMonteCarlo(const ImuParams& imu, const Vec3& w,
                                                  const Vec3& a, double duration_s, double dt,
                                                  int runs, std::mt19937_64& rng) {
  const int steps = static_cast<int>(std::lround(duration_s / dt));
  EulerPreintegratedImu e0(imu);
  PreintegratedImu m0(imu);
  for (int k = 0; k < steps; ++k) {
    e0.integrate(w, a, dt);
    m0.integrate(w, a, dt);
  }
  PreintegrationMonteCarlo mc;
  mc.euler_predicted = e0.covariance();
  mc.so3_predicted = m0.covariance();
  std::normal_distribution<double> n01;
  const double sg = std::sqrt(imu.gyroDiscreteVariance(dt));
  const double sa = std::sqrt(imu.accelDiscreteVariance(dt));
  for (int r = 0; r < runs; ++r) {
    EulerPreintegratedImu e(imu);
    PreintegratedImu m(imu);
    for (int k = 0; k < steps; ++k) {
      const Vec3 nw = sg * normal3ZYX(rng, n01);
      const Vec3 na = sa * normal3ZYX(rng, n01);
      e.integrate(w + nw, a + na, dt);
      m.integrate(w + nw, a + na, dt);
    }
    Vec9 ee, em;
    ee << e.deltaTheta() - e0.deltaTheta(), e.deltaV() - e0.deltaV(), e.deltaP() - e0.deltaP();
    em << logMap(m0.deltaR().transpose() * m.deltaR()), m.deltaV() - m0.deltaV(),
        m.deltaP() - m0.deltaP();
    mc.euler_sample += ee * ee.transpose() / runs;
    mc.so3_sample += em * em.transpose() / runs;
  }
  return mc;
}

EulerComparisonResult runEulerComparison(const EulerComparisonParams& p) {
  EulerComparisonResult res;
  const Vec3 a(0.0, 0.0, 9.81);
  std::mt19937_64 rng(p.seed);
  for (double pitch : p.pitch_deg) {
    const Vec3 w(0.0, pitch * M_PI / 180.0, 0.0);  // reaches `pitch` after 1 s
    const PreintegrationMonteCarlo mc =
        preintegrationMonteCarlo(p.imu, w, a, 1.0, 0.005, p.runs, rng);
    res.pitch_deg.push_back(pitch);
    res.kl_so3.push_back(klDivergence(mc.so3_sample, mc.so3_predicted));
    const double kl_e = klDivergence(mc.euler_sample, mc.euler_predicted);
    res.kl_euler.push_back(std::isfinite(kl_e) ? kl_e : INFINITY);
  }
  const Vec3 a_const = a;
  for (double T : p.periods_s) {
    const int n = static_cast<int>(std::lround(1.0 / T));
    EulerPreintegratedImu e(p.imu);
    PreintegratedImu m(p.imu);
    for (int k = 0; k < n; ++k) {
      e.integrate(p.omega, a_const, T);
      m.integrate(p.omega, a_const, T);
    }
    const Mat3 exact = expMap(p.omega * (n * T));
    res.period_s.push_back(T);
    res.error_so3_deg.push_back(logMap(exact.transpose() * m.deltaR()).norm() * 180.0 / M_PI);
    res.error_euler_deg.push_back(logMap(exact.transpose() * e.deltaR()).norm() * 180.0 / M_PI);
  }
  return res;
}

}  // namespace mvio
