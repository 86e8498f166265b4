#include "teleaid/geometry/circle_projection.hpp"

#include <cmath>
#include <numbers>

#include <Eigen/LU>

namespace teleaid {

bool project_circle(const CameraModel& camera, const Transform& T_camera_target, const Eigen::Vector3d& centre_mm,
                    double radius_mm, ProjectedCircle& out) {
    Eigen::Matrix3d K;
    K << camera.fx, 0.0, camera.cx, 0.0, camera.fy, camera.cy, 0.0, 0.0, 1.0;
    // The plane z = 0 maps to the image by H = K [r1 r2 t]; the circle's conic C maps to H⁻ᵀ C H⁻¹.
    Eigen::Matrix3d H;
    H.col(0) = T_camera_target.linear().col(0);
    H.col(1) = T_camera_target.linear().col(1);
    H.col(2) = T_camera_target.translation();
    H = K * H;
    const double x = centre_mm.x(), y = centre_mm.y();
    Eigen::Matrix3d C;
    C << 1.0, 0.0, -x, 0.0, 1.0, -y, -x, -y, x * x + y * y - radius_mm * radius_mm;
    Eigen::Matrix3d H_inv;
    bool invertible = false;
    double det = 0.0;
    H.computeInverseAndDetWithCheck(H_inv, det, invertible);
    if (!invertible) return false;
    const Eigen::Matrix3d M = H_inv.transpose() * C * H_inv;
    const Eigen::Matrix2d A = M.topLeftCorner<2, 2>();
    const Eigen::Vector2d b = M.topRightCorner<2, 1>();
    const double det_A = A.determinant();
    if (!(det_A > 1e-300)) return false;  // not an ellipse
    const Eigen::Matrix2d A_inv = A.inverse();
    out.centre_ideal_px = -A_inv * b;
    const double k = b.dot(A_inv * b) - M(2, 2);
    out.area_px2 = std::numbers::pi * std::abs(k) / std::sqrt(det_A);
    return out.centre_ideal_px.allFinite() && std::isfinite(out.area_px2);
}

}  // namespace teleaid
