// mvio_bench: every benchmark of the project (docs/benchmarks.md records the figures).
//   build/bin/mvio_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <mvio/factors/imu_factor.h>
#include <mvio/sim/imu_simulator.h>

namespace mvio {
namespace {

ImuParams paperNoise() {
  ImuParams p;
  p.gyro_noise_density = 0.0007;
  p.accel_noise_density = 0.019;
  p.gyro_random_walk = 0.0004;
  p.accel_random_walk = 0.012;
  return p;
}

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

}  // namespace
}  // namespace mvio

BENCHMARK_MAIN();
