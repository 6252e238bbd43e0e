#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <fstream>
#include <limits>

#include <fmt/format.h>
#include <Eigen/Cholesky>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/io/csv.h>
#include <mvio/io/euroc.h>
#include <mvio/io/output.h>
#include <mvio/io/trajectory_io.h>

namespace mvio {
namespace {

constexpr double kQuaternionNormTolerance = 1e-3;
constexpr std::size_t kFullStateColumns = 17;
constexpr std::size_t kFullStateCovColumns = kFullStateColumns + 21;

std::string_view trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(" \t\r");
  return s.substr(b, e - b + 1);
}

std::vector<std::string_view> splitWhitespace(std::string_view s) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && (s[i] == ' ' || s[i] == '\t' || s[i] == '\r')) ++i;
    if (i == s.size()) break;
    std::size_t j = i;
    while (j < s.size() && s[j] != ' ' && s[j] != '\t' && s[j] != '\r') ++j;
    out.push_back(s.substr(i, j - i));
    i = j;
  }
  return out;
}

/// "S.FFFFFFFFF" seconds for a timestamp in ns (exact).
std::string secondsString(Timestamp t_ns) {
  const bool negative = t_ns < 0;
  // Unsigned arithmetic so that INT64_MIN has a magnitude too.
  const std::uint64_t mag = negative ? std::uint64_t{0} - static_cast<std::uint64_t>(t_ns)
                                     : static_cast<std::uint64_t>(t_ns);
  return fmt::format("{}{}.{:09d}", negative ? "-" : "", mag / 1'000'000'000ULL,
                     mag % 1'000'000'000ULL);
}

/// Parses seconds written in decimal ("1403636580.838555527") to ns exactly; digits beyond
/// the ninth decimal round to the nearest ns. Exponent notation goes through double.
/// Returns an empty string on success, the problem otherwise.
std::string parseSecondsToNs(std::string_view s, Timestamp* out) {
  if (s.empty()) return "empty field";
  if (s.find_first_of("eE") != std::string_view::npos) {
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (ec != std::errc() || ptr != s.data() + s.size()) {
      return fmt::format("not a time in seconds: '{}'", s);
    }
    if (!std::isfinite(v) || std::abs(v) > 9.2e9) {
      return fmt::format("time out of range: '{}'", s);
    }
    *out = std::llround(v * 1e9);
    return {};
  }
  std::size_t i = 0;
  bool negative = false;
  if (s[i] == '+' || s[i] == '-') negative = s[i++] == '-';
  std::uint64_t whole = 0;
  std::size_t whole_digits = 0;
  for (; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i, ++whole_digits) {
    if (whole > 9'000'000'000ULL) return fmt::format("time out of range: '{}'", s);
    whole = whole * 10 + static_cast<std::uint64_t>(s[i] - '0');
  }
  std::uint64_t frac = 0;
  std::size_t frac_digits = 0;
  bool round_up = false;
  if (i < s.size() && s[i] == '.') {
    for (++i; i < s.size() && s[i] >= '0' && s[i] <= '9'; ++i, ++frac_digits) {
      if (frac_digits < 9) {
        frac = frac * 10 + static_cast<std::uint64_t>(s[i] - '0');
      } else if (frac_digits == 9) {
        round_up = s[i] >= '5';
      }
    }
  }
  if (i != s.size() || whole_digits + frac_digits == 0) {
    return fmt::format("not a time in seconds: '{}'", s);
  }
  for (std::size_t k = frac_digits; k < 9; ++k) frac *= 10;
  if (whole > 9'000'000'000ULL) return fmt::format("time out of range: '{}'", s);
  const std::uint64_t mag = whole * 1'000'000'000ULL + frac + (round_up ? 1 : 0);
  if (mag > static_cast<std::uint64_t>(std::numeric_limits<Timestamp>::max())) {
    return fmt::format("time out of range: '{}'", s);
  }
  *out = negative ? -static_cast<Timestamp>(mag) : static_cast<Timestamp>(mag);
  return {};
}

std::string parseReal(std::string_view f, double* out) {
  if (f.empty()) return "empty field";
  const auto [ptr, ec] = std::from_chars(f.data(), f.data() + f.size(), *out);
  if (ec != std::errc() || ptr != f.data() + f.size()) return fmt::format("not a number: '{}'", f);
  if (!std::isfinite(*out)) return fmt::format("non-finite value '{}'", f);
  return {};
}

/// The rotation of a quaternion whose norm must be 1 to kQuaternionNormTolerance; "" or the
/// problem.
std::string rotationFrom(const Eigen::Quaterniond& q, const char* order, SO3* R) {
  if (std::abs(q.norm() - 1.0) > kQuaternionNormTolerance) {
    return fmt::format("quaternion ({}) has norm {:.6f}, expected 1", order, q.norm());
  }
  *R = SO3::fromQuaternion(q);
  return {};
}

/// Timestamps must strictly increase; "" or the problem.
std::string increasingProblem(const Trajectory& out, Timestamp t) {
  if (out.empty()) return {};
  if (t == out.back().t_ns) return fmt::format("duplicate timestamp {} ns", t);
  if (t < out.back().t_ns) {
    return fmt::format("timestamp {} ns goes backwards (previous row {} ns)", t, out.back().t_ns);
  }
  return {};
}

void checkIncreasing(const CsvReader& csv, const Trajectory& out, Timestamp t) {
  if (const std::string p = increasingProblem(out, t); !p.empty()) csv.fail(0, p);
}

Vec3 readVec3(const CsvReader& csv, std::size_t first) {
  return Vec3(csv.real(first), csv.real(first + 1), csv.real(first + 2));
}

SO3 readQuaternionWxyz(const CsvReader& csv, std::size_t first) {
  const Eigen::Quaterniond q(csv.real(first), csv.real(first + 1), csv.real(first + 2),
                             csv.real(first + 3));
  SO3 R;
  if (const std::string p = rotationFrom(q, "w, x, y, z", &R); !p.empty()) csv.fail(first, p);
  return R;
}

std::vector<std::string> fullStateColumnNames(bool with_covariance) {
  std::vector<std::string> c = {"timestamp", "p_x",   "p_y",   "p_z",   "q_w",  "q_x",
                                "q_y",       "q_z",   "v_x",   "v_y",   "v_z",  "b_w_x",
                                "b_w_y",     "b_w_z", "b_a_x", "b_a_y", "b_a_z"};
  if (with_covariance) {
    for (const std::string& n : covarianceColumnNames()) c.push_back(n);
  }
  return c;
}

/// The first data row of a file (not blank, not a '#' comment) and the comments before it.
struct FirstRow {
  std::size_t line = 0;  ///< 0: the file has no data row
  std::string text;
  std::string comments;  ///< the comment lines before it, concatenated
};

FirstRow firstDataRow(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open file for reading");
  FirstRow r;
  std::string line;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    const std::string_view body = trim(line);
    if (body.empty()) continue;
    if (body.front() == '#') {
      r.comments += std::string(body) + '\n';
      continue;
    }
    r.line = no;
    r.text = std::string(body);
    return r;
  }
  if (in.bad()) throw InputError(path, 0, "", "read error");
  return r;
}

std::size_t commaFields(std::string_view row) {
  return static_cast<std::size_t>(std::count(row.begin(), row.end(), ',')) + 1;
}

[[noreturn]] void throwNoRows(const std::string& path) {
  throw InputError(path, 0, "", "no trajectory rows in file (only comments or blank lines)");
}

}  // namespace

std::string_view formatName(TrajectoryFormat format) {
  switch (format) {
    case TrajectoryFormat::kTum:
      return "TUM";
    case TrajectoryFormat::kEurocGroundTruth:
      return "EuRoC ground truth";
    case TrajectoryFormat::kTumViMocap:
      return "TUM-VI mocap";
    case TrajectoryFormat::kMvioFullState:
      return "mvio full state";
  }
  return "unknown";
}

const std::vector<std::string>& covarianceColumnNames() {
  static const std::vector<std::string> names = [] {
    std::vector<std::string> n;
    for (int r = 0; r < 6; ++r) {
      for (int c = r; c < 6; ++c) n.push_back(fmt::format("cov_{}{}", r, c));
    }
    return n;
  }();
  return names;
}

void writeTumTrajectory(const std::string& path, const Trajectory& states) {
  std::string s = "# timestamp [s] tx ty tz [m] qx qy qz qw (TUM; body pose T_w_b)\n";
  s.reserve(s.size() + states.size() * 180);
  for (const TrajectoryState& x : states) {
    const Vec3& p = x.T_w_b.translation();
    const Eigen::Quaterniond q = x.T_w_b.rotation().quaternion();
    s += fmt::format("{} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g} {:.17g}\n",
                     secondsString(x.t_ns), p.x(), p.y(), p.z(), q.x(), q.y(), q.z(), q.w());
  }
  writeFileAtomically(path, s);
}

Trajectory readTumTrajectory(const std::string& path) {
  static const char* kNames[] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
  std::ifstream in(path);
  if (!in) throw InputError(path, 0, "", "cannot open file for reading");
  Trajectory out;
  std::string line;
  for (std::size_t no = 1; std::getline(in, line); ++no) {
    const std::string_view body = trim(line);
    if (body.empty() || body.front() == '#') continue;
    const std::vector<std::string_view> f = splitWhitespace(body);
    if (f.size() != 8) {
      throw InputError(
          path, no, "",
          fmt::format("expected 8 space-separated fields (t tx ty tz qx qy qz qw), found {}{}{}",
                      f.size(), f.size() < 8 ? " (truncated row?)" : "",
                      body.find(',') != std::string_view::npos
                          ? " (the row has commas: TUM files are separated by spaces)"
                          : ""));
    }
    TrajectoryState x;
    if (const std::string p = parseSecondsToNs(f[0], &x.t_ns); !p.empty()) {
      throw InputError(path, no, kNames[0], p);
    }
    if (const std::string p = increasingProblem(out, x.t_ns); !p.empty()) {
      throw InputError(path, no, kNames[0], p);
    }
    double v[8];
    for (std::size_t i = 1; i < 8; ++i) {
      if (const std::string p = parseReal(f[i], &v[i]); !p.empty()) {
        throw InputError(path, no, kNames[i], p);
      }
    }
    SO3 R;
    if (const std::string p =
            rotationFrom(Eigen::Quaterniond(v[7], v[4], v[5], v[6]), "x, y, z, w", &R);
        !p.empty()) {
      throw InputError(path, no, kNames[4], p);
    }
    x.T_w_b = Pose3(R, Vec3(v[1], v[2], v[3]));
    out.push_back(x);
  }
  if (in.bad()) throw InputError(path, 0, "", "read error");
  if (out.empty()) throwNoRows(path);
  return out;
}

void writeFullStateCsv(const std::string& path, const Trajectory& states) {
  std::size_t with_cov = 0;
  for (const TrajectoryState& x : states) with_cov += x.pose_covariance.has_value();
  MVIO_ASSERT(with_cov == 0 || with_cov == states.size(),
              "{} of {} states carry a pose covariance: all or none can be written", with_cov,
              states.size());
  const bool cov = with_cov > 0;
  std::string s =
      "#timestamp [ns],p_x [m],p_y [m],p_z [m],q_w [],q_x [],q_y [],q_z [],"
      "v_x [m s^-1],v_y [m s^-1],v_z [m s^-1],b_w_x [rad s^-1],b_w_y [rad s^-1],"
      "b_w_z [rad s^-1],b_a_x [m s^-2],b_a_y [m s^-2],b_a_z [m s^-2]";
  if (cov) {
    for (const std::string& n : covarianceColumnNames()) s += "," + n;
  }
  s += '\n';
  s.reserve(s.size() + states.size() * (cov ? 1000 : 420));
  for (const TrajectoryState& x : states) {
    const Vec3& p = x.T_w_b.translation();
    const Eigen::Quaterniond q = x.T_w_b.rotation().quaternion();
    const Vec3 v = x.has_velocity_bias ? x.v_w : Vec3::Zero();
    const ImuBias b = x.has_velocity_bias ? x.bias : ImuBias();
    s += fmt::format("{},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}", x.t_ns, p.x(),
                     p.y(), p.z(), q.w(), q.x(), q.y(), q.z());
    s += fmt::format(",{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g},{:.17g}",
                     v.x(), v.y(), v.z(), b.gyro().x(), b.gyro().y(), b.gyro().z(), b.acc().x(),
                     b.acc().y(), b.acc().z());
    if (cov) {
      const Mat6& P = *x.pose_covariance;
      for (int r = 0; r < 6; ++r) {
        for (int c = r; c < 6; ++c) s += fmt::format(",{:.17g}", P(r, c));
      }
    }
    s += '\n';
  }
  writeFileAtomically(path, s);
}

Trajectory readFullStateCsv(const std::string& path) {
  const FirstRow first = firstDataRow(path);
  if (first.line == 0) throwNoRows(path);
  const std::size_t n = commaFields(first.text);
  if (n != kFullStateColumns && n != kFullStateCovColumns) {
    throw InputError(path, first.line, "",
                     fmt::format("expected {} comma-separated fields (t, p xyz, q wxyz, v xyz, "
                                 "b_w xyz, b_a xyz) or {} (the same and the 21 pose covariance "
                                 "entries cov_00 ... cov_55), found {}",
                                 kFullStateColumns, kFullStateCovColumns, n));
  }
  const bool with_cov = n == kFullStateCovColumns;
  CsvReader csv(path, fullStateColumnNames(with_cov));
  Trajectory out;
  while (csv.next()) {
    TrajectoryState x;
    x.t_ns = csv.integer(0);
    checkIncreasing(csv, out, x.t_ns);
    const Vec3 p = readVec3(csv, 1);
    x.T_w_b = Pose3(readQuaternionWxyz(csv, 4), p);
    x.has_velocity_bias = true;
    x.v_w = readVec3(csv, 8);
    x.bias = ImuBias(readVec3(csv, 11), readVec3(csv, 14));
    if (with_cov) {
      Mat6 P;
      std::size_t i = kFullStateColumns;
      for (int r = 0; r < 6; ++r) {
        for (int c = r; c < 6; ++c) P(r, c) = P(c, r) = csv.real(i++);
      }
      if (Eigen::LLT<Mat6>(P).info() != Eigen::Success) {
        csv.fail(kFullStateColumns, "the pose covariance is not positive definite");
      }
      x.pose_covariance = P;
    }
    out.push_back(x);
  }
  if (out.empty()) throwNoRows(path);
  return out;
}

Trajectory readTumViMocap(const std::string& path) {
  CsvReader csv(path, {"timestamp", "p_x", "p_y", "p_z", "q_w", "q_x", "q_y", "q_z"});
  Trajectory out;
  while (csv.next()) {
    TrajectoryState x;
    x.t_ns = csv.integer(0);
    checkIncreasing(csv, out, x.t_ns);
    const Vec3 p = readVec3(csv, 1);
    x.T_w_b = Pose3(readQuaternionWxyz(csv, 4), p);
    out.push_back(x);
  }
  if (out.empty()) throwNoRows(path);
  return out;
}

DetectedTrajectory readTrajectoryAuto(const std::string& path) {
  const FirstRow first = firstDataRow(path);
  if (first.line == 0) throwNoRows(path);
  DetectedTrajectory d;
  const bool comma = first.text.find(',') != std::string::npos;
  const std::size_t n = comma ? commaFields(first.text) : splitWhitespace(first.text).size();
  if (!comma && n == 8) {
    d.format = TrajectoryFormat::kTum;
    d.description = "TUM trajectory (t [s] tx ty tz qx qy qz qw, space-separated)";
    d.states = readTumTrajectory(path);
  } else if (comma && n == 8) {
    d.format = TrajectoryFormat::kTumViMocap;
    d.description = "TUM-VI mocap (t [ns], p xyz, q wxyz; 8 comma-separated fields)";
    d.states = readTumViMocap(path);
  } else if (comma && n == kFullStateColumns &&
             first.comments.find("p_x [m]") == std::string::npos) {
    d.format = TrajectoryFormat::kEurocGroundTruth;
    d.description =
        "EuRoC ground truth (t [ns], p xyz, q wxyz, v xyz, b_w xyz, b_a xyz; 17 comma-separated "
        "fields)";
    for (const GroundTruthState& g : readEurocGroundTruth(path)) {
      d.states.push_back({g.t_ns, g.T_w_b, true, g.v_w, g.bias, std::nullopt});
    }
  } else if (comma && (n == kFullStateColumns || n == kFullStateCovColumns)) {
    d.format = TrajectoryFormat::kMvioFullState;
    d.description = n == kFullStateColumns
                        ? "mvio full state (17 comma-separated fields, no covariance)"
                        : "mvio full state with pose covariance (38 comma-separated fields)";
    d.states = readFullStateCsv(path);
  } else {
    throw InputError(
        path, first.line, "",
        fmt::format("unrecognised trajectory format: the first data row has {} {} fields; "
                    "expected TUM (8 space-separated: t [s] tx ty tz qx qy qz qw), TUM-VI mocap "
                    "(8 comma-separated: t [ns], p xyz, q wxyz), EuRoC ground truth or mvio full "
                    "state (17 comma-separated: t [ns], p, q wxyz, v, b_w, b_a) or mvio full "
                    "state with covariance (38 comma-separated)",
                    n, comma ? "comma-separated" : "space-separated"));
  }
  d.description += fmt::format(", {} poses", d.states.size());
  return d;
}

}  // namespace mvio
