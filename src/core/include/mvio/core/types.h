#pragma once
/// Fixed-size Eigen aliases used across mvio. See docs/conventions.md.
#include <Eigen/Core>

namespace mvio {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec6 = Eigen::Matrix<double, 6, 1>;
using Vec9 = Eigen::Matrix<double, 9, 1>;
using Vec15 = Eigen::Matrix<double, 15, 1>;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;
using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat9 = Eigen::Matrix<double, 9, 9>;
using Mat15 = Eigen::Matrix<double, 15, 15>;
using Mat93 = Eigen::Matrix<double, 9, 3>;
using Mat96 = Eigen::Matrix<double, 9, 6>;
using VecX = Eigen::VectorXd;
using MatX = Eigen::MatrixXd;

template <int N>
using VecN = Eigen::Matrix<double, N, 1>;
template <int R, int C>
using MatRC = Eigen::Matrix<double, R, C>;

}  // namespace mvio
