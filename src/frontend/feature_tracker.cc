#include <mvio/frontend/feature_tracker.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include <fmt/format.h>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include <mvio/core/assert.h>
#include <mvio/core/error.h>
#include <mvio/frontend/outlier_rejection.h>

#include "corner_detector.h"
#include "patch_aligner.h"

namespace mvio::frontend {
namespace {

void require(bool ok, const char* field, const std::string& problem) {
  if (!ok) throw InputError("frontend", 0, field, problem);
}

// Known-rotation RANSAC keeping less than this fraction suggests a wrong rotation prior:
// the essential-matrix RANSAC, which does not use it, is tried as well.
constexpr double kRotationDoubtRatio = 0.6;
// Frames a grid cell rests after a search that found nothing to add, unless its gradient
// activity grows by this factor (new texture, light) or it loses features.
constexpr std::uint64_t kCellRestFrames = 10;
constexpr double kCellActivityGrowth = 1.3;

}  // namespace

void FrontendParams::validate() const {
  require(max_features > 0, "max_features", fmt::format("must be positive, is {}", max_features));
  require(grid_cols > 0 && grid_rows > 0, "grid_cols",
          fmt::format("the grid must have cells, is {}x{}", grid_cols, grid_rows));
  require(std::isfinite(min_distance_px) && min_distance_px > 0.0, "min_distance_px",
          "must be positive");
  require(std::isfinite(quality_level) && quality_level >= 0.0 && quality_level < 1.0,
          "quality_level", "must be in [0, 1)");
  require(std::isfinite(min_corner_score) && min_corner_score >= 0.0, "min_corner_score",
          "must be non-negative");
  require(corner_block >= 3 && corner_block <= 9 && corner_block % 2 == 1, "corner_block",
          fmt::format("must be odd in [3, 9], is {}", corner_block));
  require(subpixel_window >= 0 && subpixel_window <= 10, "subpixel_window", "must be in [0, 10]");
  require(std::isfinite(detect_below) && detect_below > 0.0 && detect_below <= 1.0, "detect_below",
          "must be in (0, 1]");
  require(border_px >= 0, "border_px", "must be non-negative");
  require(klt_window >= 5 && klt_window % 2 == 1, "klt_window",
          fmt::format("must be odd and at least 5, is {}", klt_window));
  require(pyramid_levels >= 0 && pyramid_levels <= 6, "pyramid_levels", "must be in [0, 6]");
  require(backward_pyramid_levels >= 0 && backward_pyramid_levels <= pyramid_levels,
          "backward_pyramid_levels", "must be in [0, pyramid_levels]");
  require(klt_max_iterations > 0, "klt_max_iterations", "must be positive");
  require(std::isfinite(klt_epsilon_px) && klt_epsilon_px > 0.0, "klt_epsilon_px",
          "must be positive");
  require(std::isfinite(max_fb_error_px) && max_fb_error_px > 0.0, "max_fb_error_px",
          "must be positive");
  require(std::isfinite(merge_distance_px) && merge_distance_px >= 0.0, "merge_distance_px",
          "must be non-negative");
  require(std::isfinite(min_refine_ncc) && min_refine_ncc >= -1.0 && min_refine_ncc <= 1.0,
          "min_refine_ncc", "must be in [-1, 1]");
  require(std::isfinite(max_refine_shift_px) && max_refine_shift_px > 0.0, "max_refine_shift_px",
          "must be positive");
  require(std::isfinite(max_reference_deformation) && max_reference_deformation > 0.0,
          "max_reference_deformation", "must be positive");
  require(std::isfinite(reference_affine_step) && reference_affine_step > 0.0,
          "reference_affine_step", "must be positive");
  require(
      std::isfinite(prefilter_sigma_px) && prefilter_sigma_px >= 0.0 && prefilter_sigma_px <= 3.0,
      "prefilter_sigma_px", "must be in [0, 3]");
  require(std::isfinite(ransac_threshold_px) && ransac_threshold_px > 0.0, "ransac_threshold_px",
          "must be positive");
  require(ransac_confidence > 0.0 && ransac_confidence < 1.0, "ransac_confidence",
          "must be in (0, 1)");
  require(ransac_max_iterations > 0, "ransac_max_iterations", "must be positive");
  require(min_features_ok >= 0, "min_features_ok", "must be non-negative");
}

const char* toString(TrackingState s) {
  switch (s) {
    case TrackingState::kInitializing:
      return "initializing";
    case TrackingState::kTracking:
      return "tracking";
    case TrackingState::kLost:
      return "lost";
  }
  return "unknown";
}

void setThreads(int n) { cv::setNumThreads(n <= 0 ? -1 : n); }
int threads() { return cv::getNumThreads(); }

SO3 cameraRotationFromBody(const SO3& dR_b_prev_cur, const SO3& R_b_c) {
  return R_b_c.inverse() * dR_b_prev_cur * R_b_c;
}

std::optional<Vec2> predictPixel(const CameraModel& camera, const Vec2& uv_prev,
                                 const SO3& R_prev_cur) {
  Vec3 f_prev;
  if (camera.unproject(uv_prev, &f_prev) != ProjectionStatus::kOk) return std::nullopt;
  const Vec3 f_cur = R_prev_cur.matrix().transpose() * f_prev;
  Vec2 uv;
  const ProjectionStatus st = camera.project(f_cur, &uv);
  if (st != ProjectionStatus::kOk && st != ProjectionStatus::kOutsideImage) return std::nullopt;
  return uv;
}

struct FeatureTracker::Impl {
  // Per-track state besides its pixel (pts) and normalised point (xy), which are kept in
  // their own arrays because OpenCV and RANSAC want them contiguous.
  struct Track {
    std::uint64_t id = 0;
    int age = 0;
    int slot = -1;                                    // its reference patch in `pool`, -1 if none
    Eigen::Matrix2f A = Eigen::Matrix2f::Identity();  // reference-to-image affine
    bool reanchor = false;                            // take a new reference this frame
  };

