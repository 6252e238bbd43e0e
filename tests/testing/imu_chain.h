#pragma once
/// Keyframe-by-keyframe IMU chains for solver tests and benchmarks: keyframes every 0.5 s on
/// the circle trajectory, noisy IMU with the paper's noise, a prior on the first state, an
/// IMU factor and a bias random-walk factor between consecutive keyframes, and optional
/// "vision stand-ins": noisy pose priors and relative-position factors to keyframes up to
/// `links_back` before.
#include <vector>

#include <mvio/factors/imu_factor.h>
#include <mvio/graph/factor_graph.h>
#include <mvio/sim/imu_simulator.h>

#include "testing/numerical.h"

namespace mvio::testing {

inline Key X(int i) { return symbol('x', static_cast<std::uint64_t>(i)); }
inline Key V(int i) { return symbol('v', static_cast<std::uint64_t>(i)); }
inline Key B(int i) { return symbol('b', static_cast<std::uint64_t>(i)); }

/// r = p_j - p_i - z (world frame), a simple nonlinear link between two poses.
class RelativePositionFactor : public TypedFactor<RelativePositionFactor, 3, Pose3, Pose3> {
 public:
  RelativePositionFactor(Key i, Key j, const Vec3& z, double sigma)
      : TypedFactor({i, j}, NoiseModel::isotropic(3, sigma)), z_(z) {}
  Vec3 evaluate(const Pose3& Ti, const Pose3& Tj, MatRC<3, 6>* J_i, MatRC<3, 6>* J_j) const {
    if (J_i) *J_i << Mat3::Zero(), -Ti.rotation().matrix();
    if (J_j) *J_j << Mat3::Zero(), Tj.rotation().matrix();
    return Tj.translation() - Ti.translation() - z_;
  }

 private:
  Vec3 z_;
};

struct ChainOptions {
  int keyframes = 8;
  bool state_prior = true;
  bool pose_priors = true;  ///< a noisy absolute pose measurement at every keyframe
  int links_back = 0;       ///< relative-position factors to up to this many keyframes back
  std::uint64_t seed = 17;
};

/// The chain, split by keyframe so that it can be fed to an incremental solver.
struct ImuChain {
  std::vector<FactorGraph> factors;  ///< factors[i]: the factors that arrive with keyframe i
  std::vector<Values> initial;       ///< initial[i]: initial estimates of x_i, v_i, b_i
  Values truth;

  FactorGraph allFactors() const {
    FactorGraph g;
    for (const auto& f : factors) {
      for (const auto& p : f.factors()) g.add(p);
    }
    return g;
  }
  Values allInitial() const {
    Values v;
    for (const auto& x : initial) v.insertAll(x);
    return v;
  }
};

inline ImuChain makeImuChain(const ChainOptions& opt) {
  sim::ImuSimOptions o;
  o.rate_hz = 200.0;
  o.duration_s = 0.5 * (opt.keyframes - 1);
  o.params = ImuParams::paperSimulation();
  o.add_noise = true;
  o.seed = opt.seed;
  o.initial_bias = ImuBias(Vec3(0.003, -0.002, 0.001), Vec3(0.05, 0.02, -0.03));
  const sim::CircleTrajectory traj;
  const auto imu = sim::simulateImu(traj, o);
  Random rng(opt.seed + 1);
  ImuChain c;
  c.factors.resize(opt.keyframes);
  c.initial.resize(opt.keyframes);
  for (int i = 0; i < opt.keyframes; ++i) {
    const NavState x = traj.at(0.5 * i).state;
    c.truth.insert(X(i), x.pose());
    c.truth.insert(V(i), x.velocity());
    c.truth.insert(B(i), o.initial_bias);
    const Vec6 d = (Vec6() << rng.normal3(0.02), rng.normal3(0.1)).finished();
    c.initial[i].insert(X(i), x.pose().retract(d));
    c.initial[i].insert(V(i), Vec3(x.velocity() + rng.normal3(0.1)));
    c.initial[i].insert(B(i), ImuBias());
    FactorGraph& g = c.factors[i];
    if (opt.pose_priors) {
      const Pose3 z = x.pose().retract((Vec6() << rng.normal3(0.01), rng.normal3(0.05)).finished());
      g.emplace<PriorFactor<Pose3>>(
          X(i), z,
          NoiseModel::diagonal((VecX(6) << 0.01, 0.01, 0.01, 0.05, 0.05, 0.05).finished()));
    }
    if (i == 0 && opt.state_prior) {
      Mat15 cov = Mat15::Zero();
      cov.diagonal() << Vec3::Constant(1e-6), Vec3::Constant(1e-6), Vec3::Constant(1e-4),
          Vec3::Constant(1e-4), Vec3::Constant(1e-2);
      g.emplace<StatePriorFactor>(X(0), V(0), B(0), x.pose(), x.velocity(), ImuBias(), cov);
    }
    if (i > 0) {
      PreintegratedImu pim(o.params);
      for (int k = 100 * (i - 1); k < 100 * i; ++k) {
        pim.integrate(imu.samples[k].omega_b, imu.samples[k].acc_b, 0.005);
      }
      g.emplace<ImuFactor>(X(i - 1), V(i - 1), X(i), V(i), B(i - 1), pim);
      g.emplace<BiasRandomWalkFactor>(B(i - 1), B(i), 0.5, o.params);
    }
    for (int back = 2; back <= opt.links_back && i - back >= 0; back += 3) {
      const Vec3 z = x.position() - traj.at(0.5 * (i - back)).state.position() + rng.normal3(0.05);
      g.emplace<RelativePositionFactor>(X(i - back), X(i), z, 0.05);
    }
  }
  return c;
}

}  // namespace mvio::testing
