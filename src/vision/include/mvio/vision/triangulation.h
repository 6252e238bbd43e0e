#pragma once
/// Triangulation of a point from two or more calibrated views: a linear least-squares
/// estimate (the point nearest to all bearing rays), refined by Gauss-Newton on the
/// reprojection error in normalised image coordinates, with a status for each way it can
/// fail. Never returns a NaN point as valid.
#include <vector>

#include <mvio/geometry/pose3.h>

namespace mvio {

enum class TriangulationStatus {
  kValid,
  kTooFewViews,   ///< fewer than 2 observations
  kDegenerate,    ///< too little parallax between the bearings (or a singular system)
  kBehindCamera,  ///< the point lies behind one of the cameras
  kTooFar,        ///< farther than max_distance from the first camera
  kOutlier,       ///< an observation's reprojection error exceeds the threshold
};
const char* toString(TriangulationStatus s);

struct TriangulationOptions {
  /// Minimum angle between the most divergent pair of bearings [deg] (about 1-2 degrees:
  /// below it depth is unconstrained in practice).
  double min_parallax_deg = 1.0;
  /// Points farther than this from the first camera are refused [m].
  double max_distance = 100.0;
  /// Largest reprojection error accepted, in normalised image units (pixels / focal length).
  double max_reprojection_error = 3.0 / 450.0;
  int refinement_iterations = 10;
  /// Refinement stops when a step is below this fraction of the distance to the first
  /// camera.
  double step_tolerance = 1e-6;
};

struct TriangulationResult {
  TriangulationStatus status = TriangulationStatus::kTooFewViews;
  Vec3 p_w = Vec3::Zero();  ///< meaningful only when status == kValid
  double parallax_deg = 0.0;
  double max_reprojection_error = 0.0;  ///< normalised units
  bool valid() const { return status == TriangulationStatus::kValid; }
};

/// `T_w_c[i]`: pose of camera i in the world; `xy[i]`: the observation in normalised image
/// coordinates (x/z, y/z) of camera i (undistorted).
TriangulationResult triangulate(const std::vector<Pose3>& T_w_c, const std::vector<Vec2>& xy,
                                const TriangulationOptions& options = {});

}  // namespace mvio
