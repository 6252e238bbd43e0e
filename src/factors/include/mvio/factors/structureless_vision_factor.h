#pragma once
/// The structureless vision factor of Knowl 6 (paper Section VII, appendix D): a landmark
/// seen from n keyframes, eliminated analytically so the factor involves the poses only.
///
/// At each linearisation the landmark is triangulated from the current poses (camera poses
/// T_w_c = T_w_b T_b_c); the whitened reprojection errors e (2n), their pose Jacobians F
/// (2n x 6n, through the extrinsic chain) and landmark Jacobian E (2n x 3) are stacked, and
/// both are projected onto the left null space of E: with E = Q [R; 0], E_perp = the last
/// 2n - 3 columns of Q (E_perp^T E_perp = I, E_perp^T E = 0). The factor's residual is
/// E_perp^T e and its Jacobian E_perp^T F: 2n - 3 rows, whose normal equations are the Schur
/// complement of the landmark, and whose cost equals the reprojection cost minimised over
/// the landmark.
///
/// A landmark that does not triangulate (too few views, little parallax, behind a camera,
/// too far, an outlier) contributes nothing: zero residual and zero Jacobians, and status()
/// says why. Never a NaN.
#include <vector>

#include <mvio/graph/factor.h>
#include <mvio/vision/triangulation.h>

namespace mvio {

class StructurelessVisionFactor : public Factor {
 public:
  /// `pose_keys[i]`: the body pose T_w_b of keyframe i; `xy[i]`: the observation in
  /// normalised (undistorted) image coordinates; `sigma`: the observation noise in the same
  /// units (pixel sigma / focal length). At least 2 observations.
  StructurelessVisionFactor(std::vector<Key> pose_keys, std::vector<Vec2> xy, double sigma,
                            const Pose3& T_b_c, const TriangulationOptions& options = {});

  /// Residual E_perp^T e (already whitened: the noise model is the identity) and the
  /// Jacobian blocks E_perp^T F_i, 2n-3 x 6 for each pose.
  VecX unwhitenedError(const Values& x, std::vector<MatX>* J = nullptr) const override;

  /// The Schur complement of the landmark directly, from the block structure of F (each
  /// observation touches one pose): H_ij = [i = j] F_i^T F_i - F_i^T E_i M E_j^T F_j,
  /// g_i = -(F_i^T e_i - F_i^T E_i M E^T e), M = (E^T E)^-1. Equal to the default A^T A of
  /// the null-space form, at O(n^2) instead of O(n^3) cost.
  bool linearizeHessian(const Values& x, MatX* H, VecX* g) const override;

  /// The outcome of the last triangulation (at the last evaluation).
  TriangulationStatus status() const { return last_.status; }
  const TriangulationResult& lastTriangulation() const { return last_; }
  std::size_t numObservations() const { return xy_.size(); }

  /// The stacked whitened system at the last evaluation point, for tests and diagnostics.
  struct Linearization {
    TriangulationResult landmark;
    VecX e;  ///< 2n whitened reprojection errors
    MatX F;  ///< 2n x 6n
    MatX E;  ///< 2n x 3
  };
  Linearization linearizeFull(const Values& x) const;

 private:
  /// The same per observation: F_i (2x6), E_i (2x3) and e_i, without the dense 2n x 6n F
  /// (mostly zeros) that linearizeHessian does not need.
  struct Blocks {
    TriangulationResult landmark;
    std::vector<MatRC<2, 6>> F;
    std::vector<MatRC<2, 3>> E;
    std::vector<Vec2> e;
  };
  Blocks linearizeBlocks(const Values& x) const;

  std::vector<Vec2> xy_;
  double sigma_;
  Pose3 T_b_c_;
  TriangulationOptions options_;
  mutable TriangulationResult last_;
};

}  // namespace mvio
