#include <algorithm>

#include <mvio/core/assert.h>
#include <mvio/sim/recorded_trajectory.h>

namespace mvio::sim {

RecordedTrajectory::RecordedTrajectory(std::vector<Timestamp> t_ns, std::vector<NavState> states)
    : t_(std::move(t_ns)), x_(std::move(states)) {
  MVIO_ASSERT(t_.size() == x_.size() && t_.size() >= 2,
              "a recorded trajectory needs as many states as times, at least 2 ({} and {})",
              t_.size(), x_.size());
  for (std::size_t k = 1; k < t_.size(); ++k) {
    MVIO_ASSERT(t_[k] > t_[k - 1], "recorded trajectory: time {} does not follow {}", t_[k],
                t_[k - 1]);
  }
}

std::size_t RecordedTrajectory::interval(Timestamp t_ns) const {
  const auto it = std::upper_bound(t_.begin(), t_.end(), t_ns);
  const auto k = static_cast<std::size_t>(std::distance(t_.begin(), it));
  return std::clamp<std::size_t>(k == 0 ? 0 : k - 1, 0, t_.size() - 2);
}

NavState RecordedTrajectory::stateAt(Timestamp t_ns) const {
  MVIO_ASSERT(covers(t_ns), "time {} is outside the recorded trajectory [{}, {}]", t_ns, t_.front(),
              t_.back());
  const std::size_t k = interval(t_ns);
  const double a = static_cast<double>(t_ns - t_[k]) / static_cast<double>(t_[k + 1] - t_[k]);
  const NavState &x0 = x_[k], &x1 = x_[k + 1];
  const Vec3 dphi = x0.rotation().local(x1.rotation());
  return NavState(x0.rotation().retract(a * dphi),
                  x0.position() + a * (x1.position() - x0.position()),
                  x0.velocity() + a * (x1.velocity() - x0.velocity()));
}

TrajectorySample RecordedTrajectory::at(double t) const {
  const Timestamp t_ns =
      std::clamp<Timestamp>(t_.front() + secondsToNs(t), t_.front(), t_.back());
  const std::size_t k = interval(t_ns);
  const double dt = nsToSeconds(t_[k + 1] - t_[k]);
  TrajectorySample s;
  s.state = stateAt(t_ns);
  s.acc_w = (x_[k + 1].velocity() - x_[k].velocity()) / dt;
  s.omega_b = x_[k].rotation().local(x_[k + 1].rotation()) / dt;
  return s;
}

}  // namespace mvio::sim
