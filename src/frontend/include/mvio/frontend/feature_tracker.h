#pragma once
/// The visual front-end: corners spread on a grid, tracked frame to frame by pyramidal KLT
/// (seeded by the gyro's rotation), checked forward-backward and by RANSAC, undistorted with
/// the camera model. Images come in as GrayImage, features go out with Eigen coordinates;
/// OpenCV stays inside this module. See docs/architecture.md, "Front-end".
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <mvio/core/image.h>
#include <mvio/core/time.h>
#include <mvio/core/types.h>
#include <mvio/geometry/so3.h>
#include <mvio/vision/camera.h>

namespace mvio::frontend {

struct FrontendParams {
  // Detection: Shi-Tomasi corners (the smaller eigenvalue of the structure tensor), at most
  // a quota per grid cell, never closer than min_distance_px to another feature.
  int max_features = 150;         ///< features kept per frame (tracked + new)
  int grid_cols = 8;              ///< detection grid across the image (cells)
  int grid_rows = 6;              ///< detection grid down the image (cells)
  double min_distance_px = 20.0;  ///< least distance between features [px]
  /// A corner's score relative to the strongest in its own grid cell (so dark cells get
  /// corners too): candidates below quality_level * (cell maximum) are ignored.
  double quality_level = 0.01;
  /// Absolute floor of the score, the smaller eigenvalue of the mean of g g^T over
  /// corner_block x corner_block pixels, g the image gradient [(grey levels / px)^2]:
  /// keeps noise out of uniform cells.
  double min_corner_score = 10.0;
  int corner_block = 5;  ///< structure-tensor window [px], odd, 3..9
  /// New corners are refined to sub-pixel accuracy (cv::cornerSubPix) in a window of
  /// 2 * subpixel_window + 1 pixels; 0: integer positions.
  int subpixel_window = 3;
  /// Detect only when fewer than this fraction of max_features are tracked, or when some
  /// grid cell has no feature. Cells below their quota (max_features / cells) are searched;
  /// a cell searched in vain rests for 10 frames unless it loses features or its gradient
  /// activity grows. When the budget is full, corners for empty cells replace the youngest
  /// tracks of the cells above their quota (FrameResult::evicted).
  double detect_below = 0.95;
  /// Features closer than this to the image border are dropped; new corners keep at
  /// least max(border_px, klt_window / 2 + 1) from it [px].
  int border_px = 6;

  // Tracking: pyramidal Lucas-Kanade between consecutive frames.
  int klt_window = 15;              ///< KLT window side [px], odd
  int pyramid_levels = 3;           ///< levels above full resolution (OpenCV maxLevel)
  int klt_max_iterations = 20;      ///< per pyramid level
  double klt_epsilon_px = 0.03;     ///< stop when the update is below this [px]
  double max_fb_error_px = 0.5;     ///< forward-backward check [px]
  int backward_pyramid_levels = 1;  ///< the backward pass starts at the true position
  /// Tracks that come closer than this to an older track are dropped [px].
  double merge_distance_px = 8.0;

  // Refinement: each track is aligned to its reference patch (9x9 pixels, taken where the
  // track started or was last re-anchored) with an affine warp and gain/offset
  // normalisation, by inverse-compositional Gauss-Newton from the KLT result (the rotation
  // prior, when given, also predicts the warp). Frame-to-frame KLT alone drifts when
  // patches deform (rotation about the optical axis, scale): on the rendered sequence,
  // tracks 20-40 frames old are off by 0.8 px (median) without it, 0.23 px with it.
  bool refine_to_reference = true;
  double min_refine_ncc = 0.85;      ///< least normalised cross-correlation to accept it
  double max_refine_shift_px = 1.0;  ///< largest accepted move away from the KLT result [px]
  /// A new reference is taken when an entry of (affine warp - identity) exceeds this, or
  /// when the refinement fails (the track then goes on with its KLT position).
  double max_reference_deformation = 0.25;
  /// Prior standard deviation of the change of each affine entry from one frame to the next.
  double reference_affine_step = 0.02;

  /// Gaussian pre-filter of the image before everything else [px]; 0: none. Makes the
  /// bilinear interpolation of sharp edges unbiased and halves the pixel noise.
  double prefilter_sigma_px = 0.8;

  // Outlier rejection: 2-point RANSAC on the translation direction when the rotation is
  // given, 5-point essential-matrix RANSAC otherwise, on undistorted normalised points.
  double ransac_threshold_px = 1.0;  ///< Sampson distance, converted by the focal length [px]
  double ransac_confidence = 0.999;
  int ransac_max_iterations = 200;
  std::uint64_t ransac_seed = 1;  ///< with the frame count: deterministic for a sequence