  FrontendParams p;
  std::shared_ptr<const CameraModel> camera;
  int width = 0, height = 0;
  int detect_border = 0;
  int quota = 1;  // features per cell in the first detection pass

  std::vector<cv::Mat> prev_pyr, cur_pyr;  // with derivatives: [img0, deriv0, img1, ...]
  cv::Mat filtered;                        // the pre-filtered input
  bool has_prev = false;
  Timestamp last_t = 0;
  std::uint64_t next_id = 1;
  std::uint64_t frames = 0;

  // The live tracks, as parallel arrays.
  std::vector<Track> tracks;
  std::vector<cv::Point2f> pts;
  std::vector<Vec2> xy;
  // Reference patches: a fixed pool, so tracks only move an index around.
  std::vector<detail::PatchReference> pool;
  std::vector<int> free_slots;

  // Per-frame scratch, sized once and reused.
  std::vector<cv::Point2f> next_pts, fb_cur, fb_back, refined;
  std::vector<std::uint8_t> status, status_back, inlier_mask, keep_flag;
  std::vector<int> keep, survivors, order;
  std::vector<Vec2> xy_prev_buf, xy_cur_buf;
  std::vector<Eigen::Matrix2f> predicted_warp;  // the rotation's effect on each patch
  std::vector<int> cell_count;
  std::vector<std::uint64_t> cell_rest_until;  // frame count until which a cell is not searched
  std::vector<int> cell_count_searched;        // its feature count when it was searched in vain
  std::vector<double> cell_activity_searched;  // and its gradient activity
  std::vector<std::uint8_t> cell_resting;      // this frame
  std::vector<float> scores;
  std::vector<std::int32_t> score_scratch;
  std::vector<detail::Corner> cell_candidates, leftovers;
  detail::DistanceGrid spacing, merging;

