#include <algorithm>
#include <cmath>
#include <numbers>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/eval/trajectory_eval.h>

namespace mvio::eval {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
// Two-sided 95% bounds of chi-square with 6 degrees of freedom (the 2.5% and 97.5%
// quantiles).
constexpr double kChi2Dof6Lower95 = 1.2373442;
constexpr double kChi2Dof6Upper95 = 14.449375;

double yawOf(const Mat3& R) { return std::atan2(R(1, 0), R(0, 0)); }

double angleDeg(const Mat3& R) { return logMap(R).norm() * kRadToDeg; }

Mat3 rotZ(double yaw) { return Eigen::AngleAxisd(yaw, Vec3::UnitZ()).toRotationMatrix(); }

void checkIncreasing(const Trajectory& x, const char* name) {
  if (x.empty()) throw InputError(fmt::format("the {} trajectory is empty", name));
  for (std::size_t k = 1; k < x.size(); ++k) {
    if (x[k].t_ns <= x[k - 1].t_ns) {
      throw InputError(fmt::format(
          "the {} trajectory's timestamps must strictly increase: state {} at {} ns follows {} ns",
          name, k, x[k].t_ns, x[k - 1].t_ns));
    }
  }
}

/// The world-frame rotation error of a segment i -> j whose start is anchored on the ground
/// truth: R_gt_j (R_gt_i dR_est)^T.
Mat3 worldRotationError(const Pose3& gt_i, const Pose3& gt_j, const Pose3& est_i,
                        const Pose3& est_j) {
  const Mat3 dR_est = est_i.rotation().matrix().transpose() * est_j.rotation().matrix();
  return gt_j.rotation().matrix() * (gt_i.rotation().matrix() * dR_est).transpose();
}

nlohmann::json statsOrNull(const ErrorStats& s, double ErrorStats::*field) {
  if (s.count == 0) return nullptr;
  return s.*field;
}

}  // namespace

std::string_view alignmentName(Alignment a) {
  switch (a) {
    case Alignment::kSe3:
      return "se3";
    case Alignment::kSim3:
      return "sim3";
    case Alignment::kPosYaw:
      return "posyaw";
    case Alignment::kNone:
      return "none";
  }
  return "unknown";
}

std::optional<Alignment> parseAlignment(std::string_view name) {
  for (Alignment a : {Alignment::kSe3, Alignment::kSim3, Alignment::kPosYaw, Alignment::kNone}) {
    if (alignmentName(a) == name) return a;
  }
  return std::nullopt;
}

const std::vector<double>& paperSegmentLengths() {
  static const std::vector<double> v = {10, 40, 90, 160, 250, 360};
  return v;
}

const std::vector<double>& shortSegmentLengths() {
  static const std::vector<double> v = {1, 2, 5, 10};
  return v;
}

Pose3 SimilarityTransform::apply(const Pose3& T) const {
  return Pose3(SO3::fromMatrix(R * T.rotation().matrix()), scale * (R * T.translation()) + t);
}

Pose3 SimilarityTransform::applyInverse(const Pose3& T) const {
  return Pose3(SO3::fromMatrix(R.transpose() * T.rotation().matrix()),
               R.transpose() * (T.translation() - t) / scale);
}

const char* neesFrameName(NeesFrame f) {
  return f == NeesFrame::kAligned ? "aligned" : "first";
}

std::optional<NeesFrame> parseNeesFrame(const std::string& s) {
  if (s == "aligned") return NeesFrame::kAligned;
  if (s == "first") return NeesFrame::kFirstPose;
  return std::nullopt;
}

double SimilarityTransform::yawDeg() const { return yawOf(R) * kRadToDeg; }

Pose3 interpolatePose(const TrajectoryState& a, const TrajectoryState& b, Timestamp t) {
  MVIO_ASSERT(a.t_ns <= t && t <= b.t_ns && a.t_ns < b.t_ns, "t = {} not in [{}, {}]", t, a.t_ns,
              b.t_ns);
  const double alpha = static_cast<double>(t - a.t_ns) / static_cast<double>(b.t_ns - a.t_ns);
  const SO3& Ra = a.T_w_b.rotation();
  const Vec3 dphi = Ra.local(b.T_w_b.rotation());
  return Pose3(Ra.retract(alpha * dphi),
               (1.0 - alpha) * a.T_w_b.translation() + alpha * b.T_w_b.translation());
}

