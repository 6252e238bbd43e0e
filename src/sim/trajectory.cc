#include <cmath>
#include <utility>

#include <mvio/core/assert.h>
#include <mvio/sim/trajectory.h>

namespace mvio::sim {
namespace {

/// The quintic smoothstep q(u) = 6u^5 - 15u^4 + 10u^3 on [0, 1] (q(0) = 0, q(1) = 1, q' and
/// q'' zero at both ends), its derivatives and its integral from 0.
double smoothstep(double u) { return u * u * u * (10.0 + u * (-15.0 + 6.0 * u)); }
double smoothstepD(double u) { return 30.0 * u * u * (1.0 - u) * (1.0 - u); }
double smoothstepDD(double u) { return 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u); }
double smoothstepIntegral(double u) { return u * u * u * u * (2.5 + u * (-3.0 + u)); }

}  // namespace

SmoothSteps& SmoothSteps::step(double t_start, double duration, double level) {
  MVIO_ASSERT(duration > 0.0, "a step takes a positive time, not {} s", duration);
  MVIO_ASSERT(t_start >= 0.0, "steps start at t >= 0, not {} s", t_start);
  double from = initial_, integral_at_t0 = initial_ * t_start;
  if (!steps_.empty()) {
    const Step& last = steps_.back();
    MVIO_ASSERT(t_start >= last.t0 + last.duration,
                "a step at {} s overlaps the one from {} s to {} s", t_start, last.t0,
                last.t0 + last.duration);
    from = last.to;
    // The previous step's integral to its end (the smoothstep's mean over [0, 1] is 1/2, so
    // the step's mean value is the mean of its levels), then its level held until t_start.
    integral_at_t0 = last.integral_at_t0 + 0.5 * (last.from + last.to) * last.duration +
                     last.to * (t_start - last.t0 - last.duration);
  }
  steps_.push_back({t_start, duration, from, level, integral_at_t0});
  return *this;
}

SmoothSteps::Value SmoothSteps::at(double t) const {
  double level = initial_;
  for (const Step& s : steps_) {
    if (t < s.t0) break;
    if (t < s.t0 + s.duration) {
      const double u = (t - s.t0) / s.duration, d = s.to - s.from;
      return {s.from + d * smoothstep(u), d * smoothstepD(u) / s.duration,
              d * smoothstepDD(u) / (s.duration * s.duration)};
    }
    level = s.to;
  }
  return {level, 0.0, 0.0};
}

double SmoothSteps::integral(double t) const {
  if (steps_.empty() || t < steps_.front().t0) return initial_ * t;
  std::size_t k = 0;  // the last step that starts at or before t
  while (k + 1 < steps_.size() && steps_[k + 1].t0 <= t) ++k;
  const Step& s = steps_[k];
  if (t < s.t0 + s.duration) {
    const double u = (t - s.t0) / s.duration;
    return s.integral_at_t0 + s.from * (t - s.t0) +
           (s.to - s.from) * s.duration * smoothstepIntegral(u);
  }
  return s.integral_at_t0 + 0.5 * (s.from + s.to) * s.duration + s.to * (t - s.t0 - s.duration);
}

TimeWarpedTrajectory::TimeWarpedTrajectory(std::shared_ptr<const Trajectory> base,
                                           SmoothSteps pace)
    : base_(std::move(base)), pace_(std::move(pace)) {
  MVIO_ASSERT(base_ != nullptr, "a time warp needs a base trajectory");
}

TrajectorySample TimeWarpedTrajectory::at(double t) const {
  const SmoothSteps::Value ds = pace_.at(t);  // f = s', df = s''
  const TrajectorySample b = base_->at(pace_.integral(t));
  const Vec3 v = b.state.velocity() * ds.f;
  const Vec3 a = b.acc_w * (ds.f * ds.f) + b.state.velocity() * ds.df;
  return {NavState(b.state.rotation(), b.state.position(), v), a, b.omega_b * ds.f};
}

TurnedTrajectory::TurnedTrajectory(std::shared_ptr<const Trajectory> base, const Vec3& axis_b,
                                   SmoothSteps angle)
    : base_(std::move(base)), axis_b_(axis_b), angle_(std::move(angle)) {
  MVIO_ASSERT(base_ != nullptr, "a turned trajectory needs a base trajectory");
  MVIO_ASSERT(axis_b.norm() > 1e-9, "the turn's axis must not be zero");
  axis_b_.normalize();
}

