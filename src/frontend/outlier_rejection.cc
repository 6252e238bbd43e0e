#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Eigenvalues>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include <mvio/core/assert.h>
#include <mvio/frontend/outlier_rejection.h>

namespace mvio::frontend {
namespace {

constexpr std::size_t kMinPoints = 8;

// splitmix64: a small, fast generator whose sequence is the same on every platform.
struct SplitMix {
  std::uint64_t state;
  std::uint64_t next() {
    std::uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  std::size_t below(std::size_t n) { return static_cast<std::size_t>(next() % n); }
};

// RANSAC iterations for `confidence` with an inlier ratio w and samples of s points.
int requiredIterations(double w, int s, double confidence, int max_iterations) {
  if (w >= 1.0) return 0;
  const double ws = std::pow(w, s);
  if (ws <= 0.0) return max_iterations;
  const double n = std::log(1.0 - confidence) / std::log(1.0 - ws);
  if (!std::isfinite(n) || n > max_iterations) return max_iterations;
  return static_cast<int>(std::ceil(n));
}

void keepAll(std::size_t n, std::vector<std::uint8_t>* inliers, RansacResult* r) {
  inliers->assign(n, 1);
  r->inliers = static_cast<int>(n);
  r->estimated = false;
}

// The pieces of the Sampson distance that do not depend on t, for one pair.
struct Pair {
  Vec3 a;  // R_cur_prev (x_prev, 1)
  Vec3 b;  // (x_cur, 1)
};

// Squared Sampson distance of one pair to E = [t]x R, with a = R x1 and Rt = R^T.
double sampsonSquared(const Pair& p, const Mat3& Rt, const Vec3& t) {
  const Vec3 Ex1 = t.cross(p.a);
  const double e = p.b.dot(Ex1);
  const Vec3 tb = t.cross(p.b);
  // E^T x2 = R^T [t]x^T x2 = -R^T (t x x2): its first two components.
  const double g0 = Rt.row(0).dot(tb), g1 = Rt.row(1).dot(tb);
  const double den = Ex1.x() * Ex1.x() + Ex1.y() * Ex1.y() + g0 * g0 + g1 * g1;
  if (!(den > 0.0)) return e == 0.0 ? 0.0 : std::numeric_limits<double>::infinity();
  return e * e / den;
}

// Squared reprojection error after the rotation alone (the t = 0 model).
double rotationSquared(const Pair& p) {
  if (!(p.a.z() > 1e-9)) return std::numeric_limits<double>::infinity();
  const double u = p.a.x() / p.a.z() - p.b.x(), v = p.a.y() / p.a.z() - p.b.y();
  return u * u + v * v;
}

}  // namespace

double sampsonDistance(const Vec2& xy_prev, const Vec2& xy_cur, const Mat3& R_cur_prev,
                       const Vec3& t) {
  const Pair p{R_cur_prev * Vec3(xy_prev.x(), xy_prev.y(), 1.0), Vec3(xy_cur.x(), xy_cur.y(), 1.0)};
  return std::sqrt(sampsonSquared(p, R_cur_prev.transpose(), t));
}

RansacResult ransacKnownRotation(std::span<const Vec2> xy_prev, std::span<const Vec2> xy_cur,
                                 const SO3& R_prev_cur, const RansacOptions& o,
                                 std::vector<std::uint8_t>* inliers) {
  MVIO_ASSERT(inliers != nullptr, "inliers must not be null");
  MVIO_ASSERT(xy_prev.size() == xy_cur.size(), "{} previous and {} current points", xy_prev.size(),
              xy_cur.size());
  RansacResult r;
  const std::size_t n = xy_prev.size();
  if (n < kMinPoints) {
    keepAll(n, inliers, &r);
    return r;
  }
  r.estimated = true;
  const Mat3 R = R_prev_cur.matrix().transpose();  // R_cur_prev
  const Mat3 Rt = R_prev_cur.matrix();
  const double thr2 = o.threshold * o.threshold;

  // Small fixed-capacity buffers would do for a front-end, but n is not bounded here; the
  // tracker calls this once per frame, so one allocation of each is fine.
  std::vector<Pair> pairs(n);
  std::vector<Vec3> normals(n);  // a x b: t must be orthogonal to each
  for (std::size_t i = 0; i < n; ++i) {
    pairs[i].a = R * Vec3(xy_prev[i].x(), xy_prev[i].y(), 1.0);
    pairs[i].b = Vec3(xy_cur[i].x(), xy_cur[i].y(), 1.0);
    normals[i] = pairs[i].a.cross(pairs[i].b);
  }
  auto countWith = [&](const Vec3& t) {
    int c = 0;
    for (const Pair& p : pairs) c += sampsonSquared(p, Rt, t) <= thr2 ? 1 : 0;
    return c;
  };

  // The pure-rotation model first: sampled models must beat it strictly.
  int best = 0;
  for (const Pair& p : pairs) best += rotationSquared(p) <= thr2 ? 1 : 0;
  bool best_is_rotation = true;
  Vec3 best_t = Vec3::Zero();

  SplitMix rng{o.seed};
  int needed = requiredIterations(static_cast<double>(best) / static_cast<double>(n), 2,
                                  o.confidence, o.max_iterations);
  int it = 0;
  for (; it < needed && it < o.max_iterations; ++it) {
    const std::size_t i = rng.below(n);
    std::size_t j = rng.below(n - 1);
    j += j >= i ? 1 : 0;
    Vec3 t = normals[i].cross(normals[j]);
    const double norm = t.norm();
    if (!(norm > 1e-12 * (normals[i].norm() * normals[j].norm()) && norm > 1e-300)) continue;
    t /= norm;
    const int c = countWith(t);
    if (c > best) {
      best = c;
      best_t = t;
      best_is_rotation = false;
      needed = requiredIterations(static_cast<double>(best) / static_cast<double>(n), 2,
                                  o.confidence, o.max_iterations);
    }
  }
  r.iterations = it;

  if (!best_is_rotation) {
    // Least squares on the inliers: t spans the null space of sum n n^T.
    Mat3 A = Mat3::Zero();
    for (std::size_t i = 0; i < n; ++i) {
      if (sampsonSquared(pairs[i], Rt, best_t) <= thr2) A += normals[i] * normals[i].transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Mat3> es(A);
    if (es.info() == Eigen::Success) {
      const Vec3 t = es.eigenvectors().col(0).normalized();
      if (t.allFinite()) {
        const int c = countWith(t);
        if (c >= best) {
          best = c;
          best_t = t;
        }
      }
    }
  }

  inliers->resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double e2 =
        best_is_rotation ? rotationSquared(pairs[i]) : sampsonSquared(pairs[i], Rt, best_t);
    (*inliers)[i] = e2 <= thr2 ? 1 : 0;
  }
  r.inliers = best;
  r.pure_rotation = best_is_rotation;
  r.t_dir = best_is_rotation ? Vec3::Zero() : best_t;
  return r;
}

RansacResult ransacEssential(std::span<const Vec2> xy_prev, std::span<const Vec2> xy_cur,
                             const RansacOptions& o, std::vector<std::uint8_t>* inliers) {
  MVIO_ASSERT(inliers != nullptr, "inliers must not be null");
  MVIO_ASSERT(xy_prev.size() == xy_cur.size(), "{} previous and {} current points", xy_prev.size(),
              xy_cur.size());
  RansacResult r;
  const std::size_t n = xy_prev.size();
  if (n < kMinPoints) {
    keepAll(n, inliers, &r);
    return r;
  }
  // Vec2 is two contiguous doubles, so the points are a CV_64FC2 column without a copy.
  const cv::Mat p1(static_cast<int>(n), 1, CV_64FC2, const_cast<double*>(xy_prev.data()->data()));
  const cv::Mat p2(static_cast<int>(n), 1, CV_64FC2, const_cast<double*>(xy_cur.data()->data()));
  cv::Mat mask;
  cv::Mat E;
  try {
    E = cv::findEssentialMat(p1, p2, cv::Mat::eye(3, 3, CV_64F), cv::RANSAC, o.confidence,
                             o.threshold, o.max_iterations, mask);
  } catch (const cv::Exception&) {
    E.release();
  }
  if (E.rows != 3 || E.cols != 3 || mask.total() != n) {
    keepAll(n, inliers, &r);
    return r;
  }
  r.estimated = true;
  inliers->resize(n);
  int c = 0;
  for (std::size_t i = 0; i < n; ++i) {
    (*inliers)[i] = mask.at<std::uint8_t>(static_cast<int>(i)) ? 1 : 0;
    c += (*inliers)[i];
  }
  r.inliers = c;
  return r;
}

}  // namespace mvio::frontend
