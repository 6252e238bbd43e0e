// Trajectory files: TUM and mvio full-state round trips (bit-exact timestamps and doubles),
// the TUM-VI mocap reader, format detection, and every kind of bad input with an error that
// names the file, the line and the field.
#include <cctype>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include <fmt/format.h>
#include <gtest/gtest.h>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/io/euroc_writer.h>
#include <mvio/io/trajectory_io.h>

#include "testing/temp_dir.h"

namespace mvio {
namespace {

// States with awkward timestamps (Unix-epoch ns with all nine decimals used, a small one)
// and arbitrary doubles.
Trajectory randomStates(std::size_t n, bool with_cov, std::uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-3.0, 3.0);
  Trajectory out;
  Timestamp t = 1'403'636'580'838'555'527LL;
  for (std::size_t k = 0; k < n; ++k) {
    TrajectoryState x;
    x.t_ns = k == 0 ? 1 : t;
    if (k > 0) t += 4'999'999 + static_cast<Timestamp>(k % 3);
    x.T_w_b = Pose3(SO3::exp(Vec3(u(rng), u(rng), u(rng))), Vec3(u(rng), u(rng), u(rng)) * 1e3);
    x.has_velocity_bias = true;
    x.v_w = Vec3(u(rng), u(rng), u(rng)) / 3.0;
    x.bias = ImuBias(Vec3(u(rng), u(rng), u(rng)) * 1e-3, Vec3(u(rng), u(rng), u(rng)) * 1e-2);
    if (with_cov) {
      const Mat6 A = Mat6::NullaryExpr([&] { return u(rng); });
      x.pose_covariance = A * A.transpose() * 1e-4 + Mat6::Identity() * 1e-6;
    }
    out.push_back(x);
  }
  return out;
}

void expectSameRotation(const TrajectoryState& a, const TrajectoryState& b) {
  // Rotations are stored as matrices and written as quaternions: equal to rounding.
  EXPECT_LT((a.T_w_b.rotation().matrix() - b.T_w_b.rotation().matrix()).norm(), 4e-16 * 10)
      << a.t_ns;
}

TEST(TumTrajectory, RoundTripsTimestampsAndPositionsBitExactly) {
  testing::TempDir dir;
  const Trajectory in = randomStates(50, false);
  const std::string f = (dir.path() / "traj.txt").string();
  writeTumTrajectory(f, in);
  const Trajectory out = readTumTrajectory(f);
  ASSERT_EQ(out.size(), in.size());
  for (std::size_t k = 0; k < in.size(); ++k) {
    EXPECT_EQ(out[k].t_ns, in[k].t_ns);
    EXPECT_EQ(out[k].T_w_b.translation(), in[k].T_w_b.translation());  // bit-exact
    expectSameRotation(in[k], out[k]);
    EXPECT_FALSE(out[k].has_velocity_bias);
    EXPECT_FALSE(out[k].pose_covariance);
  }
  // Seconds with nine decimals in the file.
  std::ifstream text(f);
  const std::string all((std::istreambuf_iterator<char>(text)), std::istreambuf_iterator<char>());
  EXPECT_NE(all.find("\n0.000000001 "), std::string::npos);
  EXPECT_NE(all.find("\n1403636580.838555527 "), std::string::npos);
}

TEST(TumTrajectory, ParsesTimestampsFromTheirDigits) {
  testing::TempDir dir;
  const std::string f = dir.write("t.txt",
                                  "# a comment\n"
                                  "12 0 0 0 0 0 0 1\n"
                                  "12.5\t0 0 0  0 0 0 1\r\n"
                                  "1403636580.8385555275 1 2 3 0 0 0.7071068 0.7071068\n"
                                  "1403636580.8385555294999 1 2 3 0 0 0 1\n"
                                  "1.4036365809e9 1 2 3 0 0 0 1\n"
                                  "\n");
  const Trajectory t = readTumTrajectory(f);
  ASSERT_EQ(t.size(), 5u);
  EXPECT_EQ(t[0].t_ns, 12'000'000'000LL);
  EXPECT_EQ(t[1].t_ns, 12'500'000'000LL);
  EXPECT_EQ(t[2].t_ns, 1'403'636'580'838'555'528LL);                  // the tenth decimal rounds up
  EXPECT_EQ(t[3].t_ns, 1'403'636'580'838'555'529LL);                  // further digits are dropped
  EXPECT_LE(std::abs(t[4].t_ns - 1'403'636'580'900'000'000LL), 256);  // exponent: via double
  EXPECT_LT((t[2].T_w_b.rotation() * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-6);  // qz = qw
}

TEST(FullStateCsv, RoundTripsEveryDoubleBitExactly) {
  testing::TempDir dir;
  for (bool with_cov : {false, true}) {
    const Trajectory in = randomStates(40, with_cov, with_cov ? 11 : 12);
    const std::string f = (dir.path() / fmt::format("state_{}.csv", with_cov)).string();
    writeFullStateCsv(f, in);
    const Trajectory out = readFullStateCsv(f);
    ASSERT_EQ(out.size(), in.size());
    for (std::size_t k = 0; k < in.size(); ++k) {
      EXPECT_EQ(out[k].t_ns, in[k].t_ns);
      EXPECT_EQ(out[k].T_w_b.translation(), in[k].T_w_b.translation());
      EXPECT_EQ(out[k].v_w, in[k].v_w);
      EXPECT_EQ(out[k].bias.vector(), in[k].bias.vector());
      EXPECT_TRUE(out[k].has_velocity_bias);
      expectSameRotation(in[k], out[k]);
      ASSERT_EQ(out[k].pose_covariance.has_value(), with_cov);
      if (with_cov) {
        EXPECT_EQ(*out[k].pose_covariance, *in[k].pose_covariance);
      }
    }
    const DetectedTrajectory d = readTrajectoryAuto(f);
    EXPECT_EQ(d.format, TrajectoryFormat::kMvioFullState) << d.description;
    EXPECT_EQ(d.states.size(), in.size());
  }
}

TEST(FullStateCsv, RefusesATrajectoryWhereOnlySomeStatesHaveACovariance) {
  testing::TempDir dir;
  Trajectory t = randomStates(3, true);
  t[1].pose_covariance.reset();
  EXPECT_THROW(writeFullStateCsv((dir.path() / "x.csv").string(), t), InvariantError);
  EXPECT_EQ(covarianceColumnNames().size(), 21u);
  EXPECT_EQ(covarianceColumnNames()[6], "cov_11");
}

TEST(TrajectoryAuto, RecognisesEachFormat) {
  testing::TempDir dir;
  const Trajectory in = randomStates(5, false);
  const std::string tum = (dir.path() / "a.txt").string();
  writeTumTrajectory(tum, in);
  EXPECT_EQ(readTrajectoryAuto(tum).format, TrajectoryFormat::kTum);

  std::vector<GroundTruthState> gt;
  for (const auto& x : in) gt.push_back({x.t_ns, x.T_w_b, x.v_w, x.bias});
  const std::string euroc = (dir.path() / "gt.csv").string();
  writeEurocGroundTruth(euroc, gt);
  const DetectedTrajectory e = readTrajectoryAuto(euroc);
  EXPECT_EQ(e.format, TrajectoryFormat::kEurocGroundTruth) << e.description;
  ASSERT_EQ(e.states.size(), 5u);
  EXPECT_EQ(e.states[3].v_w, in[3].v_w);
  EXPECT_TRUE(e.states[3].has_velocity_bias);

  const std::string mocap =
      dir.write("mocap0/data.csv",
                "#timestamp [ns], p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], "
                "q_RS_y [], q_RS_z []\n"
                "1520530308189679351,0.84,-0.21,1.24,0.9996498117,0.0037373093,0.0097169635,"
                "-0.0243283190\n"
                "1520530308198012351,0.85,-0.22,1.25,1,0,0,0\n");
  const DetectedTrajectory m = readTrajectoryAuto(mocap);
  EXPECT_EQ(m.format, TrajectoryFormat::kTumViMocap) << m.description;
  ASSERT_EQ(m.states.size(), 2u);
  EXPECT_EQ(m.states[0].t_ns, 1520530308189679351LL);
  EXPECT_DOUBLE_EQ(m.states[1].T_w_b.translation().y(), -0.22);
  EXPECT_NE(m.description.find("2 poses"), std::string::npos) << m.description;
}

TEST(TrajectoryAuto, ReadsTheTumViRecordingWhenPresent) {
  const std::string f = std::string(MVIO_SHARED_DATA_DIR) + "/tumvi/room1/groundtruth/data.csv";
  if (!std::filesystem::exists(f)) GTEST_SKIP() << "no TUM-VI data at " << f;
  const DetectedTrajectory d = readTrajectoryAuto(f);
  EXPECT_EQ(d.format, TrajectoryFormat::kTumViMocap);
  ASSERT_GT(d.states.size(), 10000u);
  EXPECT_EQ(d.states.front().t_ns, 1520530308189679351LL);
}

TEST(TrajectoryAuto, SaysWhatItFoundWhenNoFormatMatches) {
  testing::TempDir dir;
  const std::string five = dir.write("five.csv", "# header\n\n1,2,3,4,5\n");
  try {
    readTrajectoryAuto(five);
    FAIL();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.line(), 3u) << msg;
    EXPECT_NE(msg.find("unrecognised trajectory format"), std::string::npos) << msg;
    EXPECT_NE(msg.find("5 comma-separated fields"), std::string::npos) << msg;
    EXPECT_NE(msg.find("TUM (8 space-separated"), std::string::npos) << msg;
    EXPECT_NE(msg.find(five + ":3"), std::string::npos) << msg;
  }
  const std::string empty = dir.write("empty.txt", "# only a header\n\n");
  try {
    readTrajectoryAuto(empty);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("no trajectory rows"), std::string::npos) << e.what();
  }
  EXPECT_THROW(readTrajectoryAuto((dir.path() / "missing.txt").string()), InputError);
}

// ---- Bad input, per reader.

enum class Reader { kTum, kFullState, kMocap };

struct BadCase {
  const char* name;
  Reader reader;
  std::string content;
  std::size_t line;    // expected line in the message (0: none)
  const char* field;   // expected field ("" for a row- or file-level problem)
  const char* phrase;  // expected words
};

void PrintTo(const BadCase& c, std::ostream* os) { *os << c.name; }

class TrajectoryBadInput : public ::testing::TestWithParam<BadCase> {};

const std::string kGoodState = "1000,1,2,3,1,0,0,0,0.1,0.2,0.3,0,0,0,0,0,0";
const std::string kCov = ",1,0,0,0,0,0,1,0,0,0,0,1,0,0,0,1,0,0,1,0,1";  // identity

TEST_P(TrajectoryBadInput, IsRefusedWithFileLineAndField) {
  const BadCase& c = GetParam();
  testing::TempDir dir;
  const std::string f = dir.write("traj.csv", c.content);
  for (bool automatic : {false, true}) {
    try {
      if (automatic) {
        readTrajectoryAuto(f);
      } else if (c.reader == Reader::kTum) {
        readTumTrajectory(f);
      } else if (c.reader == Reader::kFullState) {
        readFullStateCsv(f);
      } else {
        readTumViMocap(f);
      }
      FAIL() << "accepted: " << c.name << (automatic ? " (auto)" : "");
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_EQ(e.source(), f) << msg;
      EXPECT_EQ(e.line(), c.line) << msg;
      EXPECT_EQ(e.field(), c.field) << msg;
      EXPECT_NE(msg.find(c.phrase), std::string::npos) << msg;
      if (c.line > 0) {
        EXPECT_NE(msg.find(f + ":" + std::to_string(c.line)), std::string::npos) << msg;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Cases, TrajectoryBadInput,
    ::testing::Values(
        BadCase{"tum nan", Reader::kTum,
                "# t x y z qx qy qz qw\n1.0 0 0 0 0 0 0 1\n2.0 nan 0 0 0 0 0 1\n", 3, "tx",
                "non-finite"},
        BadCase{"tum text", Reader::kTum, "1.0 0 0 abc 0 0 0 1\n", 1, "tz", "not a number"},
        BadCase{"tum bad time", Reader::kTum, "1.0.3 0 0 0 0 0 0 1\n", 1, "timestamp",
                "not a time in seconds"},
        BadCase{"tum truncated", Reader::kTum, "1.0 0 0 0 0 0 0 1\n2.0 0 0 0 0 0\n", 2, "",
                "truncated"},
        BadCase{"tum quaternion", Reader::kTum, "1.0 0 0 0 0 0 0 0.5\n", 1, "qx", "norm 0.5"},
        BadCase{"tum duplicate", Reader::kTum, "1.0 0 0 0 0 0 0 1\n1.000000000 0 0 0 0 0 0 1\n", 2,
                "timestamp", "duplicate"},
        BadCase{"tum backwards", Reader::kTum, "2.0 0 0 0 0 0 0 1\n1.5 0 0 0 0 0 0 1\n", 2,
                "timestamp", "goes backwards"},
        BadCase{"tum empty", Reader::kTum, "# nothing\n", 0, "", "no trajectory rows"},
        BadCase{"full nan", Reader::kFullState,
                "#timestamp [ns],p_x [m]\n" + kGoodState +
                    "\n2000,1,2,3,1,0,0,0,0.1,inf,0.3,0,0,0,0,0,0\n",
                3, "v_y", "non-finite"},
        BadCase{"full quaternion", Reader::kFullState, "1000,1,2,3,0.9,0,0,0,0,0,0,0,0,0,0,0,0\n",
                1, "q_w", "norm"},
        BadCase{"full truncated", Reader::kFullState,
                kGoodState + "\n2000,1,2,3,1,0,0,0,0,0,0,0,0,0,0\n", 2, "", "truncated"},
        BadCase{"full duplicate", Reader::kFullState, kGoodState + "\n" + kGoodState + "\n", 2,
                "timestamp", "duplicate"},
        BadCase{"full float time", Reader::kFullState, "1000.5,1,2,3,1,0,0,0,0,0,0,0,0,0,0,0,0\n",
                1, "timestamp", "not an integer"},
        BadCase{"full covariance text", Reader::kFullState,
                kGoodState + ",1,0,0,0,0,0,1,0,0,x,0,1,0,0,0,1,0,0,1,0,1\n", 1, "cov_14",
                "not a number"},
        BadCase{"full covariance not positive definite", Reader::kFullState,
                kGoodState + ",1,0,0,0,0,0,1,0,0,0,0,1,0,0,0,1,0,0,-1,0,1\n", 1, "cov_00",
                "not positive definite"},
        BadCase{"full covariance row missing", Reader::kFullState,
                kGoodState + kCov + "\n2000,1,2,3,1,0,0,0,0.1,0.2,0.3,0,0,0,0,0,0\n", 2, "",
                "expected 38"},
        BadCase{"mocap backwards", Reader::kMocap, "2000,0,0,0,1,0,0,0\n1000,0,0,0,1,0,0,0\n", 2,
                "timestamp", "goes backwards"},
        BadCase{"mocap quaternion", Reader::kMocap, "1000,0,0,0,1,1,0,0\n", 1, "q_w", "norm 1.41"},
        BadCase{"mocap empty field", Reader::kMocap, "1000,0,,0,1,0,0,0\n", 1, "p_y", "empty"}),
    [](const auto& param_info) {
      std::string n = param_info.param.name;
      for (char& ch : n) ch = std::isalnum(static_cast<unsigned char>(ch)) ? ch : '_';
      return n;
    });

TEST(TumTrajectory, HintsAtCommas) {
  testing::TempDir dir;
  const std::string f = dir.write("c.txt", "1.0,0,0,0,0,0,0,1\n");
  try {
    readTumTrajectory(f);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("separated by spaces"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace mvio
