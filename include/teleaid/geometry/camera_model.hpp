// Pinhole camera with OpenCV "plumb_bob" distortion [k1, k2, p1, p2, k3] (docs/DESIGN.md "Lens"):
// camera frame x right, y down, z forward; pixel centres at integer coordinates.
#pragma once

#include <array>

#include <Eigen/Core>

namespace teleaid {

struct CameraModel {
    int width = 640;
    int height = 480;
    double fx = 580.0;
    double fy = 580.0;
    double cx = 319.5;
    double cy = 239.5;
    std::array<double, 5> distortion{};  // k1, k2, p1, p2, k3

    // Normalized undistorted (x = X/Z, y = Y/Z) → normalized distorted.
    Eigen::Vector2d distort_normalized(const Eigen::Vector2d& xy) const;
    // Same, with the 2×2 Jacobian d(distorted)/d(undistorted).
    Eigen::Vector2d distort_normalized(const Eigen::Vector2d& xy, Eigen::Matrix2d& jacobian) const;
    // Normalized distorted → normalized undistorted, by Newton iteration on the forward model
    // (converges to < 1e-12 normalized units, i.e. far below 0.001 px, inside the lens's
    // monotonic region). Returns false if it did not converge (a point beyond the lens's fold).
    bool undistort_normalized(const Eigen::Vector2d& xy_distorted, Eigen::Vector2d& xy) const;
    // Same, starting Newton from `guess` (a nearby point's solution): one or two steps instead of
    // five when many points of one small region are undistorted. Stops once the residual is
    // below `tolerance` (normalized units; the default is exact to rounding).
    bool undistort_normalized_from(const Eigen::Vector2d& xy_distorted, const Eigen::Vector2d& guess,
                                   Eigen::Vector2d& xy, double tolerance = 1e-13) const;

    // Pixel (distorted image) ↔ normalized undistorted.
    Eigen::Vector2d pixel_from_normalized(const Eigen::Vector2d& xy) const;
    bool normalized_from_pixel(const Eigen::Vector2d& uv, Eigen::Vector2d& xy) const;

    // A camera-frame point (mm, z > 0) → pixel in the distorted image.
    Eigen::Vector2d project(const Eigen::Vector3d& p_camera) const;
    bool has_distortion() const;
};

}  // namespace teleaid
