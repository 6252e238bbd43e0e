#pragma once
/// Epipolar outlier rejection between two frames on undistorted normalised coordinates
/// (x/z, y/z): a 2-point RANSAC on the translation direction when the rotation is known, and
/// the 5-point essential-matrix RANSAC when it is not. Used by FeatureTracker; exposed for
/// tests and for callers with their own matches.
#include <cstdint>
#include <span>
#include <vector>

#include <mvio/core/types.h>
#include <mvio/geometry/so3.h>

namespace mvio::frontend {

struct RansacOptions {
  double threshold = 1e-3;  ///< Sampson distance [normalised units: pixels / focal length]
  double confidence = 0.999;
  int max_iterations = 200;
  std::uint64_t seed = 1;
};

struct RansacResult {
  bool estimated = false;  ///< false: too few points (fewer than 8), all kept as inliers
  int inliers = 0;
  int iterations = 0;
  /// The best model was zero translation (pure rotation: the rotation-compensated points
  /// coincide within the threshold); known-rotation RANSAC only.
  bool pure_rotation = false;
  /// Unit translation direction t of x_cur = R_cur_prev x_prev + t (sign unknown); zero
  /// for pure rotation and for the essential-matrix RANSAC.
  Vec3 t_dir = Vec3::Zero();
};

/// 2-point RANSAC with R_prev_cur known (as FeatureTracker::track takes it): with
/// a = R_prev_cur^T (x_prev, 1) and b = (x_cur, 1) the epipolar constraint b^T [t]x a = 0 is
/// linear in t, so two pairs give t = (a1 x b1) x (a2 x b2). A pure-rotation hypothesis
/// (t = 0, error |pi(a) - x_cur|) competes with the sampled ones, so a rotation without
/// translation keeps its points. The best t is refined on its inliers. `inliers` gets one
/// 0/1 per pair.
RansacResult ransacKnownRotation(std::span<const Vec2> xy_prev, std::span<const Vec2> xy_cur,
                                 const SO3& R_prev_cur, const RansacOptions& options,
                                 std::vector<std::uint8_t>* inliers);

/// OpenCV's 5-point RANSAC (cv::findEssentialMat) on the same coordinates.
RansacResult ransacEssential(std::span<const Vec2> xy_prev, std::span<const Vec2> xy_cur,
                             const RansacOptions& options, std::vector<std::uint8_t>* inliers);

/// The Sampson distance of a pair to the epipolar geometry E = [t]x R_cur_prev
/// (normalised units).
double sampsonDistance(const Vec2& xy_prev, const Vec2& xy_cur, const Mat3& R_cur_prev,
                       const Vec3& t);

}  // namespace mvio::frontend