  Impl(const FrontendParams& params, std::shared_ptr<const CameraModel> cam)
      : p(params), camera(std::move(cam)) {
    p.validate();
    MVIO_ASSERT(camera != nullptr, "the front-end needs a camera");
    width = camera->width();
    height = camera->height();
    detect_border = std::max(p.border_px, p.klt_window / 2 + 1);
    detect_border = std::max(detect_border, p.corner_block / 2 + 2);
    const int cells = p.grid_cols * p.grid_rows;
    quota = std::max(1, p.max_features / cells);
    // At most max_features survive a frame; detection adds at most cells * quota (<=
    // max_features) before the eviction brings the count back.
    const auto cap = static_cast<std::size_t>(2 * p.max_features + 16);
    for (auto* v : {&next_pts, &fb_cur, &fb_back, &pts, &refined}) v->reserve(cap);
    for (auto* v : {&status, &status_back, &inlier_mask, &keep_flag}) v->reserve(cap);
    for (auto* v : {&keep, &survivors, &order, &free_slots}) v->reserve(cap);
    tracks.reserve(cap);
    xy.reserve(cap);
    xy_prev_buf.reserve(cap);
    xy_cur_buf.reserve(cap);
    predicted_warp.reserve(cap);
    if (p.refine_to_reference) {
      pool.resize(cap);
      for (std::size_t i = cap; i-- > 0;) free_slots.push_back(static_cast<int>(i));
    }
    cell_count.assign(static_cast<std::size_t>(cells), 0);
    cell_rest_until.assign(static_cast<std::size_t>(cells), 0);
    cell_count_searched.assign(static_cast<std::size_t>(cells), 0);
    cell_activity_searched.assign(static_cast<std::size_t>(cells), 0.0);
    cell_resting.assign(static_cast<std::size_t>(cells), 0);
    spacing.reset(width, height, p.min_distance_px);
    merging.reset(width, height, std::max(p.merge_distance_px, 1.0));
  }

  cv::Size window() const { return cv::Size(p.klt_window, p.klt_window); }
  cv::TermCriteria criteria() const {
    return cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, p.klt_max_iterations,
                            p.klt_epsilon_px);
  }
  bool inside(const cv::Point2f& q) const {
    const float b = static_cast<float>(p.border_px);
    return q.x >= b && q.y >= b && q.x <= static_cast<float>(width - 1) - b &&
           q.y <= static_cast<float>(height - 1) - b && std::isfinite(q.x) && std::isfinite(q.y);
  }
  int cellOf(float x, float y) const {
    const int c = std::clamp(
        static_cast<int>(x * static_cast<float>(p.grid_cols) / static_cast<float>(width)), 0,
        p.grid_cols - 1);
    const int r = std::clamp(
        static_cast<int>(y * static_cast<float>(p.grid_rows) / static_cast<float>(height)), 0,
        p.grid_rows - 1);
    return r * p.grid_cols + c;
  }
  bool undistort(const cv::Point2f& q, Vec2* out) const {
    Vec3 f;
    if (camera->unproject(Vec2(q.x, q.y), &f) != ProjectionStatus::kOk || !(f.z() > 1e-9)) {
      return false;
    }
    *out = Vec2(f.x() / f.z(), f.y() / f.z());
    return true;
  }

  void validateInput(Timestamp t_ns, const GrayImage& image) const {
    if (image.empty()) throw InputError("frontend", 0, "image", "the image is empty");
    if (image.pixels.size() !=
        static_cast<std::size_t>(image.width) * static_cast<std::size_t>(image.height)) {
      throw InputError("frontend", 0, "image",
                       fmt::format("{} pixels for a {}x{} image", image.pixels.size(), image.width,
                                   image.height));
    }
    if (image.width != width || image.height != height) {
      throw InputError("frontend", 0, "image",
                       fmt::format("the image is {}x{} but the camera is {}x{}", image.width,
                                   image.height, width, height));
    }
    if (has_prev && t_ns <= last_t) {
      throw InputError("frontend", 0, "t_ns",
                       fmt::format("timestamps must increase: {} after {}", t_ns, last_t));
    }
  }

  void releaseSlot(Track& t) {
    if (t.slot >= 0) free_slots.push_back(t.slot);
    t.slot = -1;
  }
  // Keeps the tracks (and their points) whose flag is set, in order; frees the others'
  // reference patches.
  void compact(const std::vector<std::uint8_t>& flags) {
    std::size_t dst = 0;
    for (std::size_t i = 0; i < tracks.size(); ++i) {
      if (!flags[i]) {
        releaseSlot(tracks[i]);
        continue;
      }
      tracks[dst] = tracks[i];
      pts[dst] = pts[i];
      xy[dst] = xy[i];
      ++dst;
    }
    tracks.resize(dst);
    pts.resize(dst);
    xy.resize(dst);
  }

