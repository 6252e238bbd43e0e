#pragma once
/// A recorded trajectory (a recording's ground-truth states at their times) as a continuous
/// motion, for replaying real motion: the camera poses of rendered frames at the recording's
/// frame times, and synthetic IMU readings along it (simulateImu with
/// ImuReading::kIntervalConsistent).
#include <vector>

#include <mvio/core/time.h>
#include <mvio/sim/trajectory.h>

namespace mvio::sim {

class RecordedTrajectory final : public Trajectory {
 public:
  /// `t_ns` strictly increasing, one state per time, at least two (InvariantError otherwise).
  RecordedTrajectory(std::vector<Timestamp> t_ns, std::vector<NavState> states);

  Timestamp begin() const { return t_.front(); }
  Timestamp end() const { return t_.back(); }
  bool covers(Timestamp t_ns) const { return t_ns >= t_.front() && t_ns <= t_.back(); }
  /// The state at a time inside [begin, end], interpolated on the manifold between the two
  /// bracketing samples: rotation R_a Exp(alpha Log(R_a^T R_b)), position and velocity
  /// linearly (the interpolation eval uses for the ground truth). Outside: InvariantError.
  NavState stateAt(Timestamp t_ns) const;
  /// `t` seconds after begin(): the interpolated state, the acceleration and body rate of the
  /// bracketing interval (constant over it). Times outside clamp to the span.
  TrajectorySample at(double t) const override;

 private:
  /// The index k with t_[k] <= t_ns < t_[k + 1] (the last interval for t_ns = end()).
  std::size_t interval(Timestamp t_ns) const;
  std::vector<Timestamp> t_;
  std::vector<NavState> x_;
};

}  // namespace mvio::sim
