#include <mvio/pipeline/initialization.h>

#include <algorithm>
#include <cmath>
#include <map>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <mvio/core/error.h>
#include <mvio/factors/imu_factor.h>
#include <mvio/factors/structureless_vision_factor.h>
#include <mvio/graph/batch_solver.h>

namespace mvio {
namespace {

/// Integrates the held IMU readings over [t_a, t_b] into pim: each sample is held until the
/// next one (as the estimator does). Returns false if no sample is at or before t_a.
bool integrateHeldImpl(PreintegratedImu* pim, const std::vector<ImuSample>& imu, Timestamp t_a,
                       Timestamp t_b) {
  auto it = std::upper_bound(imu.begin(), imu.end(), t_a,
                             [](Timestamp t, const ImuSample& s) { return t < s.t_ns; });
  if (it == imu.begin()) return false;
  --it;  // the last sample at or before t_a
  Timestamp t = t_a;
  while (t < t_b) {
    const auto next = std::next(it);
    const Timestamp until = (next != imu.end() && next->t_ns < t_b) ? next->t_ns : t_b;
    pim->integrate(it->omega_b, it->acc_b, nsToSeconds(until - t));
    t = until;
    if (next != imu.end() && next->t_ns <= t) it = next;
  }
  return true;
}

Key X(std::size_t i) { return symbol('x', i); }
Key V(std::size_t i) { return symbol('v', i); }
Key B(std::size_t i) { return symbol('b', i); }

/// Two unit rows orthogonal to f: N f = 0.
MatRC<2, 3> nullRows(const Vec3& f) {
  const Vec3 n = f.normalized();
  const Vec3 a = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 e1 = n.cross(a).normalized();
  const Vec3 e2 = n.cross(e1);
  MatRC<2, 3> N;
  N.row(0) = e1.transpose();
  N.row(1) = e2.transpose();
  return N;
}

struct Track {
  std::vector<std::size_t> frames;
  std::vector<Vec2> xy;
};

/// The gyro bias that makes the gyro's relative rotations agree with the epipolar geometry
/// of the tracks between keyframes k-1 and k: with R_ij(b) = dR_ij Exp(J_R_bg (b - b_hat)),
/// every feature pair (f_i, f_j) must satisfy t_ij . ((R_c R_ij R_c^T f_j) x f_i) = 0 for the
/// pair's translation direction t_ij (the smallest eigenvector of the sum of the outer
/// products). Gauss-Newton on b with t_ij re-solved at each step; the translation need not
/// be known, only nonzero.
Vec3 estimateGyroBias(const std::vector<WindowKeyframe>& window, const std::vector<ImuSample>& imu,
                      const EstimatorParams& params) {
  struct Pair {
    PreintegratedImu pim;
    std::vector<Vec3> fi, fj;
  };
  const Mat3 R_bc = params.T_b_c.rotation().matrix();
  std::vector<Pair> pairs;
  for (std::size_t k = 1; k < window.size(); ++k) {
    Pair p{PreintegratedImu(params.imu, ImuBias()), {}, {}};
    if (!integrateHeldImpl(&p.pim, imu, window[k - 1].t_ns, window[k].t_ns)) continue;
    std::map<std::uint64_t, Vec2> prev;
    for (const auto& o : window[k - 1].observations) prev[o.landmark] = o.xy;
    for (const auto& o : window[k].observations) {
      const auto it = prev.find(o.landmark);
      if (it == prev.end()) continue;
      p.fi.push_back(Vec3(it->second.x(), it->second.y(), 1.0).normalized());
      p.fj.push_back(Vec3(o.xy.x(), o.xy.y(), 1.0).normalized());
    }
    if (p.fi.size() >= 8) pairs.push_back(std::move(p));
  }
  Vec3 b = Vec3::Zero();
  if (pairs.empty()) return b;
  // Residuals of all pairs at bias b, each with its translation direction re-solved.
  const auto residuals = [&](const Vec3& bias, std::vector<Vec3>* t_dirs) {
    std::vector<double> r;
    for (std::size_t q = 0; q < pairs.size(); ++q) {
      const Pair& p = pairs[q];
      const Mat3 R_ij = p.pim.deltaR() * expMap(p.pim.J_R_bg() * bias);
      const Mat3 R_c = R_bc.transpose() * R_ij * R_bc;  // camera j into camera i
      Mat3 M = Mat3::Zero();
      std::vector<Vec3> n(p.fi.size());
      for (std::size_t a = 0; a < p.fi.size(); ++a) {
        n[a] = (R_c * p.fj[a]).cross(p.fi[a]);
        M += n[a] * n[a].transpose();
      }
      Vec3 t;
      if (t_dirs && t_dirs->size() == pairs.size()) {
        t = (*t_dirs)[q];
      } else {
        t = Eigen::SelfAdjointEigenSolver<Mat3>(M).eigenvectors().col(0);
        if (t_dirs) t_dirs->push_back(t);
      }
      for (const Vec3& v : n) r.push_back(t.dot(v));
    }
    return r;
  };
  for (int it = 0; it < 10; ++it) {
    std::vector<Vec3> t_dirs;
    const std::vector<double> r0 = residuals(b, &t_dirs);
    const Eigen::Map<const VecX> e(r0.data(), static_cast<Eigen::Index>(r0.size()));
    MatX J(e.size(), 3);
    constexpr double h = 1e-6;
    for (int c = 0; c < 3; ++c) {
      Vec3 bp = b;
      bp(c) += h;
      const std::vector<double> r1 = residuals(bp, &t_dirs);
      J.col(c) = (Eigen::Map<const VecX>(r1.data(), e.size()) - e) / h;
    }
    const Mat3 H = J.transpose() * J;
    if (H.determinant() <= 0.0) break;
    const Vec3 step = -H.ldlt().solve(J.transpose() * e);
    if (!step.allFinite()) break;
    b += step;
    if (step.norm() < 1e-6) break;
  }
  return b.allFinite() && b.norm() < 1.0 ? b : Vec3::Zero();
}

}  // namespace

bool integrateHeld(PreintegratedImu* pim, const std::vector<ImuSample>& imu, Timestamp t_a,
                   Timestamp t_b) {
  return integrateHeldImpl(pim, imu, t_a, t_b);
}

std::optional<InitialState> staticInitialize(const std::vector<ImuSample>& imu,
                                             const ImuParams& params, const StaticInitParams& o,
                                             std::string* why) {
  const auto fail = [&](std::string reason) -> std::optional<InitialState> {
    if (why) *why = std::move(reason);
    return std::nullopt;
  };
  if (imu.size() < 10) return fail("fewer than 10 IMU samples");
  const Timestamp t_end = imu.back().t_ns;
  const Timestamp t_begin = t_end - secondsToNs(o.window_s);
  if (imu.front().t_ns > t_begin) return fail("less IMU than the static window");
  Vec3 sw = Vec3::Zero(), sa = Vec3::Zero(), sww = Vec3::Zero(), saa = Vec3::Zero();
  int n = 0;
  for (auto it = imu.rbegin(); it != imu.rend() && it->t_ns >= t_begin; ++it, ++n) {
    sw += it->omega_b;
    sa += it->acc_b;
    sww += it->omega_b.cwiseProduct(it->omega_b);
    saa += it->acc_b.cwiseProduct(it->acc_b);
  }
  const Vec3 mw = sw / n, ma = sa / n;
  const Vec3 stdw = (sww / n - mw.cwiseProduct(mw)).cwiseMax(0.0).cwiseSqrt();
  const Vec3 stda = (saa / n - ma.cwiseProduct(ma)).cwiseMax(0.0).cwiseSqrt();
  const double g = params.gravity_w.norm();
  if (stdw.maxCoeff() > o.max_gyro_std) {
    return fail(fmt::format("moving: gyro standard deviation {:.4f} rad/s > {}", stdw.maxCoeff(),
                            o.max_gyro_std));
  }
  if (stda.maxCoeff() > o.max_accel_std) {
    return fail(fmt::format("moving: accelerometer standard deviation {:.3f} m/s^2 > {}",
                            stda.maxCoeff(), o.max_accel_std));
  }
  if (mw.norm() > o.max_mean_gyro) {
    return fail(fmt::format("rotating: mean gyro {:.4f} rad/s > {}", mw.norm(), o.max_mean_gyro));
  }
  if (std::abs(ma.norm() - g) > o.max_gravity_error) {
    return fail(
        fmt::format("mean specific force {:.3f} m/s^2 is not gravity ({:.3f})", ma.norm(), g));
  }
  // At rest the accelerometer measures R_w_b^T (0 - g_w): its direction in the world is -g.
  const Vec3 up_w = -params.gravity_w.normalized();
  const Eigen::Quaterniond q = Eigen::Quaterniond::FromTwoVectors(ma.normalized(), up_w);
  InitialState s;
  s.t_ns = t_end;
  s.x = NavState(Pose3(SO3::projected(q.toRotationMatrix()), Vec3::Zero()), Vec3::Zero());
  s.bias = ImuBias(mw, Vec3::Zero());
  s.method = "static";
  s.report = fmt::format(
      "static start: {} IMU samples over {:.2f} s at rest; gyro bias ({:.5f}, {:.5f}, {:.5f}) "
      "rad/s; |f| = {:.3f} m/s^2",
      n, o.window_s, mw.x(), mw.y(), mw.z(), ma.norm());
  return s;
}

AlignmentResult alignVisualInertial(const std::vector<WindowKeyframe>& window,
                                    const std::vector<ImuSample>& imu,
                                    const EstimatorParams& params, const AlignmentParams& o) {
  AlignmentResult res;
  const std::size_t K = window.size();
  if (K < 4) {
    res.why = "fewer than 4 keyframes";
    return res;
  }
  for (std::size_t k = 1; k < K; ++k) {
    if (window[k].t_ns <= window[k - 1].t_ns) {
      throw InputError("alignVisualInertial", 0, "t_ns", "keyframe times must increase");
    }
  }
  const double G = params.imu.gravity_w.norm();
  const Mat3 R_bc = params.T_b_c.rotation().matrix();
  const Vec3 p_bc = params.T_b_c.translation();

  // Tracks over the window.
  std::map<std::uint64_t, Track> tracks;
  for (std::size_t k = 0; k < K; ++k) {
    for (const auto& ob : window[k].observations) {
      Track& t = tracks[ob.landmark];
      t.frames.push_back(k);
      t.xy.push_back(ob.xy);
    }
  }

  const auto linearSolve = [&](const ImuBias& bias, Vec3* v0, Vec3* g0, std::vector<Mat3>* R,
                               std::vector<Vec3>* dp, std::vector<Vec3>* dv, std::vector<double>* T,
                               int* used, std::string* why) -> bool {
    PreintegratedImu pim(params.imu, bias);
    R->assign(K, Mat3::Identity());
    dp->assign(K, Vec3::Zero());
    dv->assign(K, Vec3::Zero());
    T->assign(K, 0.0);
    for (std::size_t k = 1; k < K; ++k) {
      if (!integrateHeldImpl(&pim, imu, window[k - 1].t_ns, window[k].t_ns)) {
        *why = "no IMU sample before the window";
        return false;
      }
      (*R)[k] = pim.deltaR();
      (*dp)[k] = pim.deltaP();
      (*dv)[k] = pim.deltaV();
      (*T)[k] = pim.dt();
    }
    // Parametrisation u = [v0; g] = P z + u0: free gravity first, then |g| = G imposed.
    const auto solve = [&](const MatX& P, const VecX& u0, VecX* z) -> bool {
      const int nz = static_cast<int>(P.cols());
      MatX S = MatX::Zero(nz, nz);
      VecX s = VecX::Zero(nz);
      *used = 0;
      for (const auto& track : tracks) {
        const auto& t = track.second;  // a plain reference: lambdas below capture it
        if (t.frames.size() < 3) continue;
        // Parallax between the first and any other ray in frame 0.
        const auto ray = [&](std::size_t i) {
          return ((*R)[t.frames[i]] * R_bc * Vec3(t.xy[i].x(), t.xy[i].y(), 1.0)).normalized();
        };
        double parallax = 0.0;
        for (std::size_t i = 1; i < t.frames.size(); ++i) {
          parallax = std::max(parallax, std::acos(std::clamp(ray(0).dot(ray(i)), -1.0, 1.0)));
        }
        if (parallax * 180.0 / M_PI < o.min_parallax_deg) continue;
        Mat3 HLL = Mat3::Zero();
        MatX HLu = MatX::Zero(3, nz);
        MatX Huu = MatX::Zero(nz, nz);
        Vec3 bL = Vec3::Zero();
        VecX bu = VecX::Zero(nz);
        for (std::size_t i = 0; i < t.frames.size(); ++i) {
          const std::size_t k = t.frames[i];
          const Mat3 R_wc = (*R)[k] * R_bc;
          const MatRC<2, 3> A_L = nullRows(Vec3(t.xy[i].x(), t.xy[i].y(), 1.0)) * R_wc.transpose();
          MatRC<2, 6> A_u;
          A_u << -A_L * (*T)[k], -A_L * (0.5 * (*T)[k] * (*T)[k]);
          const Vec2 r = A_L * ((*dp)[k] + (*R)[k] * p_bc) - A_u * u0;
          const MatX Az = A_u * P;
          HLL += A_L.transpose() * A_L;
          HLu += A_L.transpose() * Az;
          Huu += Az.transpose() * Az;
          bL += A_L.transpose() * r;
          bu += Az.transpose() * r;
        }
        Eigen::SelfAdjointEigenSolver<Mat3> eig(HLL);
        if (eig.eigenvalues()(0) < 1e-6 * eig.eigenvalues()(2)) continue;
        const Mat3 HLLi = HLL.inverse();
        S += Huu - HLu.transpose() * HLLi * HLu;
        s += bu - HLu.transpose() * HLLi * bL;
        ++*used;
      }
      if (*used < o.min_landmarks) {
        *why = fmt::format("{} landmarks with 3 views and {} deg parallax (need {})", *used,
                           o.min_parallax_deg, o.min_landmarks);
        return false;
      }
      Eigen::LDLT<MatX> ldlt(S);
      if (ldlt.info() != Eigen::Success ||
          ldlt.vectorD().minCoeff() <= 1e-12 * ldlt.vectorD().maxCoeff()) {
        *why = "velocity and gravity are not observable in this window (degenerate motion)";
        return false;
      }
      *z = ldlt.solve(s);
      if (!z->allFinite()) {
        *why = "the linear alignment gave non-finite values";
        return false;
      }
      return true;
    };
    VecX z;
    if (!solve(MatX::Identity(6, 6), VecX::Zero(6), &z)) return false;
    *v0 = z.head<3>();
    *g0 = z.tail<3>();
    res.gravity_error = std::abs(g0->norm() / G - 1.0);
    if (res.gravity_error > o.max_gravity_error) {
      *why = fmt::format("the linear alignment's gravity is {:.2f} m/s^2 (expected {:.2f})",
                         g0->norm(), G);
      return false;
    }
    // Impose |g| = G: g = G g_hat + B dg, B orthonormal to g_hat, iterated.
    for (int it = 0; it < 4; ++it) {
      const Vec3 gh = g0->normalized();
      const MatRC<2, 3> N = nullRows(gh);
      MatX P = MatX::Zero(6, 5);
      P.topLeftCorner<3, 3>().setIdentity();
      P.bottomRightCorner<3, 2>() = N.transpose();
      VecX u0 = VecX::Zero(6);
      u0.tail<3>() = G * gh;
      if (!solve(P, u0, &z)) return false;
      *v0 = z.head<3>();
      *g0 = (G * gh + N.transpose() * z.tail<2>()).normalized() * G;
    }
    return true;
  };

  // The linear solve takes the gyro rotations as exact, so a gyro bias (EuRoC's reach 0.08
  // rad/s) bends them; the refinement estimates the bias, and the linear solve is repeated
  // with it until the bias settles.
  ImuBias bias(estimateGyroBias(window, imu, params), Vec3::Zero());
  Values values;
  FactorGraph graph;
  std::vector<std::size_t> vision;
  BatchSummary summary;
  const double sigma = params.pixel_sigma / params.focal_length;
  for (int pass = 0; pass < o.max_passes; ++pass) {
    Vec3 v0, g0;
    std::vector<Mat3> R;
    std::vector<Vec3> dp, dv;
    std::vector<double> T;
    int used = 0;
    std::string why;
    if (!linearSolve(bias, &v0, &g0, &R, &dp, &dv, &T, &used, &why)) {
      res.why = why;
      return res;
    }
    res.landmarks = used;
    // Into a world frame with gravity along -z (yaw: that of keyframe 0's body frame).
    const Mat3 R_align =
        Eigen::Quaterniond::FromTwoVectors(g0.normalized(), params.imu.gravity_w.normalized())
            .toRotationMatrix();
    values = Values();
    for (std::size_t k = 0; k < K; ++k) {
      const Vec3 p = v0 * T[k] + 0.5 * g0 * T[k] * T[k] + dp[k];
      const Vec3 v = v0 + g0 * T[k] + dv[k];
      values.insert(X(k), Pose3(SO3::projected(R_align * R[k]), R_align * p));
      values.insert(V(k), Vec3(R_align * v));
      values.insert(B(k), bias);
    }
    graph = FactorGraph();
    Mat15 cov = Mat15::Zero();
    cov.diagonal() << Vec3::Constant(0.1 * 0.1), Vec3::Constant(1e-3 * 1e-3),
        Vec3::Constant(2.0 * 2.0), Vec3::Constant(0.1 * 0.1), Vec3::Constant(0.5 * 0.5);
    graph.emplace<StatePriorFactor>(X(0), V(0), B(0), values.at<Pose3>(X(0)), values.at<Vec3>(V(0)),
                                    ImuBias(), cov);
    for (std::size_t k = 1; k < K; ++k) {
      PreintegratedImu pim(params.imu, bias);
      integrateHeldImpl(&pim, imu, window[k - 1].t_ns, window[k].t_ns);
      graph.emplace<ImuFactor>(X(k - 1), V(k - 1), X(k), V(k), B(k - 1), pim);
      graph.emplace<BiasRandomWalkFactor>(B(k - 1), B(k), pim.dt(), params.imu);
    }
    vision.clear();
    for (const auto& [id, t] : tracks) {
      if (t.frames.size() < 3) continue;
      std::vector<Key> keys;
      for (std::size_t f : t.frames) keys.push_back(X(f));
      vision.push_back(graph.size());
      graph.emplace<StructurelessVisionFactor>(keys, t.xy, sigma, params.T_b_c,
                                               params.triangulation);
    }
    BatchParams bp;
    bp.max_iterations = o.refinement_iterations;
    summary = optimize(graph, values, bp);
    if (!summary.usable()) {
      res.why = "the window refinement failed: " + summary.message;
      return res;
    }
    const ImuBias refined = values.at<ImuBias>(B(0));
    const double change = (refined.gyro() - bias.gyro()).norm();
    bias = ImuBias(refined.gyro(), Vec3::Zero());
    if (change < 1e-3) break;
  }
  // Median reprojection error of the landmarks that triangulate.
  std::vector<double> px;
  for (std::size_t f : vision) {
    const auto& factor = dynamic_cast<const StructurelessVisionFactor&>(*graph.factors()[f]);
    const auto lin = factor.linearizeFull(values);
    if (lin.landmark.status != TriangulationStatus::kValid) continue;
    for (Eigen::Index i = 0; i + 1 < lin.e.size(); i += 2) {
      px.push_back(lin.e.segment<2>(i).norm() * params.pixel_sigma);
    }
  }
  if (px.size() < 2u * static_cast<std::size_t>(o.min_landmarks)) {
    res.why = fmt::format("only {} observations triangulate after refinement", px.size());
    return res;
  }
  std::nth_element(px.begin(), px.begin() + static_cast<std::ptrdiff_t>(px.size() / 2), px.end());
  res.median_reprojection_px = px[px.size() / 2];
  if (res.median_reprojection_px > o.max_reprojection_px) {
    res.why = fmt::format("median reprojection error {:.2f} px after refinement (max {})",
                          res.median_reprojection_px, o.max_reprojection_px);
    return res;
  }
  for (std::size_t k = 0; k < K; ++k) {
    res.states.emplace_back(values.at<Pose3>(X(k)), values.at<Vec3>(V(k)));
    res.biases.push_back(values.at<ImuBias>(B(k)));
    if (!res.states.back().pose().translation().allFinite() ||
        !res.states.back().velocity().allFinite()) {
      res.why = "the refinement gave non-finite states";
      res.states.clear();
      return res;
    }
  }
  res.ok = true;
  const ImuBias& b = res.biases.back();
  res.why = fmt::format(
      "visual-inertial alignment over {} keyframes ({:.2f} s), {} landmarks: |g| linear "
      "{:.1f}% off, |v| {:.2f} m/s, gyro bias ({:.4f}, {:.4f}, {:.4f}) rad/s, median "
      "reprojection {:.2f} px, {} iterations",
      K, nsToSeconds(window.back().t_ns - window.front().t_ns), res.landmarks,
      100.0 * res.gravity_error, res.states.back().velocity().norm(), b.gyro().x(), b.gyro().y(),
      b.gyro().z(), res.median_reprojection_px, summary.iterations);
  return res;
}

}  // namespace mvio