  // The part of a grid cell where corners may be detected.
  cv::Rect cellRegion(int cell) const {
    const int c = cell % p.grid_cols, r = cell / p.grid_cols;
    const cv::Rect cell_rect(c * width / p.grid_cols, r * height / p.grid_rows,
                             (c + 1) * width / p.grid_cols - c * width / p.grid_cols,
                             (r + 1) * height / p.grid_rows - r * height / p.grid_rows);
    const cv::Rect area(detect_border, detect_border, width - 2 * detect_border,
                        height - 2 * detect_border);
    return cell_rect & area;
  }
  // Mean |gx| + |gy| (Scharr units) over every other row of a cell: a cheap sign of change.
  double cellActivity(int cell) const {
    const cv::Rect region = cellRegion(cell);
    std::int64_t sum = 0;
    int n = 0;
    for (int y = region.y; y < region.y + region.height; y += 2) {
      const cv::Vec2s* d = cur_pyr[1].ptr<cv::Vec2s>(y) + region.x;
      std::int32_t row = 0;
      for (int x = 0; x < region.width; ++x) row += std::abs(d[x][0]) + std::abs(d[x][1]);
      sum += row;
      n += region.width;
    }
    return n > 0 ? static_cast<double>(sum) / n : 0.0;
  }

  // Scores one grid cell, finds its corners and accepts the strongest up to the quota;
  // the others go to `leftovers` for the second pass.
  template <class Accept>
  void searchCell(int cell, std::size_t keep_per_cell, Accept& accept) {
    const cv::Rect region = cellRegion(cell);
    if (region.width < 1 || region.height < 1) return;
    // One more pixel around, so that every pixel of the region has its 3x3 neighbourhood.
    const cv::Rect rect(region.x - 1, region.y - 1, region.width + 2, region.height + 2);
    detail::shiTomasiScores(cur_pyr[1], rect, p.corner_block, &scores, &score_scratch);
    float strongest = 0.0f;
    for (int i = 1; i + 1 < rect.height; ++i) {
      const float* row = scores.data() + static_cast<std::size_t>(i * rect.width);
      for (int x = 1; x + 1 < rect.width; ++x) strongest = std::max(strongest, row[x]);
    }
    const float threshold = std::max(static_cast<float>(p.min_corner_score),
                                     static_cast<float>(p.quality_level) * strongest);
    if (strongest < threshold) return;
    cell_candidates.clear();
    detail::localMaxima(scores, rect, threshold, cell, &cell_candidates);
    const std::size_t top = std::min(keep_per_cell, cell_candidates.size());
    std::partial_sort(cell_candidates.begin(),
                      cell_candidates.begin() + static_cast<std::ptrdiff_t>(top),
                      cell_candidates.end(), detail::strongerFirst);
    for (std::size_t i = 0; i < top; ++i) {
      if (cell_count[static_cast<std::size_t>(cell)] < quota) {
        accept(cell_candidates[i]);
      } else {
        leftovers.push_back(cell_candidates[i]);
      }
    }
  }

  void trackExisting(const cv::Mat& image, const std::optional<SO3>& R_prev_cur, FrameResult* res);
  void mergeCloseTracks(FrameResult* res);
  void detect(FrameResult* res);
  void refineNew(std::size_t first_new, const cv::Mat& image);
  void updateReferences(const cv::Mat& image);
  void clearTracks() {
    for (Track& t : tracks) releaseSlot(t);
    tracks.clear();
    pts.clear();
    xy.clear();
  }
};

