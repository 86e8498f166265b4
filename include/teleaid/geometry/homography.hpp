// Plane-to-plane homographies: the exact one through four correspondences (the target matcher's
// and the detector's prediction of a missing CCC from four found ones).
#pragma once

#include <array>

#include <Eigen/Core>

namespace teleaid {

// The homography H (H(2, 2) = 1) mapping each src[i] to dst[i] exactly; false when the four
// correspondences do not determine one (three collinear points, repeated points) or it is not
// finite.
bool homography_4pt(const std::array<Eigen::Vector2d, 4>& src, const std::array<Eigen::Vector2d, 4>& dst,
                    Eigen::Matrix3d& H);

// H applied to the point p (its image (x/w, y/w)).
Eigen::Vector2d apply_homography(const Eigen::Matrix3d& H, const Eigen::Vector2d& p);

}  // namespace teleaid
