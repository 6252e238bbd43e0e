// mvio_bench: every benchmark of the project (docs/benchmarks.md records the figures).
//   build/bin/mvio_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>

#include <mvio/factors/imu_factor.h>
#include <mvio/frontend/feature_tracker.h>
#include <mvio/graph/isam2.h>
#include <mvio/io/dataset.h>
#include <mvio/io/image_io.h>
#include <mvio/sim/imu_simulator.h>
#include <mvio/sim/renderer.h>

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
// Arg 0: ImuCovariance::kMeasurementNoise (the 9x9 of the paper); arg 1:
// kWithBiasRandomWalk (the estimator's default: also the bias walk inside the interval and
// its cross-covariance with the bias change, for CombinedImuFactor).
void BM_Preintegrate(benchmark::State& state) {
  const auto s = readings(1000);
  PreintegratedImu pim(paperNoise(), ImuBias(Vec3(0.01, 0.0, 0.0), Vec3(0.0, 0.1, 0.0)),
                       state.range(0) == 0 ? ImuCovariance::kMeasurementNoise
                                           : ImuCovariance::kWithBiasRandomWalk);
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
BENCHMARK(BM_Preintegrate)->Arg(0)->Arg(1);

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

// Frames for the front-end: the 300 cam0 frames of EuRoC MH_05 (../shared/data, or
// $MVIO_SHARED_DATA) with the gyro rotation between frames, else 100 rendered frames of the
// simulated scenario with the true rotation.
struct FrontendFrames {
  std::string source;
  std::shared_ptr<const CameraModel> camera;
  std::vector<Timestamp> t;
  std::vector<GrayImage> images;
  std::vector<std::optional<SO3>> R_prev_cur;
};

FrontendFrames loadFrontendFrames() {
  FrontendFrames f;
  const char* env = std::getenv("MVIO_SHARED_DATA");
  const std::filesystem::path shared =
      env ? std::filesystem::path(env)
          : std::filesystem::path(__FILE__).parent_path() / "../../shared/data";
  const std::filesystem::path mh05 = shared / "euroc/MH_05_difficult_dev";
  if (std::filesystem::exists(mh05)) {
    const Dataset ds = openDataset(mh05.string());
    f.source = "MH_05";
    f.camera = ds.camera->makeModel();
    const Vec3 bias = ds.ground_truth.empty() ? Vec3::Zero() : ds.ground_truth.front().bias.gyro();
    std::size_t j = 0;
    for (std::size_t k = 0; k < ds.images.size(); ++k) {
      f.t.push_back(ds.images[k].t_ns);
      f.images.push_back(readGrayImage(ds.images[k].path));
      if (k == 0) {
        f.R_prev_cur.emplace_back();
        continue;
      }
      SO3 dR;  // gyro held over each sample interval, clipped to the frame interval
      const Timestamp t0 = ds.images[k - 1].t_ns, t1 = ds.images[k].t_ns;
      while (j + 1 < ds.imu.size() && ds.imu[j + 1].t_ns <= t0) ++j;
      for (std::size_t i = j; i + 1 < ds.imu.size() && ds.imu[i].t_ns < t1; ++i) {
        const Timestamp a = std::max(ds.imu[i].t_ns, t0), b = std::min(ds.imu[i + 1].t_ns, t1);
        if (b > a) dR = dR * SO3::exp((ds.imu[i].omega_b - bias) * nsToSeconds(b - a));
      }
      f.R_prev_cur.push_back(frontend::cameraRotationFromBody(dR, ds.camera->T_b_c.rotation()));
    }
    return f;
  }
  sim::VioScenarioParams p;
  p.duration_s = 6.0;
  p.num_landmarks = 1;
  const sim::VioScenario sc = sim::makeVioScenario(p);
  const sim::Scene scene(sim::sceneParamsFor(p));
  auto camera = std::make_shared<PinholeRadtan>(sim::scenarioCamera(p));
  const sim::Renderer renderer(*camera);
  f.source = "rendered";
  f.camera = camera;
  for (int k = 0; k < 100; ++k) {
    const Timestamp t = secondsToNs(0.5) + k * 50'000'000LL;
    f.t.push_back(t);
    f.images.push_back(renderer.render(scene, sim::cameraPose(sc, t), sim::frameNoiseSeed(1, k)));
    if (k == 0) {
      f.R_prev_cur.emplace_back();
    } else {
      f.R_prev_cur.emplace_back(sim::cameraPose(sc, f.t[k - 1]).rotation().inverse() *
                                sim::cameraPose(sc, t).rotation());
    }
  }
  return f;
}

const FrontendFrames& frontendFrames() {
  static const FrontendFrames f = loadFrontendFrames();
  return f;
}

// FeatureTracker::track on one frame (default parameters, the gyro rotation prior) with
// range(0) OpenCV threads; the sequence starts over with reset() at its end. Counters:
// the median of FrameResult::ms and the mean number of features.
void BM_FrontendTrack(benchmark::State& state) {
  const FrontendFrames& f = frontendFrames();
  const int saved = frontend::threads();
  frontend::setThreads(static_cast<int>(state.range(0)));
  frontend::FeatureTracker tracker(frontend::FrontendParams(), f.camera);
  std::size_t k = 0;
  std::vector<double> ms;
  double features = 0.0;
  for (auto _ : state) {
    const frontend::FrameResult r = tracker.track(f.t[k], f.images[k], f.R_prev_cur[k]);
    benchmark::DoNotOptimize(r.features.data());
    ms.push_back(r.ms);
    features += static_cast<double>(r.features.size());
    if (++k == f.images.size()) {
      k = 0;
      tracker.reset();
    }
  }
  frontend::setThreads(saved);
  state.SetLabel(f.source);
  state.counters["median_ms"] = percentile(ms, 0.5);
  state.counters["p95_ms"] = percentile(ms, 0.95);
  state.counters["features"] = features / static_cast<double>(ms.size());
}
BENCHMARK(BM_FrontendTrack)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace mvio

BENCHMARK_MAIN();