void FeatureTracker::Impl::trackExisting(const cv::Mat& image, const std::optional<SO3>& R_prev_cur,
                                         FrameResult* res) {
  const std::size_t n = pts.size();
  // Prediction: rotate each bearing into the current frame and project it.
  next_pts.resize(n);
  predicted_warp.assign(n, Eigen::Matrix2f::Identity());
  res->used_rotation = R_prev_cur.has_value();
  if (R_prev_cur) {
    const Mat3 R_cur_prev = R_prev_cur->matrix().transpose();
    for (std::size_t i = 0; i < n; ++i) {
      // The pixel and its Jacobian: d uv_cur / d uv_prev = J_cur R_cur_prev [J_prev^-1; 0],
      // with J_prev the projection Jacobian of the previous ray (x, y, 1) in x and y. It
      // predicts how the patch deforms (rotation about the optical axis, perspective).
      const Vec3 ray(xy[i].x(), xy[i].y(), 1.0);
      Vec2 uv, uv_prev;
      MatRC<2, 3> J_cur, J_prev;
      const ProjectionStatus st = camera->project(R_cur_prev * ray, &uv, &J_cur);
      const bool usable =
          (st == ProjectionStatus::kOk || st == ProjectionStatus::kOutsideImage) && uv.allFinite();
      next_pts[i] =
          usable ? cv::Point2f(static_cast<float>(uv.x()), static_cast<float>(uv.y())) : pts[i];
      Eigen::Matrix2f warp = Eigen::Matrix2f::Identity();
      if (usable && p.refine_to_reference) {
        camera->project(ray, &uv_prev, &J_prev);
        const Eigen::Matrix2d M = J_prev.leftCols<2>();
        if (std::abs(M.determinant()) > 1e-12) {
          const Eigen::Matrix2d W = J_cur * R_cur_prev.leftCols<2>() * M.inverse();
          if (W.allFinite()) warp = W.cast<float>();
        }
      }
      predicted_warp[i] = warp;
    }
  } else {
    std::copy(pts.begin(), pts.end(), next_pts.begin());
  }
  cv::calcOpticalFlowPyrLK(prev_pyr, cur_pyr, pts, next_pts, status, cv::noArray(), window(),
                           p.pyramid_levels, criteria(), cv::OPTFLOW_USE_INITIAL_FLOW);

  keep.clear();
  fb_cur.clear();
  fb_back.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (!status[i] || !inside(next_pts[i])) {
      ++res->lost_klt;
      continue;
    }
    keep.push_back(static_cast<int>(i));
    fb_cur.push_back(next_pts[i]);
    fb_back.push_back(pts[i]);  // the backward pass starts where the track came from
  }
  if (!keep.empty()) {
    cv::calcOpticalFlowPyrLK(cur_pyr, prev_pyr, fb_cur, fb_back, status_back, cv::noArray(),
                             window(), p.backward_pyramid_levels, criteria(),
                             cv::OPTFLOW_USE_INITIAL_FLOW);
  }
  // Forward-backward check, refinement against the reference patch, undistortion;
  // survivors index into keep.
  const float max_fb2 = static_cast<float>(p.max_fb_error_px * p.max_fb_error_px);
  const float max_shift2 = static_cast<float>(p.max_refine_shift_px * p.max_refine_shift_px);
  detail::AlignOptions ao;
  survivors.clear();
  xy_prev_buf.clear();
  xy_cur_buf.clear();
  for (std::size_t k = 0; k < keep.size(); ++k) {
    const auto src = static_cast<std::size_t>(keep[k]);
    const cv::Point2f d = fb_back[k] - pts[src];
    if (!status_back[k] || !(d.x * d.x + d.y * d.y <= max_fb2)) {
      ++res->rejected_fb;
      continue;
    }
    Track& t = tracks[src];
    t.reanchor = p.refine_to_reference;
    if (t.slot >= 0) {
      cv::Point2f c = fb_cur[k];
      Eigen::Matrix2f A = predicted_warp[src] * t.A;
      const detail::AlignResult ar =
          detail::alignToReference(image, pool[static_cast<std::size_t>(t.slot)], ao, &c, &A);
      const cv::Point2f moved = c - fb_cur[k];
      if (ar.converged && ar.ncc >= p.min_refine_ncc &&
          moved.x * moved.x + moved.y * moved.y <= max_shift2 && inside(c)) {
        fb_cur[k] = c;
        t.A = A;
        // Keep the reference while the patch is still much like it.
        t.reanchor = (A - Eigen::Matrix2f::Identity()).cwiseAbs().maxCoeff() >
                     static_cast<float>(p.max_reference_deformation);
        ++res->refined;
      }
    }
    Vec2 x_cur;
    if (!undistort(fb_cur[k], &x_cur)) {
      ++res->lost_klt;
      continue;
    }
    survivors.push_back(static_cast<int>(k));
    xy_prev_buf.push_back(xy[src]);
    xy_cur_buf.push_back(x_cur);
  }

  // Epipolar outliers.
  RansacOptions ro;
  ro.threshold = p.ransac_threshold_px / camera->focalLength();
  ro.confidence = p.ransac_confidence;
  ro.max_iterations = p.ransac_max_iterations;
  ro.seed = p.ransac_seed + 0x9E3779B97F4A7C15ull * frames;
  RansacResult rr;
  if (R_prev_cur) {
    rr = ransacKnownRotation(xy_prev_buf, xy_cur_buf, *R_prev_cur, ro, &inlier_mask);
    if (rr.estimated && static_cast<double>(rr.inliers) <
                            kRotationDoubtRatio * static_cast<double>(survivors.size())) {
      std::vector<std::uint8_t> mask_e;
      const RansacResult re = ransacEssential(xy_prev_buf, xy_cur_buf, ro, &mask_e);
      if (re.estimated && re.inliers > rr.inliers) {
        rr = re;
        inlier_mask.swap(mask_e);
      }
    }
  } else {
    rr = ransacEssential(xy_prev_buf, xy_cur_buf, ro, &inlier_mask);
  }

  // Move the survivors' new positions into place, then compact.
  keep_flag.assign(n, 0);
  for (std::size_t s = 0; s < survivors.size(); ++s) {
    if (!inlier_mask[s]) {
      ++res->rejected_ransac;
      continue;
    }
    const auto k = static_cast<std::size_t>(survivors[s]);
    const auto src = static_cast<std::size_t>(keep[k]);
    keep_flag[src] = 1;
    ++tracks[src].age;
    pts[src] = fb_cur[k];
    xy[src] = xy_cur_buf[s];
  }
  compact(keep_flag);
}