Association associate(const Trajectory& estimate, const Trajectory& ground_truth,
                      double max_gap_s) {
  checkIncreasing(estimate, "estimated");
  checkIncreasing(ground_truth, "ground-truth");
  const double max_gap_ns = max_gap_s * 1e9;
  Association a;
  std::size_t g = 0;  // ground_truth[g].t_ns <= t < ground_truth[g + 1].t_ns
  for (std::size_t k = 0; k < estimate.size(); ++k) {
    const Timestamp t = estimate[k].t_ns;
    if (t < ground_truth.front().t_ns || t > ground_truth.back().t_ns) {
      ++a.skipped_outside;
      continue;
    }
    while (g + 1 < ground_truth.size() && ground_truth[g + 1].t_ns <= t) ++g;
    if (ground_truth[g].t_ns == t) {
      a.estimate_index.push_back(k);
      a.ground_truth.push_back(ground_truth[g].T_w_b);
      continue;
    }
    const TrajectoryState& lo = ground_truth[g];
    const TrajectoryState& hi = ground_truth[g + 1];
    if (static_cast<double>(hi.t_ns - lo.t_ns) > max_gap_ns) {
      ++a.skipped_gap;
      continue;
    }
    a.estimate_index.push_back(k);
    a.ground_truth.push_back(interpolatePose(lo, hi, t));
  }
  return a;
}

SimilarityTransform alignTrajectories(Alignment alignment, const std::vector<Pose3>& estimate,
                                      const std::vector<Pose3>& ground_truth) {
  MVIO_ASSERT(estimate.size() == ground_truth.size(), "{} estimates, {} ground-truth poses",
              estimate.size(), ground_truth.size());
  const std::size_t n = estimate.size();
  if (n < 2) {
    throw InputError(fmt::format("{} alignment needs at least 2 matched poses, got {}",
                                 alignmentName(alignment), n));
  }
  SimilarityTransform S;
  if (alignment == Alignment::kNone) return S;
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (std::size_t k = 0; k < n; ++k) {
    src.col(static_cast<Eigen::Index>(k)) = estimate[k].translation();
    dst.col(static_cast<Eigen::Index>(k)) = ground_truth[k].translation();
  }
  const Vec3 mean_src = src.rowwise().mean(), mean_dst = dst.rowwise().mean();
  const Eigen::Matrix3Xd a = src.colwise() - mean_src, b = dst.colwise() - mean_dst;
  const auto rms = [n](const Eigen::MatrixXd& m) {
    return std::sqrt(m.squaredNorm() / static_cast<double>(n));
  };
  // The mean rotation R_gt R_est^T of the pairs (the projection of their sum onto SO(3)).
  const auto meanOrientationOffset = [&] {
    Mat3 sum = Mat3::Zero();
    for (std::size_t k = 0; k < n; ++k) {
      sum += ground_truth[k].rotation().matrix() * estimate[k].rotation().matrix().transpose();
    }
    return SO3::projected(sum).matrix();
  };
  if (alignment == Alignment::kPosYaw) {
    double yaw;
    if (std::min(rms(a.topRows<2>()), rms(b.topRows<2>())) < kMinAlignmentSpreadM) {
      // A near-static stretch: the yaw of the orientations' mean offset.
      yaw = yawOf(meanOrientationOffset());
    } else {
      // max over yaw of sum_k b_k . Rz(yaw) a_k: only the horizontal components depend on yaw.
      const double c =
          (a.row(0).array() * b.row(0).array() + a.row(1).array() * b.row(1).array()).sum();
      const double s =
          (a.row(0).array() * b.row(1).array() - a.row(1).array() * b.row(0).array()).sum();
      yaw = std::atan2(s, c);
    }
    S.R = rotZ(yaw);
    S.t = mean_dst - S.R * mean_src;
    return S;
  }
  if (alignment == Alignment::kSe3 && std::min(rms(a), rms(b)) < kMinAlignmentSpreadM) {
    S.R = meanOrientationOffset();
    S.t = mean_dst - S.R * mean_src;
    return S;
  }
  const bool with_scale = alignment == Alignment::kSim3;
  const double spread = std::sqrt(a.squaredNorm() / static_cast<double>(n));
  if (with_scale && spread < 1e-9) {
    throw InputError(fmt::format(
        "sim3 alignment: the estimated positions do not spread (RMS distance from their mean "
        "{:.3g} m), so the scale is undefined",
        spread));
  }
  const Mat4 T = Eigen::umeyama(src, dst, with_scale);
  S.scale = with_scale ? T.topLeftCorner<3, 3>().col(0).norm() : 1.0;
  S.R = T.topLeftCorner<3, 3>() / S.scale;
  S.R = SO3::projected(S.R).matrix();
  S.t = T.topRightCorner<3, 1>();
  return S;
}