TrajectorySample TurnedTrajectory::at(double t) const {
  const TrajectorySample b = base_->at(t);
  const SmoothSteps::Value a = angle_.at(t);
  const SO3 E = SO3::exp(a.f * axis_b_);
  // R = R_base E, so R^T dR/dt = E^T (omega_base^) E + (axis_b angle')^.
  const Vec3 omega = E.matrix().transpose() * b.omega_b + axis_b_ * a.df;
  return {NavState(b.state.rotation() * E, b.state.position(), b.state.velocity()), b.acc_w,
          omega};
}

std::shared_ptr<const Trajectory> staticStartTrajectory(const CircleParams& circle, double rest_s,
                                                        double departure_s) {
  SmoothSteps pace(0.0);
  pace.step(rest_s, departure_s, 1.0);
  return std::make_shared<TimeWarpedTrajectory>(std::make_shared<CircleTrajectory>(circle),
                                                std::move(pace));
}

std::shared_ptr<const Trajectory> stopAndGoTrajectory(const CircleParams& circle,
                                                      double stop_at_s, double stop_s,
                                                      double rest_s) {
  SmoothSteps pace(1.0);
  pace.step(stop_at_s, stop_s, 0.0).step(stop_at_s + stop_s + rest_s, stop_s, 1.0);
  return std::make_shared<TimeWarpedTrajectory>(std::make_shared<CircleTrajectory>(circle),
                                                std::move(pace));
}

std::shared_ptr<const Trajectory> pureRotationTrajectory(const CircleParams& circle,
                                                         const PureRotationParams& r) {
  SmoothSteps pace(1.0);
  pace.step(r.stop_at_s, r.stop_s, 0.0).step(r.restEnd(), r.stop_s, 1.0);
  SmoothSteps yaw(0.0);
  const double t0 = r.restStart();
  yaw.step(t0, r.out_s, r.amplitude)
      .step(t0 + r.out_s, r.across_s, -r.amplitude)
      .step(t0 + r.out_s + r.across_s, r.back_s, 0.0);
  auto warped = std::make_shared<TimeWarpedTrajectory>(std::make_shared<CircleTrajectory>(circle),
                                                       std::move(pace));
  return std::make_shared<TurnedTrajectory>(std::move(warped), Vec3::UnitZ(), std::move(yaw));
}


void eulerZyxKinematics(const Vec3& angles, const Vec3& rates, SO3* R_w_b, Vec3* omega_b) {
  const double r = angles.x(), p = angles.y(), y = angles.z();
  const double sr = std::sin(r), cr = std::cos(r), sp = std::sin(p), cp = std::cos(p);
  const Mat3 R = (Eigen::AngleAxisd(y, Vec3::UnitZ()) * Eigen::AngleAxisd(p, Vec3::UnitY()) *
                  Eigen::AngleAxisd(r, Vec3::UnitX()))
                     .toRotationMatrix();
  *R_w_b = SO3::fromMatrix(R);
  // omega_b = E'(angles) rates for R = Rz(yaw) Ry(pitch) Rx(roll).
  *omega_b = Vec3(rates.x() - sp * rates.z(), cr * rates.y() + sr * cp * rates.z(),
                  -sr * rates.y() + cr * cp * rates.z());
}

TrajectorySample CircleTrajectory::at(double t) const {
  const CircleParams& q = p_;
  const double th = q.rate * t;
  const double c = std::cos(th), s = std::sin(th);
  const double hf = q.height_frequency;
  const Vec3 p(q.radius * c, q.radius * s, q.height + q.height_amplitude * std::sin(hf * t));
  const Vec3 v(-q.radius * q.rate * s, q.radius * q.rate * c,
               q.height_amplitude * hf * std::cos(hf * t));
  const Vec3 a(-q.radius * q.rate * q.rate * c, -q.radius * q.rate * q.rate * s,
               -q.height_amplitude * hf * hf * std::sin(hf * t));

  const Vec3 angles(q.roll_amplitude * std::sin(q.roll_frequency * t),
                    q.pitch_amplitude * std::sin(q.pitch_frequency * t),
                    th + M_PI / 2.0 + q.yaw_amplitude * std::sin(q.yaw_frequency * t));
  const Vec3 rates(q.roll_amplitude * q.roll_frequency * std::cos(q.roll_frequency * t),
                   q.pitch_amplitude * q.pitch_frequency * std::cos(q.pitch_frequency * t),
                   q.rate + q.yaw_amplitude * q.yaw_frequency * std::cos(q.yaw_frequency * t));
  SO3 R;
  Vec3 omega_b;
  eulerZyxKinematics(angles, rates, &R, &omega_b);
  return {NavState(R, p, v), a, omega_b};
}

}  // namespace mvio::sim