void FeatureTracker::Impl::mergeCloseTracks(FrameResult* res) {
  if (p.merge_distance_px <= 0.0 || pts.size() < 2) return;
  // Older tracks win; among equals the older id.
  order.resize(pts.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    const Track& ta = tracks[static_cast<std::size_t>(a)];
    const Track& tb = tracks[static_cast<std::size_t>(b)];
    if (ta.age != tb.age) return ta.age > tb.age;
    return ta.id < tb.id;
  });
  merging.clear();
  keep_flag.assign(pts.size(), 1);
  for (const int i : order) {
    const cv::Point2f& q = pts[static_cast<std::size_t>(i)];
    if (merging.isFree(q.x, q.y)) {
      merging.insert(q.x, q.y);
    } else {
      keep_flag[static_cast<std::size_t>(i)] = 0;
      ++res->merged;
    }
  }
  if (res->merged > 0) compact(keep_flag);
}

void FeatureTracker::Impl::detect(FrameResult* res) {
  const int cells = p.grid_cols * p.grid_rows;
  std::fill(cell_count.begin(), cell_count.end(), 0);
  for (const cv::Point2f& q : pts) ++cell_count[static_cast<std::size_t>(cellOf(q.x, q.y))];
  const auto max_features = static_cast<std::size_t>(p.max_features);
  // A cell searched in vain is left alone for a few frames unless it loses features or its
  // gradient activity grows (dark, uniform or blocked cells would otherwise be searched
  // every frame).
  bool empty_cell = false;
  for (int cell = 0; cell < cells; ++cell) {
    const auto i = static_cast<std::size_t>(cell);
    cell_resting[i] = frames < cell_rest_until[i] && cell_count[i] >= cell_count_searched[i] &&
                      cellActivity(cell) <= kCellActivityGrowth * cell_activity_searched[i];
    empty_cell = empty_cell || (cell_count[i] == 0 && !cell_resting[i]);
  }
  if (!empty_cell && static_cast<double>(pts.size()) >= p.detect_below * p.max_features) return;

  spacing.clear();
  for (const cv::Point2f& q : pts) spacing.insert(q.x, q.y);
  const std::size_t first_new = pts.size();
  auto accept = [&](const detail::Corner& c) {
    const cv::Point2f q(static_cast<float>(c.x), static_cast<float>(c.y));
    if (!spacing.isFree(q.x, q.y)) return false;
    Vec2 x;
    if (!undistort(q, &x)) return false;
    Track t;
    t.id = next_id++;
    t.reanchor = p.refine_to_reference;
    tracks.push_back(t);
    pts.push_back(q);
    xy.push_back(x);
    spacing.insert(q.x, q.y);
    ++cell_count[static_cast<std::size_t>(c.cell)];
    ++res->detected;
    return true;
  };

  // Pass 1: every cell below its quota gets up to the quota, whatever the total (spread
  // first); pass 2 below brings the total back to max_features.
  leftovers.clear();
  const std::size_t keep_per_cell = static_cast<std::size_t>(4 * quota + 8);
  for (int cell = 0; cell < cells; ++cell) {
    const auto ci = static_cast<std::size_t>(cell);
    if (cell_count[ci] >= quota || cell_resting[ci]) continue;
    const int before = cell_count[ci];
    const auto leftovers_before = leftovers.size();
    searchCell(cell, keep_per_cell, accept);
    if (cell_count[ci] == before && leftovers.size() == leftovers_before) {
      cell_rest_until[ci] = frames + kCellRestFrames;
      cell_count_searched[ci] = before;
      cell_activity_searched[ci] = cellActivity(cell);
    }
  }
  // Over budget: the youngest features of the cells above their quota make room (a
  // feature detected in this frame carries no information yet, one tracked a few frames
  // little). Cells at or below their quota keep theirs, so the spread survives.
  if (tracks.size() > max_features) {
    order.clear();
    for (std::size_t i = 0; i < first_new; ++i) order.push_back(static_cast<int>(i));
    std::sort(order.begin(), order.end(), [&](int a, int b) {
      const Track& ta = tracks[static_cast<std::size_t>(a)];
      const Track& tb = tracks[static_cast<std::size_t>(b)];
      if (ta.age != tb.age) return ta.age < tb.age;
      return ta.id > tb.id;
    });
    keep_flag.assign(tracks.size(), 1);
    std::size_t total = tracks.size();
    for (const int i : order) {
      if (total <= max_features) break;
      const auto ui = static_cast<std::size_t>(i);
      const auto cell = static_cast<std::size_t>(cellOf(pts[ui].x, pts[ui].y));
      if (cell_count[cell] <= quota) continue;
      keep_flag[ui] = 0;
      --cell_count[cell];
      --total;
      ++res->evicted;
    }
    if (res->evicted > 0) compact(keep_flag);
  }
  // Pass 2: the strongest remaining corners, at most twice the quota per cell.
  if (pts.size() < max_features && !leftovers.empty()) {
    std::sort(leftovers.begin(), leftovers.end(), detail::strongerFirst);
    for (const detail::Corner& c : leftovers) {
      if (pts.size() >= max_features) break;
      if (cell_count[static_cast<std::size_t>(c.cell)] >= 2 * quota) continue;
      accept(c);
    }
  }
}

