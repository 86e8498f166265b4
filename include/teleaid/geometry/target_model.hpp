// The five-CCC target (docs/DESIGN.md "Target"): CCC centres in the target frame {S}, mm.
#pragma once

#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/Core>

namespace teleaid {

inline constexpr int kTargetPoints = 5;

struct TargetModel {
    double ring_outer_diameter_mm = 20.0;
    double ring_inner_diameter_mm = 10.0;
    // The white card reaches this far beyond the CCC centres' rectangle (mm; at least the
    // outer radius). TRACK keeps a smeared ring's measurement off the card's edges.
    double card_margin_mm = 18.0;
    double ring_outer_radius_mm() const { return 0.5 * ring_outer_diameter_mm; }
    double ring_inner_radius_mm() const { return 0.5 * ring_inner_diameter_mm; }
    // Inner over outer diameter, and (outer / inner)²: the ratio a CCC is recognised by.
    double ring_inner_over_outer() const { return ring_inner_diameter_mm / ring_outer_diameter_mm; }
    double ring_ratio_sq() const { return std::pow(ring_outer_diameter_mm / ring_inner_diameter_mm, 2.0); }
    // Inside the outer edge (the dark ring and its white hole), mm².
    double ring_outer_area_mm2() const { return std::numbers::pi * std::pow(ring_outer_radius_mm(), 2.0); }
    // Model order P1..P5: P1–P4 the rectangle's corners, P5 on the P1–P2 side.
    std::array<Eigen::Vector3d, kTargetPoints> points_mm{
        Eigen::Vector3d(-82.5, -31.5, 0.0), Eigen::Vector3d(82.5, -31.5, 0.0), Eigen::Vector3d(82.5, 31.5, 0.0),
        Eigen::Vector3d(-82.5, 31.5, 0.0), Eigen::Vector3d(0.0, -31.5, 0.0)};
    // The rectangle of the CCC centres on the target plane (mm), grown by `margin_mm` each way.
    void centres_rectangle_mm(double margin_mm, Eigen::Vector2d& lo, Eigen::Vector2d& hi) const {
        lo = hi = points_mm[0].head<2>();
        for (const Eigen::Vector3d& p : points_mm) {
            lo = lo.cwiseMin(p.head<2>());
            hi = hi.cwiseMax(p.head<2>());
        }
        lo.array() -= margin_mm;
        hi.array() += margin_mm;
    }
};

}  // namespace teleaid
