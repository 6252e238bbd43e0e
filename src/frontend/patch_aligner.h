#pragma once
/// Private to the front-end: sub-pixel refinement of a track against its reference patch
/// (the patch around the point in the frame where its reference was taken), with an affine
/// warp and gain/offset normalisation, by inverse-compositional Gauss-Newton.
///
/// Frame-to-frame translational KLT is biased when the patch deforms (a rotation about the
/// optical axis, a scale change when moving towards a surface): each step is off by a few
/// hundredths of a pixel in a direction fixed by the texture, so the error grows linearly
/// with the track's age. Aligning to a fixed reference with an affine warp removes that bias
/// to first order and the error no longer accumulates.
#include <array>

#include <Eigen/Core>
#include <opencv2/core.hpp>

namespace mvio::frontend::detail {

constexpr int kPatchHalf = 4;  ///< the patch is (2 * kPatchHalf + 1)^2 pixels
constexpr int kPatchSide = 2 * kPatchHalf + 1;
constexpr int kPatchPixels = kPatchSide * kPatchSide;

struct PatchReference {
  std::array<float, kPatchPixels> t;       ///< template, zero mean
  std::array<float, 6 * kPatchPixels> sd;  ///< steepest-descent images, 6 per pixel
  Eigen::Matrix<float, 6, 6> H_inv;        ///< inverse Gauss-Newton Hessian
  float t_norm = 0.0f;                     ///< |t|
  float affine_prior = 0.0f;               ///< weight of the prior on the affine entries
};

/// Takes the reference at sub-pixel `centre` of `image` (CV_8UC1). false when the patch (with
/// one more pixel around) leaves the image or has too little texture to fix its centre
/// (standard deviation above 0.05 px for an image noise of 2 grey levels).
/// affine_step_sigma: the prior on the affine part of the warp, which changes little from one
/// frame to the next: a Gaussian centred on the previous frame's warp with this standard
/// deviation per entry. It makes the directions that the texture does not fix well posed
/// (an L-corner says nothing about a stretch along its edges).
bool makeReference(const cv::Mat& image, const cv::Point2f& centre, double affine_step_sigma,
                   PatchReference* ref);

struct AlignOptions {
  int max_iterations = 10;
  float epsilon_px = 0.01f;  ///< stop when the centre moves less than this
};

struct AlignResult {
  bool converged = false;
  float ncc = 0.0f;  ///< zero-mean normalised cross-correlation after alignment
  int iterations = 0;
};

/// Aligns `ref` in `image`: on entry *centre and *A are the initial warp (pixel of the
/// template's centre and its 2x2 affine: image offset = A * template offset), on exit the
/// result. Returns converged = false if the warp leaves the image or degenerates.
AlignResult alignToReference(const cv::Mat& image, const PatchReference& ref,
                             const AlignOptions& options, cv::Point2f* centre, Eigen::Matrix2f* A);

}  // namespace mvio::frontend::detail
