#include "patch_aligner.h"

#include <cmath>
#include <cstdint>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <Eigen/SVD>

namespace mvio::frontend::detail {
namespace {

constexpr double kNoiseGrey = 2.0;
constexpr double kMaxCentreSigmaPx = 0.05;

// The prior weight on the affine entries, against the photometric residual of kNoiseGrey.
double affinePrior(double step_sigma) {
  return (kNoiseGrey / step_sigma) * (kNoiseGrey / step_sigma);
}

// Bilinear interpolation; (x, y) must lie in [0, cols - 1) x [0, rows - 1).
inline float bilinear(const cv::Mat& img, float x, float y) {
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = x - static_cast<float>(x0), fy = y - static_cast<float>(y0);
  const std::uint8_t* r0 = img.ptr<std::uint8_t>(y0) + x0;
  const std::uint8_t* r1 = r0 + img.step[0];
  const float top = static_cast<float>(r0[0]) + fx * static_cast<float>(r0[1] - r0[0]);
  const float bottom = static_cast<float>(r1[0]) + fx * static_cast<float>(r1[1] - r1[0]);
  return top + fy * (bottom - top);
}

// Whether every sample of a patch of half side `half` warped by (c, A) can be interpolated.
bool canSample(const cv::Mat& img, const cv::Point2f& c, const Eigen::Matrix2f& A, int half) {
  const float h = static_cast<float>(half);
  const float max_x = static_cast<float>(img.cols - 1), max_y = static_cast<float>(img.rows - 1);
  for (const float sx : {-h, h}) {
    for (const float sy : {-h, h}) {
      const float x = c.x + A(0, 0) * sx + A(0, 1) * sy;
      const float y = c.y + A(1, 0) * sx + A(1, 1) * sy;
      if (!(x >= 0.0f && y >= 0.0f && x < max_x && y < max_y)) return false;
    }
  }
  return true;
}

}  // namespace

bool makeReference(const cv::Mat& image, const cv::Point2f& centre, double affine_step_sigma,
                   PatchReference* ref) {
  constexpr int kBig = kPatchSide + 2;
  const Eigen::Matrix2f I = Eigen::Matrix2f::Identity();
  if (!canSample(image, centre, I, kPatchHalf + 1)) return false;
  std::array<float, kBig * kBig> big;
  for (int r = 0; r < kBig; ++r) {
    for (int c = 0; c < kBig; ++c) {
      big[static_cast<std::size_t>(r * kBig + c)] =
          bilinear(image, centre.x + static_cast<float>(c - kPatchHalf - 1),
                   centre.y + static_cast<float>(r - kPatchHalf - 1));
    }
  }
  auto at = [&](int r, int c) { return big[static_cast<std::size_t>((r + 1) * kBig + c + 1)]; };
  float mean = 0.0f;
  for (int r = 0; r < kPatchSide; ++r) {
    for (int c = 0; c < kPatchSide; ++c) mean += at(r, c);
  }
  mean /= static_cast<float>(kPatchPixels);
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  double norm2 = 0.0;
  for (int r = 0; r < kPatchSide; ++r) {
    for (int c = 0; c < kPatchSide; ++c) {
      const auto i = static_cast<std::size_t>(r * kPatchSide + c);
      ref->t[i] = at(r, c) - mean;
      norm2 += static_cast<double>(ref->t[i]) * ref->t[i];
      const float gx = 0.5f * (at(r, c + 1) - at(r, c - 1));
      const float gy = 0.5f * (at(r + 1, c) - at(r - 1, c));
      const float dx = static_cast<float>(c - kPatchHalf), dy = static_cast<float>(r - kPatchHalf);
      float* sd = ref->sd.data() + 6 * i;
      sd[0] = gx;
      sd[1] = gy;
      sd[2] = gx * dx;
      sd[3] = gx * dy;
      sd[4] = gy * dx;
      sd[5] = gy * dy;
      const Eigen::Map<const Eigen::Matrix<float, 6, 1>> s(sd);
      H += (s * s.transpose()).cast<double>();
    }
  }
  ref->t_norm = static_cast<float>(std::sqrt(norm2));
  if (!(ref->t_norm > 1.0f)) return false;
  // Enough texture to fix the centre: with image noise of kNoiseGrey grey levels, its
  // standard deviation from the translation block alone must stay below kMaxCentreSigmaPx
  // in every direction. An edge without a corner in the patch fails here.
  const double a = H(0, 0), b = H(0, 1), c = H(1, 1);
  const double min_eig = 0.5 * (a + c) - std::sqrt(0.25 * (a - c) * (a - c) + b * b);
  if (!(kNoiseGrey * kNoiseGrey / std::max(min_eig, 1e-12) <=
        kMaxCentreSigmaPx * kMaxCentreSigmaPx)) {
    return false;
  }
  // The prior on the affine part (see alignToReference) makes the poorly fixed directions
  // well posed: an L-corner says nothing about a stretch along its edges.
  ref->affine_prior = static_cast<float>(affinePrior(affine_step_sigma));
  for (int k = 2; k < 6; ++k) H(k, k) += ref->affine_prior;
  const Eigen::LDLT<Eigen::Matrix<double, 6, 6>> ldlt(H);
  if (ldlt.info() != Eigen::Success || !ldlt.isPositive()) return false;
  const Eigen::Matrix<double, 6, 6> H_inv = ldlt.solve(Eigen::Matrix<double, 6, 6>::Identity());
  if (!H_inv.allFinite()) return false;
  ref->H_inv = H_inv.cast<float>();
  return true;
}

AlignResult alignToReference(const cv::Mat& image, const PatchReference& ref,
                             const AlignOptions& options, cv::Point2f* centre, Eigen::Matrix2f* A) {
  AlignResult res;
  std::array<float, kPatchPixels> sample;
  cv::Point2f c = *centre;
  Eigen::Matrix2f M = *A;
  const Eigen::Matrix2f M_prior = *A;
  float last_step = 1e9f;
  for (int it = 0; it < options.max_iterations; ++it) {
    if (!canSample(image, c, M, kPatchHalf)) return res;
    // Sample the image on the warped grid, row by row.
    float mean = 0.0f;
    for (int r = 0; r < kPatchSide; ++r) {
      const float dy = static_cast<float>(r - kPatchHalf);
      float x = c.x + M(0, 0) * static_cast<float>(-kPatchHalf) + M(0, 1) * dy;
      float y = c.y + M(1, 0) * static_cast<float>(-kPatchHalf) + M(1, 1) * dy;
      for (int col = 0; col < kPatchSide; ++col) {
        const float v = bilinear(image, x, y);
        sample[static_cast<std::size_t>(r * kPatchSide + col)] = v;
        mean += v;
        x += M(0, 0);
        y += M(1, 0);
      }
    }
    mean /= static_cast<float>(kPatchPixels);
    float norm2 = 0.0f, cross = 0.0f;
    for (std::size_t i = 0; i < sample.size(); ++i) {
      sample[i] -= mean;
      norm2 += sample[i] * sample[i];
      cross += sample[i] * ref.t[i];
    }
    if (!(norm2 > 1.0f)) return res;
    const float norm = std::sqrt(norm2);
    res.ncc = cross / (norm * ref.t_norm);
    const float gain = ref.t_norm / norm;  // brings the sample to the template's contrast
    Eigen::Matrix<float, 6, 1> b = Eigen::Matrix<float, 6, 1>::Zero();
    for (std::size_t i = 0; i < sample.size(); ++i) {
      const float e = gain * sample[i] - ref.t[i];
      const Eigen::Map<const Eigen::Matrix<float, 6, 1>> s(ref.sd.data() + 6 * i);
      b += s * e;
    }
    // The prior pulls the composed warp M (I + d_A)^-1 ~ M - d_A towards M_prior.
    const Eigen::Matrix2f r = M - M_prior;
    const float w = ref.affine_prior;
    b(2) += w * r(0, 0);
    b(3) += w * r(0, 1);
    b(4) += w * r(1, 0);
    b(5) += w * r(1, 1);
    const Eigen::Matrix<float, 6, 1> d = ref.H_inv * b;
    // Inverse composition: W <- W o W(d)^-1, W(d)(w) = d_c + (I + d_A) w.
    Eigen::Matrix2f inc;
    inc << 1.0f + d(2), d(3), d(4), 1.0f + d(5);
    const float det = inc.determinant();
    if (!(det > 0.5f && det < 2.0f)) return res;
    M = M * inc.inverse();
    const Eigen::Vector2f shift = M * Eigen::Vector2f(d(0), d(1));
    c.x -= shift.x();
    c.y -= shift.y();
    res.iterations = it + 1;
    last_step = shift.norm();
    if (!std::isfinite(last_step)) return res;
    if (last_step < options.epsilon_px) break;
  }
  if (!(last_step < 5.0f * options.epsilon_px)) return res;
  // A warp far from a similarity of moderate scale is not a patch seen again.
  const Eigen::JacobiSVD<Eigen::Matrix2f> svd(M);
  const Eigen::Vector2f sv = svd.singularValues();
  if (!(sv(1) > 0.5f && sv(0) < 2.0f)) return res;
  res.converged = true;
  *centre = c;
  *A = M;
  return res;
}

}  // namespace mvio::frontend::detail
