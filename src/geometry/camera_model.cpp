#include "teleaid/geometry/camera_model.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace teleaid {

Eigen::Vector2d CameraModel::distort_normalized(const Eigen::Vector2d& xy) const {
    const auto& d = distortion;
    const double x = xy.x(), y = xy.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    return {x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x),
            y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y};
}

Eigen::Vector2d CameraModel::distort_normalized(const Eigen::Vector2d& xy, Eigen::Matrix2d& jacobian) const {
    const auto& d = distortion;
    const double x = xy.x(), y = xy.y();
    const double r2 = x * x + y * y;
    const double radial = 1.0 + r2 * (d[0] + r2 * (d[1] + r2 * d[4]));
    // d(radial)/d(r2)
    const double dradial = d[0] + r2 * (2.0 * d[1] + 3.0 * r2 * d[4]);
    jacobian(0, 0) = radial + x * dradial * 2.0 * x + 2.0 * d[2] * y + d[3] * 6.0 * x;
    jacobian(0, 1) = x * dradial * 2.0 * y + 2.0 * d[2] * x + d[3] * 2.0 * y;
    jacobian(1, 0) = y * dradial * 2.0 * x + d[2] * 2.0 * x + 2.0 * d[3] * y;
    jacobian(1, 1) = radial + y * dradial * 2.0 * y + d[2] * 6.0 * y + 2.0 * d[3] * x;
    return {x * radial + 2.0 * d[2] * x * y + d[3] * (r2 + 2.0 * x * x),
            y * radial + d[2] * (r2 + 2.0 * y * y) + 2.0 * d[3] * x * y};
}

bool CameraModel::undistort_normalized(const Eigen::Vector2d& xy_distorted, Eigen::Vector2d& xy) const {
    return undistort_normalized_from(xy_distorted, xy_distorted, xy);
}

bool CameraModel::undistort_normalized_from(const Eigen::Vector2d& xy_distorted, const Eigen::Vector2d& guess,
                                            Eigen::Vector2d& xy, double tolerance) const {
    if (!has_distortion()) {
        xy = xy_distorted;
        return true;
    }
    xy = guess;
    // Newton on f(xy) = distort(xy) - target. Started from the distorted point, for the radial
    // lenses teleaid meets, it is within the basin of the root.
    for (int iter = 0; iter < 30; ++iter) {
        Eigen::Matrix2d J;
        const Eigen::Vector2d residual = distort_normalized(xy, J) - xy_distorted;
        if (residual.squaredNorm() < tolerance * tolerance) return true;
        const double det = J.determinant();
        if (!(std::abs(det) > 1e-12)) return false;
        Eigen::Vector2d step = J.inverse() * residual;
        // Damp steps that would leave the sane field of view.
        const double n = step.norm();
        if (n > 0.5) step *= 0.5 / n;
        xy -= step;
    }
    return (distort_normalized(xy) - xy_distorted).squaredNorm() < std::max(1e-20, tolerance * tolerance);
}

Eigen::Vector2d CameraModel::pixel_from_normalized(const Eigen::Vector2d& xy) const {
    const Eigen::Vector2d d = distort_normalized(xy);
    return {fx * d.x() + cx, fy * d.y() + cy};
}

bool CameraModel::normalized_from_pixel(const Eigen::Vector2d& uv, Eigen::Vector2d& xy) const {
    return undistort_normalized(Eigen::Vector2d((uv.x() - cx) / fx, (uv.y() - cy) / fy), xy);
}

Eigen::Vector2d CameraModel::project(const Eigen::Vector3d& p_camera) const {
    return pixel_from_normalized(Eigen::Vector2d(p_camera.x() / p_camera.z(), p_camera.y() / p_camera.z()));
}

bool CameraModel::has_distortion() const {
    for (double k : distortion)
        if (k != 0.0) return true;
    return false;
}

}  // namespace teleaid
