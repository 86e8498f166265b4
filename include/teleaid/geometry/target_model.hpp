// The five-CCC target (docs/DESIGN.md "Target"): CCC centres in the target frame {S}, mm.
#pragma once

#include <array>

#include <Eigen/Core>

namespace teleaid {

inline constexpr int kTargetPoints = 5;

struct TargetModel {
    double ring_outer_diameter_mm = 20.0;
    double ring_inner_diameter_mm = 10.0;
    // Model order P1..P5: P1–P4 the rectangle's corners, P5 on the P1–P2 side.
    std::array<Eigen::Vector3d, kTargetPoints> points_mm{
        Eigen::Vector3d(-82.5, -31.5, 0.0), Eigen::Vector3d(82.5, -31.5, 0.0),
        Eigen::Vector3d(82.5, 31.5, 0.0), Eigen::Vector3d(-82.5, 31.5, 0.0),
        Eigen::Vector3d(0.0, -31.5, 0.0)};
};

}  // namespace teleaid
