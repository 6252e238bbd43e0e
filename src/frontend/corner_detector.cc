#include "corner_detector.h"

#include <algorithm>
#include <cmath>

#include <mvio/core/assert.h>

namespace mvio::frontend::detail {

void shiTomasiScores(const cv::Mat& deriv, const cv::Rect& rect, int block,
                     std::vector<float>* scores, std::vector<std::int32_t>* scratch) {
  MVIO_ASSERT(deriv.type() == CV_16SC2, "derivatives must be CV_16SC2");
  MVIO_ASSERT(block >= 3 && block % 2 == 1 && block <= 9, "block {}", block);
  const int h = block / 2;
  MVIO_ASSERT(rect.x - h >= 0 && rect.y - h >= 0 && rect.x + rect.width + h <= deriv.cols &&
                  rect.y + rect.height + h <= deriv.rows && rect.width > 0 && rect.height > 0,
              "score rectangle out of the image");
  const int W = rect.width, H = rect.height, WW = W + 2 * h;
  scores->resize(static_cast<std::size_t>(W) * static_cast<std::size_t>(H));
  // Column sums of the three products over `block` rows. Products of Scharr derivatives
  // are below 4080^2; 81 of them fit in int32, so the running sums are exact.
  scratch->assign(static_cast<std::size_t>(3 * WW), 0);
  std::int32_t* sxx = scratch->data();
  std::int32_t* sxy = sxx + WW;
  std::int32_t* syy = sxy + WW;
  auto accumulate = [&](int row, int sign) {
    const cv::Vec2s* d = deriv.ptr<cv::Vec2s>(row) + (rect.x - h);
    for (int j = 0; j < WW; ++j) {
      const std::int32_t gx = d[j][0], gy = d[j][1];
      sxx[j] += sign * gx * gx;
      sxy[j] += sign * gx * gy;
      syy[j] += sign * gy * gy;
    }
  };
  for (int r = rect.y - h; r < rect.y + h; ++r) accumulate(r, 1);
  // Scharr is 32 times the gradient; the mean over block^2 pixels.
  const float scale = 1.0f / (1024.0f * static_cast<float>(block * block));
  for (int i = 0; i < H; ++i) {
    const int y = rect.y + i;
    accumulate(y + h, 1);
    float* out = scores->data() + static_cast<std::size_t>(i) * static_cast<std::size_t>(W);
    std::int32_t a = 0, b = 0, c = 0;
    for (int j = 0; j < 2 * h; ++j) {
      a += sxx[j];
      b += sxy[j];
      c += syy[j];
    }
    for (int x = 0; x < W; ++x) {
      a += sxx[x + 2 * h];
      b += sxy[x + 2 * h];
      c += syy[x + 2 * h];
      const float fa = static_cast<float>(a) * scale, fb = static_cast<float>(b) * scale,
                  fc = static_cast<float>(c) * scale;
      const float half_diff = 0.5f * (fa - fc);
      out[x] = 0.5f * (fa + fc) - std::sqrt(half_diff * half_diff + fb * fb);
      a -= sxx[x];
      b -= sxy[x];
      c -= syy[x];
    }
    accumulate(y - h, -1);
  }
}

void localMaxima(const std::vector<float>& scores, const cv::Rect& rect, float threshold, int cell,
                 std::vector<Corner>* out) {
  const int W = rect.width, H = rect.height;
  for (int i = 1; i + 1 < H; ++i) {
    const float* up = scores.data() + static_cast<std::size_t>(i - 1) * static_cast<std::size_t>(W);
    const float* mid = up + W;
    const float* down = mid + W;
    for (int x = 1; x + 1 < W; ++x) {
      const float s = mid[x];
      if (s < threshold) continue;
      // Strictly above the neighbours before it, at least those after it: one maximum on
      // a plateau.
      if (!(s > mid[x - 1] && s > up[x - 1] && s > up[x] && s > up[x + 1] && s >= mid[x + 1] &&
            s >= down[x - 1] && s >= down[x] && s >= down[x + 1])) {
        continue;
      }
      out->push_back(Corner{s, rect.x + x, rect.y + i, cell});
    }
  }
}

void DistanceGrid::reset(int width, int height, double radius) {
  MVIO_ASSERT(radius > 0.0 && width > 0 && height > 0, "grid {}x{} radius {}", width, height,
              radius);
  inv_ = 1.0 / radius;
  r2_ = static_cast<float>(radius * radius);
  cols_ = static_cast<int>(std::ceil(width * inv_)) + 1;
  rows_ = static_cast<int>(std::ceil(height * inv_)) + 1;
  head_.assign(static_cast<std::size_t>(cols_ * rows_), -1);
  next_.clear();
  points_.clear();
}

void DistanceGrid::clear() {
  std::fill(head_.begin(), head_.end(), -1);
  next_.clear();
  points_.clear();
}

int DistanceGrid::bucket(float x, float y, int* bx, int* by) const {
  *bx = std::clamp(static_cast<int>(std::floor(x * inv_)), 0, cols_ - 1);
  *by = std::clamp(static_cast<int>(std::floor(y * inv_)), 0, rows_ - 1);
  return *by * cols_ + *bx;
}

void DistanceGrid::insert(float x, float y) {
  int bx, by;
  const int b = bucket(x, y, &bx, &by);
  next_.push_back(head_[static_cast<std::size_t>(b)]);
  head_[static_cast<std::size_t>(b)] = static_cast<int>(points_.size());
  points_.emplace_back(x, y);
}

bool DistanceGrid::isFree(float x, float y) const {
  int bx, by;
  bucket(x, y, &bx, &by);
  for (int yy = std::max(0, by - 1); yy <= std::min(rows_ - 1, by + 1); ++yy) {
    for (int xx = std::max(0, bx - 1); xx <= std::min(cols_ - 1, bx + 1); ++xx) {
      for (int k = head_[static_cast<std::size_t>(yy * cols_ + xx)]; k >= 0;
           k = next_[static_cast<std::size_t>(k)]) {
        const float dx = points_[static_cast<std::size_t>(k)].x - x,
                    dy = points_[static_cast<std::size_t>(k)].y - y;
        if (dx * dx + dy * dy < r2_) return false;
      }
    }
  }
  return true;
}

}  // namespace mvio::frontend::detail
