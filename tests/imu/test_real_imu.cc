// Real IMU (EuRoC V1_02_medium, ADIS16448 at 200 Hz): predict over 1 s windows from the
// ground-truth state with the ground-truth biases and compare with the ground truth at the
// end of the window. Skips when ../shared/data is absent (a user's fresh clone).
#include <algorithm>
#include <filesystem>

#include <gtest/gtest.h>

#include <mvio/imu/preintegration.h>
#include <mvio/io/euroc.h>

namespace mvio {
namespace {

const std::string kSequence = std::string(MVIO_SHARED_DATA_DIR) + "/euroc-imu/V1_02_medium/mav0";

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(RealImu, OneSecondPredictionsOnEurocV102Medium) {
  if (!std::filesystem::exists(kSequence + "/imu0/data.csv")) {
    GTEST_SKIP() << "EuRoC data not found at " << kSequence
                 << " (../shared/data is not part of a fresh clone)";
  }
  const auto imu = readEurocImu(kSequence + "/imu0/data.csv");
  const auto gt = readEurocGroundTruth(kSequence + "/state_groundtruth_estimate0/data.csv");
  ImuParams params;  // EuRoC's ADIS16448 densities (the defaults) and g = 9.81 along -z

  // Ground truth nearest to a timestamp (the two streams are both 200 Hz, offset by < 1 us).
  const auto gtAt = [&](Timestamp t) -> const GroundTruthState* {
    auto it = std::lower_bound(gt.begin(), gt.end(), t,
                               [](const GroundTruthState& g, Timestamp x) { return g.t_ns < x; });
    if (it == gt.end()) return nullptr;
    if (it != gt.begin() && std::abs((it - 1)->t_ns - t) < std::abs(it->t_ns - t)) --it;
    return std::abs(it->t_ns - t) < 1'000'000 ? &*it : nullptr;
  };

  std::vector<double> pos_err, rot_err, nees;
  const std::size_t window = 200, stride = 100;  // 1 s windows every 0.5 s
  for (std::size_t i = 0; i + window < imu.size(); i += stride) {
    const GroundTruthState* gi = gtAt(imu[i].t_ns);
    const GroundTruthState* gj = gtAt(imu[i + window].t_ns);
    if (!gi || !gj) continue;
    PreintegratedImu pim(params, gi->bias);
    for (std::size_t k = i; k < i + window; ++k) {
      pim.integrate(imu[k].omega_b, imu[k].acc_b, nsToSeconds(imu[k + 1].t_ns - imu[k].t_ns));
    }
    const NavState pred = pim.predict(NavState(gi->T_w_b, gi->v_w), gi->bias);
    pos_err.push_back((pred.position() - gj->T_w_b.translation()).norm());
    rot_err.push_back(gj->T_w_b.rotation().local(pred.rotation()).norm() * 180.0 / M_PI);
  }
  ASSERT_GE(pos_err.size(), 100u);
  const double med_p = median(pos_err), med_r = median(rot_err);
  std::cout << pos_err.size() << " windows of 1 s: median position error " << med_p * 100
            << " cm, median rotation error " << med_r << " deg\n";
  RecordProperty("median_position_error_m", std::to_string(med_p));
  RecordProperty("median_rotation_error_deg", std::to_string(med_r));
  // Bounds. The data README says a naive strapdown integration lands within about 0.1 m and
  // 0.3 deg over 2 s. Position error grows with t^2 (attitude and velocity error of the
  // ground truth, residual bias), rotation error with t (residual gyro bias), so the same
  // quality over 1 s is about 2.5 cm and 0.15 deg. We measured a median of 2.5 cm and
  // 0.11 deg; the bounds (5 cm, 0.15 deg) fail on a real regression (a sign error in gravity
  // or a frame mix-up gives metres) without flaking on the data's own error.
  EXPECT_LT(med_p, 0.05);
  EXPECT_LT(med_r, 0.15);
}

}  // namespace
}  // namespace mvio
