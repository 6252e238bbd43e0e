#pragma once
/// Private to the front-end: Shi-Tomasi scores from the Scharr derivatives that the KLT
/// pyramid already holds, local maxima, and a bucket grid for the minimum distance.
#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace mvio::frontend::detail {

struct Corner {
  float score = 0.0f;
  int x = 0, y = 0;
  int cell = 0;
};

/// Orders corners by decreasing score, then by position (a total order: deterministic).
inline bool strongerFirst(const Corner& a, const Corner& b) {
  if (a.score != b.score) return a.score > b.score;
  if (a.y != b.y) return a.y < b.y;
  return a.x < b.x;
}

/// The smaller eigenvalue of the mean of g g^T over block x block pixels, g the gradient in
/// grey levels per pixel, at every pixel of `rect`, from `deriv` (CV_16SC2, OpenCV's Scharr
/// derivatives as buildOpticalFlowPyramid stores them: 32 times the gradient). `rect`
/// grown by block / 2 must lie inside `deriv`. `scores` gets rect.area() values, row-major.
void shiTomasiScores(const cv::Mat& deriv, const cv::Rect& rect, int block,
                     std::vector<float>* scores, std::vector<std::int32_t>* scratch);

/// Strict 3x3 local maxima of `scores` (laid out over `rect`) at least `threshold`, in the
/// interior of `rect` (its outer frame of one pixel has no full neighbourhood). Appended to
/// `out` in image coordinates with the given cell index.
void localMaxima(const std::vector<float>& scores, const cv::Rect& rect, float threshold, int cell,
                 std::vector<Corner>* out);

/// Points in buckets of side `radius`: isFree(x, y) says whether no point lies within
/// `radius`. clear() keeps the memory.
class DistanceGrid {
 public:
  void reset(int width, int height, double radius);
  void clear();
  void insert(float x, float y);
  bool isFree(float x, float y) const;

 private:
  int bucket(float x, float y, int* bx, int* by) const;
  double inv_ = 1.0;
  float r2_ = 1.0f;
  int cols_ = 1, rows_ = 1;
  std::vector<int> head_;  // first point of each bucket, -1 if none
  std::vector<int> next_;  // next point in the same bucket
  std::vector<cv::Point2f> points_;
};

}  // namespace mvio::frontend::detail
