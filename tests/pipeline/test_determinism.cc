// Determinism: the same input and configuration give a bit-identical trajectory, in process
// (the estimator on the known-association simulated sequence, run twice) and through the CLI
// (the rendered default run twice, at the same time, so that the two runs also see different
// scheduling, addresses and timings: `mvio run` must not depend on any of them).
#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <vector>

#include <gtest/gtest.h>

#include <mvio/pipeline/sim_runner.h>

#include "testing/run_cli.h"
#include "testing/temp_dir.h"

namespace mvio {
namespace {
namespace fs = std::filesystem;

/// Every number of a keyframe state (time, pose, velocity, bias, pose covariance, factor
/// count), in a fixed order, for a bitwise comparison.
std::vector<double> stateNumbers(const KeyframeEstimate& e) {
  std::vector<double> v{static_cast<double>(e.index), static_cast<double>(e.t_ns),
                        static_cast<double>(e.vision_factors)};
  const auto append = [&](const auto& m) {
    for (Eigen::Index i = 0; i < m.size(); ++i) v.push_back(m.data()[i]);
  };
  append(e.T_w_b.rotation().matrix());
  append(e.T_w_b.translation());
  append(e.v_w);
  append(e.bias.vector());
  append(e.pose_covariance);
  return v;
}

/// Bit for bit (memcmp, not ==: -0.0 and 0.0 differ, and a NaN equals itself).
void expectBitIdentical(const std::vector<KeyframeEstimate>& a,
                        const std::vector<KeyframeEstimate>& b, const char* what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::vector<double> x = stateNumbers(a[i]), y = stateNumbers(b[i]);
    ASSERT_EQ(x.size(), y.size());
    EXPECT_EQ(std::memcmp(x.data(), y.data(), x.size() * sizeof(double)), 0)
        << what << " keyframe " << i << " (t = " << nsToSeconds(a[i].t_ns) << " s) differs";
  }
}

TEST(Determinism, TheEstimatorGivesBitIdenticalKeyframesTwice) {
  sim::VioScenarioParams sp;
  sp.duration_s = 10.0;
  sp.seed = 5;
  const sim::VioScenario sc = sim::makeVioScenario(sp);
  const EstimatorParams p = estimatorParamsFor(sc);
  const SimRunResult a = runSimulatedSequence(sc, p);
  // The second run's graph lives at other addresses (the first's result is still alive), so
  // any order taken from pointers would differ.
  const SimRunResult b = runSimulatedSequence(sc, p);
  ASSERT_EQ(a.online.size(), 21u);  // keyframes every 0.5 s
  expectBitIdentical(a.online, b.online, "online");
  expectBitIdentical(a.smoothed, b.smoothed, "smoothed");
}

using testing::slurp;

TEST(Determinism, TwoCliRunsWriteByteIdenticalTrajectories) {
  testing::TempDir dir;
  const fs::path a = dir.path() / "A", b = dir.path() / "B";
  // Both at once: different timings and scheduling (and ASLR: other addresses).
  testing::CliProcess pa({"run", "--duration", "6", "--quiet", "--out", a.string()},
                         (dir.path() / "a.out").string(), (dir.path() / "a.err").string());
  testing::CliProcess pb({"run", "--duration", "6", "--quiet", "--out", b.string()},
                         (dir.path() / "b.out").string(), (dir.path() / "b.err").string());
  ASSERT_TRUE(pa.started() && pb.started());
  const auto sa = pa.wait(std::chrono::seconds(120));
  const auto sb = pb.wait(std::chrono::seconds(120));
  ASSERT_EQ(sa, 0) << pa.out() << pa.err();
  ASSERT_EQ(sb, 0) << pb.out() << pb.err();
  for (const char* f :
       {"trajectory.tum", "states.csv", "trajectory_smoothed.tum", "states_smoothed.csv"}) {
    const std::string x = slurp(a / f), y = slurp(b / f);
    EXPECT_FALSE(x.empty()) << f;
    EXPECT_TRUE(x == y) << f << " differs between two identical runs (" << x.size() << " and "
                        << y.size() << " bytes)";
  }
  // Over 6 s, initialised at 2 s: about 80 frames estimated.
  const std::string tum = slurp(a / "trajectory.tum");
  EXPECT_GT(std::count(tum.begin(), tum.end(), '\n'), 50);
}

}  // namespace
}  // namespace mvio