std::vector<double> chooseSegmentLengths(double distance_m, std::string* source) {
  const auto fitting = [&](const std::vector<double>& all) {
    std::vector<double> v;
    for (double d : all) {
      if (d <= distance_m) v.push_back(d);
    }
    return v;
  };
  if (auto v = fitting(paperSegmentLengths()); !v.empty()) {
    if (source) *source = "paper";
    return v;
  }
  if (auto v = fitting(shortSegmentLengths()); !v.empty()) {
    if (source) *source = "short";
    return v;
  }
  if (source) *source = "fraction";
  if (!(distance_m > 0.0)) return {};
  return {0.1 * distance_m, 0.25 * distance_m, 0.5 * distance_m};
}

ErrorStats computeStats(std::vector<double> v) {
  ErrorStats s;
  s.count = v.size();
  if (v.empty()) return s;
  double sum = 0.0, sq = 0.0;
  for (double x : v) {
    sum += x;
    sq += x * x;
    s.max = std::max(s.max, x);
  }
  const double n = static_cast<double>(v.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sq / n);
  const std::size_t mid = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid), v.end());
  s.median = v[mid];
  if (v.size() % 2 == 0) {
    s.median = 0.5 * (s.median +
                      *std::max_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(mid)));
  }
  return s;
}

EvalResult evaluate(const Trajectory& estimate, const Trajectory& ground_truth,
                    const EvalOptions& o) {
  if (!std::isfinite(o.max_gap_s) || o.max_gap_s <= 0.0) {
    throw InputError(
        "--max-gap", 0, "",
        fmt::format("the maximum gap must be a positive time [s], got {}", o.max_gap_s));
  }
  for (double d : o.segment_lengths_m) {
    if (!std::isfinite(d) || d <= 0.0) {
      throw InputError("--segments", 0, "",
                       fmt::format("segment lengths must be positive distances [m], got {}", d));
    }
  }
  EvalResult r;
  r.alignment = o.alignment;
  r.num_estimates = estimate.size();
  r.num_ground_truth = ground_truth.size();
  r.max_gap_s = o.max_gap_s;
  const Association assoc = associate(estimate, ground_truth, o.max_gap_s);
  r.matched = assoc.estimate_index.size();
  r.skipped_outside = assoc.skipped_outside;
  r.skipped_gap = assoc.skipped_gap;
  if (r.matched < 2) {
    throw InputError(fmt::format(
        "only {} of {} estimates matched the ground truth ({} outside its time span [{}, {}] ns, "
        "{} between ground-truth samples more than {} s apart): check that both files cover the "
        "same time, in the same clock",
        r.matched, estimate.size(), r.skipped_outside, ground_truth.front().t_ns,
        ground_truth.back().t_ns, r.skipped_gap, o.max_gap_s));
  }
  const std::size_t n = r.matched;
  std::vector<Pose3> est(n);
  const std::vector<Pose3>& gt = assoc.ground_truth;
  for (std::size_t k = 0; k < n; ++k) est[k] = estimate[assoc.estimate_index[k]].T_w_b;
  r.duration_s = nsToSeconds(estimate[assoc.estimate_index.back()].t_ns -
                             estimate[assoc.estimate_index.front()].t_ns);

  // Alignment and the absolute errors.
  r.transform = alignTrajectories(o.alignment, est, gt);
  std::vector<Pose3> aligned(n);
  std::vector<double> pos_err(n), rot_err(n);
  r.per_pose.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    aligned[k] = r.transform.apply(est[k]);
    pos_err[k] = (gt[k].translation() - aligned[k].translation()).norm();
    rot_err[k] = angleDeg(aligned[k].rotation().matrix().transpose() * gt[k].rotation().matrix());
    r.per_pose[k] = {estimate[assoc.estimate_index[k]].t_ns, pos_err[k], rot_err[k], std::nullopt};
  }
  r.ate_m = computeStats(pos_err);
  r.rotation_deg = computeStats(rot_err);

  // Relative pose errors over the distance travelled by the ground truth.
  std::vector<double> dist(n, 0.0);
  for (std::size_t k = 1; k < n; ++k) {
    dist[k] = dist[k - 1] + (gt[k].translation() - gt[k - 1].translation()).norm();
  }
  r.distance_m = dist.back();
  std::vector<double> lengths = o.segment_lengths_m;
  if (lengths.empty()) {
    lengths = chooseSegmentLengths(r.distance_m, &r.segment_lengths_source);
  } else {
    r.segment_lengths_source = "given";
  }
  double yaw_rate_sum = 0.0;
  std::size_t yaw_rate_n = 0;
  for (double d : lengths) {
    RpeResult rpe;
    rpe.length_m = d;
    std::vector<double> te, tp, re, ye;
    const double tol = 1e-9 * std::max(1.0, d);
    std::size_t j = 0;
    for (std::size_t i = 0; i + 1 < n; ++i) {
      j = std::max(j, i + 1);
      while (j < n && dist[j] - dist[i] < d - tol) ++j;
      if (j == n) break;  // later starts travel less
      const Pose3 d_est = aligned[i].inverse() * aligned[j];
      const Pose3 d_gt = gt[i].inverse() * gt[j];
      const Pose3 E = d_est.inverse() * d_gt;
      te.push_back(E.translation().norm());
      tp.push_back(100.0 * te.back() / d);
      re.push_back(angleDeg(E.rotation().matrix()));
      ye.push_back(std::abs(yawOf(worldRotationError(gt[i], gt[j], aligned[i], aligned[j]))) *
                   kRadToDeg);
    }
    rpe.count = te.size();
    rpe.translation_m = computeStats(te);
    rpe.translation_pct = computeStats(tp);
    rpe.rotation_deg = computeStats(re);
    rpe.yaw_deg = computeStats(ye);
    if (rpe.count > 0) {
      yaw_rate_sum += rpe.yaw_deg.mean / d;
      ++yaw_rate_n;
    }
    r.rpe.push_back(rpe);
  }
  if (yaw_rate_n > 0) r.yaw_drift_deg_per_m = yaw_rate_sum / static_cast<double>(yaw_rate_n);
  r.final_yaw_error_deg =
      yawOf(worldRotationError(gt.front(), gt.back(), est.front(), est.back())) * kRadToDeg;

  // Pose NEES, with the ground truth in the estimate's frame.
  NeesResult nees;
  nees.frame = o.nees_frame;
  SimilarityTransform to_gt = r.transform;
  if (o.nees_frame == NeesFrame::kFirstPose) {
    to_gt = SimilarityTransform();
    to_gt.R = rotZ(yawOf(gt.front().rotation().matrix() * est.front().rotation().matrix().transpose()));
    to_gt.t = gt.front().translation() - to_gt.R * est.front().translation();
  }
  std::vector<double> values;
  for (std::size_t k = 0; k < n; ++k) {
    const std::optional<Mat6>& P = estimate[assoc.estimate_index[k]].pose_covariance;
    if (!P) continue;
    const Eigen::LLT<Mat6> llt(*P);
    if (!P->allFinite() || llt.info() != Eigen::Success) {
      ++nees.skipped;
      continue;
    }
    const Vec6 e = est[k].local(to_gt.applyInverse(gt[k]));
    const double v = e.dot(llt.solve(e));
    values.push_back(v);
    const Mat3 Prr = P->topLeftCorner<3, 3>(), Ppp = P->bottomRightCorner<3, 3>();
    nees.rotation_mean += e.head<3>().dot(Prr.llt().solve(e.head<3>()));
    nees.position_mean += e.tail<3>().dot(Ppp.llt().solve(e.tail<3>()));
    r.per_pose[k].nees = v;
  }
  if (!values.empty() || nees.skipped > 0) {
    nees.count = values.size();
    nees.lower_95 = kChi2Dof6Lower95;
    nees.upper_95 = kChi2Dof6Upper95;
    std::size_t within = 0;
    for (double v : values) {
      nees.mean += v;
      within += v >= nees.lower_95 && v <= nees.upper_95;
    }
    if (!values.empty()) {
      nees.mean /= static_cast<double>(values.size());
      nees.rotation_mean /= static_cast<double>(values.size());
      nees.position_mean /= static_cast<double>(values.size());
      nees.fraction_within_95 = static_cast<double>(within) / static_cast<double>(values.size());
    }
    r.nees = nees;
  }
  return r;
}

