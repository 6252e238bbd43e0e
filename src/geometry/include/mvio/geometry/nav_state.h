#pragma once
/// Navigation state (R_w_b, p_w_b, v_w) of the body (IMU) frame in the world frame.
/// Tangent order [dphi, dp, dv] (9) with the retraction of Knowl 5:
/// R <- R Exp(dphi), p <- p + R dp, v <- v + dv (velocity perturbed in the world frame).
#include <mvio/geometry/pose3.h>

namespace mvio {

class NavState {
 public:
  static constexpr int kDim = 9;
  using Tangent = Vec9;

  NavState() : p_(Vec3::Zero()), v_(Vec3::Zero()) {}
  NavState(const SO3& R, const Vec3& p, const Vec3& v) : R_(R), p_(p), v_(v) {}
  NavState(const Pose3& T, const Vec3& v) : R_(T.rotation()), p_(T.translation()), v_(v) {}

  const SO3& rotation() const { return R_; }
  const Vec3& position() const { return p_; }
  const Vec3& velocity() const { return v_; }
  Pose3 pose() const { return Pose3(R_, p_); }

  NavState retract(const Vec9& d) const {
    return NavState(R_.retract(d.head<3>()), p_ + R_ * d.segment<3>(3), v_ + d.tail<3>());
  }
  /// The inverse of retract. J_o (if non-null): Jacobian with respect to the retraction of
  /// `o`, block diagonal [Jr^-1(d_phi), R^T R_o, I].
  Vec9 local(const NavState& o, Mat9* J_o = nullptr) const {
    Vec9 d;
    Mat3 J_phi;
    d.head<3>() = R_.local(o.R_, J_o ? &J_phi : nullptr);
    d.segment<3>(3) = R_.matrix().transpose() * (o.p_ - p_);
    d.tail<3>() = o.v_ - v_;
    if (J_o) {
      J_o->setZero();
      J_o->block<3, 3>(0, 0) = J_phi;
      J_o->block<3, 3>(3, 3) = R_.matrix().transpose() * o.R_.matrix();
      J_o->block<3, 3>(6, 6).setIdentity();
    }
    return d;
  }

 private:
  SO3 R_;
  Vec3 p_;
  Vec3 v_;
};

}  // namespace mvio
