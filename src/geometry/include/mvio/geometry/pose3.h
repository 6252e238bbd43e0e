#pragma once
/// A rigid-body pose T_a_b = (R_a_b, p_a_b), mapping b coordinates to a: x_a = R x_b + p.
/// Tangent order [dphi, dp] (6); the retraction is the paper's (Knowl 5), not the SE(3)
/// exponential: R <- R Exp(dphi), p <- p + R dp.
#include <mvio/geometry/so3.h>

namespace mvio {

class Pose3 {
 public:
  static constexpr int kDim = 6;
  using Tangent = Vec6;

  Pose3() : p_(Vec3::Zero()) {}
  Pose3(const SO3& R, const Vec3& p) : R_(R), p_(p) {}

  const SO3& rotation() const { return R_; }
  const Vec3& translation() const { return p_; }

  Pose3 inverse() const {
    const SO3 Rt = R_.inverse();
    return Pose3(Rt, -(Rt * p_));
  }
  Pose3 operator*(const Pose3& o) const { return Pose3(R_ * o.R_, p_ + R_ * o.p_); }
  Vec3 operator*(const Vec3& x) const { return R_ * x + p_; }

  Pose3 retract(const Vec6& d) const {
    return Pose3(R_.retract(d.head<3>()), p_ + R_ * d.tail<3>());
  }
  /// The inverse of retract: local(retract(d)) = d. J_o (if non-null) is the Jacobian with
  /// respect to the right perturbation of `o`: [Jr^-1(d_phi), 0; 0, R^T R_o].
  Vec6 local(const Pose3& o, Mat6* J_o = nullptr) const {
    Vec6 d;
    Mat3 J_phi;
    d.head<3>() = R_.local(o.R_, J_o ? &J_phi : nullptr);
    d.tail<3>() = R_.matrix().transpose() * (o.p_ - p_);
    if (J_o) {
      J_o->setZero();
      J_o->topLeftCorner<3, 3>() = J_phi;
      J_o->bottomRightCorner<3, 3>() = R_.matrix().transpose() * o.R_.matrix();
    }
    return d;
  }

 private:
  SO3 R_;
  Vec3 p_;
};

}  // namespace mvio