nlohmann::json toJson(const EvalResult& r) {
  nlohmann::json j;
  j["alignment"] = alignmentName(r.alignment);
  nlohmann::json rot = nlohmann::json::array();
  for (int i = 0; i < 9; ++i) rot.push_back(r.transform.R(i / 3, i % 3));
  j["alignment_transform"] = {
      {"rotation", rot},
      {"translation", {r.transform.t.x(), r.transform.t.y(), r.transform.t.z()}},
      {"scale", r.transform.scale},
      {"yaw_deg", r.transform.yawDeg()}};
  j["num_estimates"] = r.num_estimates;
  j["num_ground_truth"] = r.num_ground_truth;
  j["matched"] = r.matched;
  j["skipped_outside"] = r.skipped_outside;
  j["skipped_gap"] = r.skipped_gap;
  j["max_gap_s"] = r.max_gap_s;
  j["duration_s"] = r.duration_s;
  j["distance_m"] = r.distance_m;
  j["ate_rmse_m"] = r.ate_m.rmse;
  j["ate_mean_m"] = r.ate_m.mean;
  j["ate_median_m"] = r.ate_m.median;
  j["ate_max_m"] = r.ate_m.max;
  j["rotation_rmse_deg"] = r.rotation_deg.rmse;
  j["rotation_mean_deg"] = r.rotation_deg.mean;
  j["rotation_median_deg"] = r.rotation_deg.median;
  j["rotation_max_deg"] = r.rotation_deg.max;
  j["segment_lengths_source"] = r.segment_lengths_source;
  nlohmann::json rpe = nlohmann::json::array();
  for (const RpeResult& x : r.rpe) {
    rpe.push_back({{"length_m", x.length_m},
                   {"count", x.count},
                   {"translation_rmse_m", statsOrNull(x.translation_m, &ErrorStats::rmse)},
                   {"translation_mean_m", statsOrNull(x.translation_m, &ErrorStats::mean)},
                   {"translation_median_m", statsOrNull(x.translation_m, &ErrorStats::median)},
                   {"translation_max_m", statsOrNull(x.translation_m, &ErrorStats::max)},
                   {"translation_mean_pct", statsOrNull(x.translation_pct, &ErrorStats::mean)},
                   {"translation_rmse_pct", statsOrNull(x.translation_pct, &ErrorStats::rmse)},
                   {"rotation_mean_deg", statsOrNull(x.rotation_deg, &ErrorStats::mean)},
                   {"rotation_rmse_deg", statsOrNull(x.rotation_deg, &ErrorStats::rmse)},
                   {"yaw_mean_deg", statsOrNull(x.yaw_deg, &ErrorStats::mean)}});
  }
  j["rpe"] = rpe;
  j["yaw_drift_deg_per_m"] =
      r.yaw_drift_deg_per_m ? nlohmann::json(*r.yaw_drift_deg_per_m) : nlohmann::json(nullptr);
  j["final_yaw_error_deg"] = r.final_yaw_error_deg;
  if (r.nees) {
    j["nees"] = {{"frame", neesFrameName(r.nees->frame)},
                 {"count", r.nees->count},
                 {"skipped", r.nees->skipped},
                 {"dof", 6},
                 {"mean", r.nees->mean},
                 {"rotation_mean", r.nees->rotation_mean},
                 {"position_mean", r.nees->position_mean},
                 {"fraction_within_95", r.nees->fraction_within_95},
                 {"bounds_95", {r.nees->lower_95, r.nees->upper_95}}};
  }
  return j;
}

