// readTrajectoryAuto (TUM, TUM-VI mocap, EuRoC ground truth, mvio full state with or without
// covariance; the format is recognised by the first data row): bad input is an InputError;
// what it returns is non-empty, strictly increasing in time, finite, with proper rotations,
// and a pose covariance, where there is one, symmetric with a positive diagonal (it must be
// positive definite; mvio/io/trajectory_io.h).
#include <mvio/io/trajectory_io.h>

#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = mvio::fuzz::writeInput(data, size, "trajectory.txt");
  try {
    const mvio::DetectedTrajectory d = mvio::readTrajectoryAuto(path);
    MVIO_FUZZ_CHECK(!d.states.empty());
    MVIO_FUZZ_CHECK(!d.description.empty());
    const bool full_state = d.format == mvio::TrajectoryFormat::kEurocGroundTruth ||
                            d.format == mvio::TrajectoryFormat::kMvioFullState;
    for (std::size_t k = 0; k < d.states.size(); ++k) {
      const mvio::TrajectoryState& x = d.states[k];
      MVIO_FUZZ_CHECK(k == 0 || x.t_ns > d.states[k - 1].t_ns);
      MVIO_FUZZ_CHECK(mvio::fuzz::isRotation(x.T_w_b.rotation().matrix()));
      MVIO_FUZZ_CHECK(x.T_w_b.translation().allFinite());
      MVIO_FUZZ_CHECK(x.has_velocity_bias == full_state);
      MVIO_FUZZ_CHECK(x.v_w.allFinite() && x.bias.gyro().allFinite() && x.bias.acc().allFinite());
      if (x.pose_covariance) {
        const mvio::Mat6& P = *x.pose_covariance;
        MVIO_FUZZ_CHECK(d.format == mvio::TrajectoryFormat::kMvioFullState);
        MVIO_FUZZ_CHECK(P.allFinite() && P == P.transpose());
        MVIO_FUZZ_CHECK((P.diagonal().array() > 0.0).all());
      }
    }
  } catch (const mvio::InputError& e) {
    mvio::fuzz::checkNamesFile(e, path);
  }
  return 0;
}
