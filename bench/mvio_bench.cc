// mvio_bench: every benchmark of the project (docs/benchmarks.md records the figures).
//   build/bin/mvio_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>

#include <mvio/factors/imu_factor.h>
#include <mvio/graph/isam2.h>
#include <mvio/sim/imu_simulator.h>

#include "testing/imu_chain.h"

namespace mvio {
namespace {

ImuParams paperNoise() { return ImuParams::paperSimulation(); }

std::vector<ImuSample> readings(std::size_t n) {
  sim::ImuSimOptions o;
  o.duration_s = static_cast<double>(n) / o.rate_hz;
  o.params = paperNoise();
  o.add_noise = true;
  return sim::simulateImu(sim::CircleTrajectory(), o).samples;
}

// One integrate() step: increments, 9x9 covariance and the five bias Jacobians. The
// preintegration is reset every 200 steps (a 1 s keyframe interval), which is amortised.
void BM_Preintegrate(benchmark::State& state) {
  const auto s = readings(1000);
  PreintegratedImu pim(paperNoise(), ImuBias(Vec3(0.01, 0.0, 0.0), Vec3(0.0, 0.1, 0.0)));
  std::size_t k = 0;
  for (auto _ : state) {
    pim.integrate(s[k].omega_b, s[k].acc_b, 0.005);
    benchmark::DoNotOptimize(pim.covariance().data());
    if (++k == 200) {
      k = 0;
      pim.reset();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Preintegrate);

struct FactorFixture {
  PreintegratedImu pim;
  Pose3 Ti, Tj;
  Vec3 vi, vj;
  ImuBias bi;
};

FactorFixture factorFixture() {
  const auto s = readings(200);
  PreintegratedImu pim(paperNoise());
  for (std::size_t k = 0; k + 1 < s.size(); ++k) pim.integrate(s[k].omega_b, s[k].acc_b, 0.005);
  const sim::CircleTrajectory traj;
  const NavState xi = traj.at(0.0).state, xj = traj.at(pim.dt()).state;
  return {pim,           xi.pose(),
          xj.pose(),     xi.velocity(),
          xj.velocity(), ImuBias(Vec3(0.001, -0.002, 0.001), Vec3(0.01, 0.02, -0.01))};
}

// The IMU factor's residual with all five Jacobian blocks (unwhitened, fixed size).
void BM_ImuFactor(benchmark::State& state) {
  const FactorFixture f = factorFixture();
  const ImuFactor factor(symbol('x', 0), symbol('v', 0), symbol('x', 1), symbol('v', 1),
                         symbol('b', 0), f.pim);
  Mat96 J_Ti, J_Tj, J_bi;
  Mat93 J_vi, J_vj;
  for (auto _ : state) {
    Vec9 r = factor.evaluate(f.Ti, f.vi, f.Tj, f.vj, f.bi, &J_Ti, &J_vi, &J_Tj, &J_vj, &J_bi);
    benchmark::DoNotOptimize(r.data());
    benchmark::DoNotOptimize(J_bi.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ImuFactor);

// The same through the generic solver interface: Values lookup, dynamic Jacobian blocks and
// whitening by the 9x9 square-root information.
void BM_ImuFactorLinearize(benchmark::State& state) {
  const FactorFixture f = factorFixture();
  const ImuFactor factor(symbol('x', 0), symbol('v', 0), symbol('x', 1), symbol('v', 1),
                         symbol('b', 0), f.pim);
  Values x;
  x.insert(symbol('x', 0), f.Ti);
  x.insert(symbol('v', 0), f.vi);
  x.insert(symbol('x', 1), f.Tj);
  x.insert(symbol('v', 1), f.vj);
  x.insert(symbol('b', 0), f.bi);
  std::vector<MatX> J;
  for (auto _ : state) {
    VecX r = factor.linearize(x, &J);
    benchmark::DoNotOptimize(r.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ImuFactorLinearize);

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// iSAM2 on a chain of 2,000 keyframes: per keyframe an IMU factor and a bias factor to the
// previous keyframe, and three relative-position factors to keyframes 2, 5 and 8 back
// (standing in for vision factors); a prior on the first state. One update per keyframe
// with the default parameters. Reports the median and 99th-percentile update time and the
// growth ratio median(last 100) / median(updates 100-200).
void BM_Isam2Chain(benchmark::State& state) {
  testing::ChainOptions o;
  o.keyframes = static_cast<int>(state.range(0));
  o.pose_priors = false;
  o.links_back = 10;
  const testing::ImuChain chain = testing::makeImuChain(o);
  std::vector<double> ms;
  for (auto _ : state) {
    Isam2 isam;
    ms.clear();
    for (int i = 0; i < o.keyframes; ++i) {
      const auto t0 = std::chrono::steady_clock::now();
      const Isam2Result r = isam.update(chain.factors[i], chain.initial[i]);
      ms.push_back(
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
      if (!r.ok()) state.SkipWithError(r.message.c_str());
    }
  }
  const auto n = ms.size();
  state.counters["median_ms"] = percentile(ms, 0.5);
  state.counters["p99_ms"] = percentile(ms, 0.99);
  state.counters["growth_ratio"] =
      percentile(std::vector<double>(ms.end() - 100, ms.end()), 0.5) /
      percentile(std::vector<double>(ms.begin() + 100, ms.begin() + 200), 0.5);
  state.counters["updates"] = static_cast<double>(n);
}
BENCHMARK(BM_Isam2Chain)->Arg(2000)->Iterations(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvio

BENCHMARK_MAIN();