void FeatureTracker::Impl::refineNew(std::size_t first_new, const cv::Mat& image) {
  if (p.subpixel_window <= 0 || first_new >= pts.size()) return;
  refined.assign(pts.begin() + static_cast<std::ptrdiff_t>(first_new), pts.end());
  cv::cornerSubPix(image, refined, cv::Size(p.subpixel_window, p.subpixel_window), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.01));
  const float max_shift2 = 0.5f * static_cast<float>(p.subpixel_window * p.subpixel_window);
  for (std::size_t i = 0; i < refined.size(); ++i) {
    const cv::Point2f d = refined[i] - pts[first_new + i];
    Vec2 x;
    if (d.x * d.x + d.y * d.y <= max_shift2 && inside(refined[i]) && undistort(refined[i], &x)) {
      pts[first_new + i] = refined[i];
      xy[first_new + i] = x;
    }
  }
}

void FeatureTracker::Impl::updateReferences(const cv::Mat& image) {
  if (!p.refine_to_reference) return;
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    Track& t = tracks[i];
    if (!t.reanchor && t.slot >= 0) continue;
    t.reanchor = false;
    if (t.slot < 0) {
      MVIO_ASSERT(!free_slots.empty(), "reference pool exhausted with {} tracks", tracks.size());
      t.slot = free_slots.back();
      free_slots.pop_back();
    }
    t.A = Eigen::Matrix2f::Identity();
    if (!detail::makeReference(image, pts[i], p.reference_affine_step,
                               &pool[static_cast<std::size_t>(t.slot)])) {
      releaseSlot(t);  // too little texture for a reference: KLT alone
    }
  }
}

