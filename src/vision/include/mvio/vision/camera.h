#pragma once
/// Camera models: pinhole with radial-tangential distortion (EuRoC) and equidistant
/// (Kannala-Brandt) fisheye (TUM-VI). A point p_c in the camera frame (z forward) projects
/// to pixel (u, v); unproject inverts the distortion to a unit bearing.
#include <memory>
#include <string>

#include <mvio/core/types.h>

namespace mvio {

enum class ProjectionStatus { kOk, kBehindCamera, kOutsideImage, kNoConvergence };
const char* toString(ProjectionStatus s);

class CameraModel {
 public:
  virtual ~CameraModel() = default;
  /// Projects p_c; J (if non-null) = d(u, v) / d p_c. kBehindCamera if z <= 1e-6 (then
  /// uv and J are left unset); kOutsideImage if the pixel falls outside [0, w) x [0, h)
  /// (uv and J are still set).
  virtual ProjectionStatus project(const Vec3& p_c, Vec2* uv, MatRC<2, 3>* J = nullptr) const = 0;
  /// The unit bearing (z > 0) whose projection is uv; kNoConvergence if the distortion
  /// could not be inverted there.
  virtual ProjectionStatus unproject(const Vec2& uv, Vec3* bearing) const = 0;
  /// Pixels per unit of normalised image coordinates (for converting pixel noise).
  virtual double focalLength() const = 0;
  virtual std::string name() const = 0;

  int width() const { return width_; }
  int height() const { return height_; }
  bool inImage(const Vec2& uv) const {
    return uv.x() >= 0.0 && uv.y() >= 0.0 && uv.x() < width_ && uv.y() < height_;
  }

 protected:
  CameraModel(int width, int height) : width_(width), height_(height) {}

 private:
  int width_;
  int height_;
};

/// u = fx xd + cx, v = fy yd + cy with (x, y) = (X/Z, Y/Z), r^2 = x^2 + y^2 and
/// xd = x (1 + k1 r^2 + k2 r^4) + 2 p1 x y + p2 (r^2 + 2 x^2),
/// yd = y (1 + k1 r^2 + k2 r^4) + p1 (r^2 + 2 y^2) + 2 p2 x y   (OpenCV / Kalibr radtan).
class PinholeRadtan final : public CameraModel {
 public:
  struct Intrinsics {
    double fx, fy, cx, cy;
    double k1 = 0, k2 = 0, p1 = 0, p2 = 0;
  };
  PinholeRadtan(int width, int height, const Intrinsics& k);
  ProjectionStatus project(const Vec3& p_c, Vec2* uv, MatRC<2, 3>* J = nullptr) const override;
  ProjectionStatus unproject(const Vec2& uv, Vec3* bearing) const override;
  double focalLength() const override { return 0.5 * (k_.fx + k_.fy); }
  std::string name() const override { return "pinhole-radtan"; }
  const Intrinsics& intrinsics() const { return k_; }

  /// Distortion of normalised coordinates and its 2x2 Jacobian.
  Vec2 distort(const Vec2& x, Eigen::Matrix2d* J = nullptr) const;

 private:
  Intrinsics k_;
};

/// Kannala-Brandt equidistant model (Kalibr "equidistant", TUM-VI): with r = |(X, Y)|,
/// theta = atan2(r, Z), theta_d = theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 +
/// k4 theta^8), (u, v) = (fx, fy) * theta_d / r * (X, Y) + (cx, cy). Valid for points in
/// front of the camera (z > 0) here.
class Equidistant final : public CameraModel {
 public:
  struct Intrinsics {
    double fx, fy, cx, cy;
    double k1 = 0, k2 = 0, k3 = 0, k4 = 0;
  };
  Equidistant(int width, int height, const Intrinsics& k);
  ProjectionStatus project(const Vec3& p_c, Vec2* uv, MatRC<2, 3>* J = nullptr) const override;
  ProjectionStatus unproject(const Vec2& uv, Vec3* bearing) const override;
  double focalLength() const override { return 0.5 * (k_.fx + k_.fy); }
  std::string name() const override { return "equidistant"; }
  const Intrinsics& intrinsics() const { return k_; }

 private:
  Intrinsics k_;
};

}  // namespace mvio
