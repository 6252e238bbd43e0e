#include <cmath>
#include <random>

#include <mvio/experiments/bias_correction.h>
#include <mvio/imu/preintegration.h>
#include <mvio/sim/imu_simulator.h>

namespace mvio {
namespace {

double logSlope(const std::vector<BiasCorrectionRow>& rows, double BiasCorrectionRow::*f) {
  double sx = 0, sy = 0, sxx = 0, sxy = 0;
  int n = 0;
  for (const auto& r : rows) {
    if (!(r.*f > 0.0)) continue;
    const double x = std::log(r.size), y = std::log(r.*f);
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    ++n;
  }
  return n > 1 ? (n * sxy - sx * sy) / (n * sxx - sx * sx) : 0.0;
}

}  // namespace

BiasCorrectionResult runBiasCorrectionExperiment(const BiasCorrectionParams& p) {
  sim::ImuSimOptions o;
  o.rate_hz = p.imu_rate_hz;
  o.duration_s = p.interval_s;
  o.params = p.imu;
  o.add_noise = true;
  o.seed = p.seed;
  const auto s = sim::simulateImu(sim::CircleTrajectory(), o).samples;
  const auto integrate = [&](const ImuBias& b) {
    PreintegratedImu pim(p.imu, b);
    for (std::size_t k = 0; k + 1 < s.size(); ++k) {
      pim.integrate(s[k].omega_b, s[k].acc_b, nsToSeconds(s[k + 1].t_ns - s[k].t_ns));
    }
    return pim;
  };
  const PreintegratedImu base = integrate(ImuBias());
  std::mt19937_64 rng(p.seed);
  std::normal_distribution<double> n01;
  BiasCorrectionResult res;
  for (int i = 0; i < p.sizes; ++i) {
    const double t = p.sizes > 1 ? static_cast<double>(i) / (p.sizes - 1) : 0.0;
    BiasCorrectionRow row;
    row.size = p.min_size * std::pow(p.max_size / p.min_size, t);
    for (int d = 0; d < p.directions; ++d) {
      Vec6 dir;
      for (int k = 0; k < 6; ++k) dir[k] = n01(rng);
      const ImuBias b = ImuBias::fromVector(row.size * dir.normalized());
      const PreintegratedDelta c = base.biasCorrectedDelta(b);
      const PreintegratedImu again = integrate(b);
      row.rotation_deg += logMap(again.deltaR().transpose() * c.R.matrix()).norm() * 180.0 / M_PI;
      row.velocity_mps += (again.deltaV() - c.v).norm();
      row.position_m += (again.deltaP() - c.p).norm();
      row.uncorrected_rotation_deg +=
          logMap(again.deltaR().transpose() * base.deltaR()).norm() * 180.0 / M_PI;
      row.uncorrected_velocity_mps += (again.deltaV() - base.deltaV()).norm();
      row.uncorrected_position_m += (again.deltaP() - base.deltaP()).norm();
    }
    for (double* v :
         {&row.rotation_deg, &row.velocity_mps, &row.position_m, &row.uncorrected_rotation_deg,
          &row.uncorrected_velocity_mps, &row.uncorrected_position_m}) {
      *v /= p.directions;
    }
    res.rows.push_back(row);
  }
  res.slope_rotation = logSlope(res.rows, &BiasCorrectionRow::rotation_deg);
  res.slope_velocity = logSlope(res.rows, &BiasCorrectionRow::velocity_mps);
  res.slope_position = logSlope(res.rows, &BiasCorrectionRow::position_m);
  return res;
}

}  // namespace mvio