std::string formatTable(const EvalResult& r) {
  std::string s;
  s += fmt::format(
      "matched {} of {} estimates ({} outside the ground truth's time span, {} in gaps > {} s); "
      "{} ground-truth poses\n",
      r.matched, r.num_estimates, r.skipped_outside, r.skipped_gap, r.max_gap_s,
      r.num_ground_truth);
  s += fmt::format("duration {:.2f} s, distance {:.2f} m (ground truth)\n", r.duration_s,
                   r.distance_m);
  const SimilarityTransform& T = r.transform;
  s += fmt::format(
      "alignment {}: yaw {:.3f} deg, rotation angle {:.3f} deg, t = ({:.4f}, {:.4f}, {:.4f}) m, "
      "scale {:.6f}\n",
      alignmentName(r.alignment), T.yawDeg(), angleDeg(T.R), T.t.x(), T.t.y(), T.t.z(), T.scale);
  s += "\n                      rmse       mean     median        max\n";
  s += fmt::format("ATE position [m]  {:9.4f}  {:9.4f}  {:9.4f}  {:9.4f}\n", r.ate_m.rmse,
                   r.ate_m.mean, r.ate_m.median, r.ate_m.max);
  s += fmt::format("ATE rotation [deg]{:9.4f}  {:9.4f}  {:9.4f}  {:9.4f}\n", r.rotation_deg.rmse,
                   r.rotation_deg.mean, r.rotation_deg.median, r.rotation_deg.max);
  s += fmt::format("\nRPE (segment lengths: {})\n", r.segment_lengths_source);
  s += "  length [m]  count  trans rmse [m]  mean [m]  median [m]  mean [%]  rot mean [deg]  "
       "yaw mean [deg]\n";
  for (const RpeResult& x : r.rpe) {
    if (x.count == 0) {
      s += fmt::format("  {:10.2f}  {:5}  (no segment: the trajectory is {:.2f} m)\n", x.length_m,
                       0, r.distance_m);
      continue;
    }
    s += fmt::format("  {:10.2f}  {:5}  {:14.4f}  {:8.4f}  {:10.4f}  {:8.3f}  {:14.4f}  {:14.4f}\n",
                     x.length_m, x.count, x.translation_m.rmse, x.translation_m.mean,
                     x.translation_m.median, x.translation_pct.mean, x.rotation_deg.mean,
                     x.yaw_deg.mean);
  }
  s += "\n";
  if (r.yaw_drift_deg_per_m) {
    s +=
        fmt::format("yaw drift {:.5f} deg/m (mean RPE yaw error / length)", *r.yaw_drift_deg_per_m);
  } else {
    s += "yaw drift: no RPE segment";
  }
  s += fmt::format("; final yaw error {:.3f} deg (start anchored on the ground truth)\n",
                   r.final_yaw_error_deg);
  if (r.nees) {
    s += fmt::format(
        "pose NEES (6-D, {} poses{}, {}): mean {:.3f} (expected 6), {:.1f}% within the 95% bounds "
        "[{:.2f}, {:.2f}]; rotation alone {:.3f}, position alone {:.3f} (expected 3)\n",
        r.nees->count,
        r.nees->skipped
            ? fmt::format(", {} with a covariance that is not positive definite", r.nees->skipped)
            : "",
        r.nees->frame == NeesFrame::kFirstPose ? "anchored at the first pose" : "after the alignment",
        r.nees->mean, 100.0 * r.nees->fraction_within_95, r.nees->lower_95, r.nees->upper_95,
        r.nees->rotation_mean, r.nees->position_mean);
  } else {
    s += "pose NEES: the estimate has no covariances\n";
  }
  return s;
}

}  // namespace mvio::eval