FeatureTracker::FeatureTracker(const FrontendParams& params,
                               std::shared_ptr<const CameraModel> camera)
    : impl_(std::make_unique<Impl>(params, std::move(camera))) {}
FeatureTracker::~FeatureTracker() = default;
FeatureTracker::FeatureTracker(FeatureTracker&&) noexcept = default;
FeatureTracker& FeatureTracker::operator=(FeatureTracker&&) noexcept = default;

const FrontendParams& FeatureTracker::params() const { return impl_->p; }
const CameraModel& FeatureTracker::camera() const { return *impl_->camera; }

void FeatureTracker::reset() {
  impl_->clearTracks();
  impl_->has_prev = false;
  std::fill(impl_->cell_rest_until.begin(), impl_->cell_rest_until.end(), 0);
}

FrameResult FeatureTracker::track(Timestamp t_ns, const GrayImage& image,
                                  const std::optional<SO3>& R_prev_cur) {
  const auto start = std::chrono::steady_clock::now();
  Impl& m = *impl_;
  m.validateInput(t_ns, image);
  FrameResult res;
  res.t_ns = t_ns;

  // The pyramid (with Scharr derivatives) is built once per frame: the current frame in
  // the forward pass, the "previous" one in the backward pass and in the next frame, and the
  // derivatives score the corners.
  const cv::Mat input(image.height, image.width, CV_8UC1,
                      const_cast<std::uint8_t*>(image.pixels.data()));
  cv::Mat img = input;
  if (m.p.prefilter_sigma_px > 0.0) {
    const int k = 2 * static_cast<int>(std::ceil(2.0 * m.p.prefilter_sigma_px)) + 1;
    cv::GaussianBlur(input, m.filtered, cv::Size(k, k), m.p.prefilter_sigma_px, 0.0,
                     cv::BORDER_REFLECT_101);
    img = m.filtered;
  }
  cv::buildOpticalFlowPyramid(img, m.cur_pyr, m.window(), m.p.pyramid_levels, true,
                              cv::BORDER_REFLECT_101, cv::BORDER_CONSTANT, false);

  const bool had_tracks = m.has_prev && !m.pts.empty();
  if (had_tracks) {
    m.trackExisting(img, R_prev_cur, &res);
    m.mergeCloseTracks(&res);
  } else {
    m.clearTracks();
  }
  const std::size_t continued = m.pts.size();
  m.detect(&res);
  // The eviction may have dropped tracked features: count them again.
  res.tracked = static_cast<int>(std::count_if(m.tracks.begin(), m.tracks.end(),
                                               [](const Impl::Track& t) { return t.age > 0; }));
  m.refineNew(continued - static_cast<std::size_t>(res.evicted), img);
  m.updateReferences(img);

  res.features.resize(m.pts.size());
  for (std::size_t i = 0; i < m.pts.size(); ++i) {
    Feature& f = res.features[i];
    f.track = m.tracks[i].id;
    f.uv = Vec2(m.pts[i].x, m.pts[i].y);
    f.xy = m.xy[i];
    f.age = m.tracks[i].age;
  }
  const auto min_ok = static_cast<std::size_t>(m.p.min_features_ok);
  if (res.features.size() < min_ok || (had_tracks && res.tracked < m.p.min_features_ok)) {
    res.state = TrackingState::kLost;
  } else {
    res.state = had_tracks ? TrackingState::kTracking : TrackingState::kInitializing;
  }

  std::swap(m.prev_pyr, m.cur_pyr);
  m.has_prev = true;
  m.last_t = t_ns;
  ++m.frames;
  res.ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return res;
}

}  // namespace mvio::frontend