  /// TrackingState::kLost below this many features, or below this many tracked from the
  /// previous frame when there was one.
  int min_features_ok = 30;

  /// InputError (source "frontend", field = the parameter's name) when out of range.
  void validate() const;
};

/// One tracked feature in one frame.
struct Feature {
  std::uint64_t track = 0;  ///< unique, never reused; kept while tracked
  Vec2 uv = Vec2::Zero();   ///< distorted pixel (pixel centres at integers, as CameraModel)
  Vec2 xy = Vec2::Zero();   ///< undistorted normalised coordinates (x/z, y/z)
  int age = 0;              ///< frames tracked so far (0: detected in this frame)
};

enum class TrackingState {
  kInitializing,  ///< no previous frame to track from (first frame, after reset()): all new
  kTracking,      ///< enough features tracked from the previous frame
  kLost,          ///< fewer than min_features_ok features, or tracked from the previous frame
};
const char* toString(TrackingState s);

struct FrameResult {
  Timestamp t_ns = 0;
  TrackingState state = TrackingState::kInitializing;
  std::vector<Feature> features;  ///< tracked ones first (previous order), then new ones
  int tracked = 0;                ///< continued from the previous frame, after all checks
  int detected = 0;               ///< new in this frame
  int lost_klt = 0;               ///< KLT did not converge, or left the image, or not undistortable
  int rejected_fb = 0;            ///< failed the forward-backward check
  int rejected_ransac = 0;        ///< epipolar outliers
  int merged = 0;                 ///< dropped for being on top of an older track
  int evicted = 0;             ///< young tracks dropped to make room in empty cells (budget full)
  int refined = 0;             ///< tracks aligned to their reference patch in this frame
  bool used_rotation = false;  ///< a rotation prior seeded KLT and the 2-point RANSAC
  double ms = 0.0;             ///< wall time of track() [ms]
  /// false after a tracking loss: the caller should re-initialise (the tracker itself goes
  /// on with what it has and detects new corners).
  bool ok() const { return state != TrackingState::kLost; }
};

/// The camera rotation between two frames from the body rotation: R_prev_cur =
/// R_b_c^T dR_b R_b_c, with dR_b = R_w_b(prev)^T R_w_b(cur) (e.g. the preintegrated gyro).
SO3 cameraRotationFromBody(const SO3& dR_b_prev_cur, const SO3& R_b_c);

/// Where a pixel of the previous frame is expected after a pure rotation: project(R_prev_cur^T
/// * unproject(uv_prev)) (exact for points at infinity). nullopt when it cannot be
/// unprojected or lands behind the camera; outside the image is returned as it is.
std::optional<Vec2> predictPixel(const CameraModel& camera, const Vec2& uv_prev,
                                 const SO3& R_prev_cur);

/// The number of threads OpenCV may use (process-wide; cv::setNumThreads): KLT spreads its
/// points over them. Results do not depend on it. n <= 0: OpenCV's default.
void setThreads(int n);
int threads();

class FeatureTracker {
 public:
  /// InputError for invalid parameters; the camera must be non-null.
  FeatureTracker(const FrontendParams& params, std::shared_ptr<const CameraModel> camera);
  ~FeatureTracker();
  FeatureTracker(FeatureTracker&&) noexcept;
  FeatureTracker& operator=(FeatureTracker&&) noexcept;
  FeatureTracker(const FeatureTracker&) = delete;
  FeatureTracker& operator=(const FeatureTracker&) = delete;

  /// Tracks the features of the previous frame into `image`, drops outliers, detects new
  /// corners where the grid has room. R_prev_cur: the rotation of the current camera frame
  /// into the previous one (it maps bearings seen in the current frame to the previous
  /// frame's axes), e.g. cameraRotationFromBody(gyro dR, R_b_c); nullopt: no prediction.
  /// InputError for an empty image, one whose size differs from the camera's, or a
  /// timestamp that does not increase. Deterministic whatever cv::setNumThreads says.
  FrameResult track(Timestamp t_ns, const GrayImage& image,
                    const std::optional<SO3>& R_prev_cur = std::nullopt);

  /// Drops all tracks and the previous frame (after a tracking loss); ids go on increasing.
  void reset();

  const FrontendParams& params() const;
  const CameraModel& camera() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace mvio::frontend
