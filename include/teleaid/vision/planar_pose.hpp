// Pose of a planar target from its points (paper §4.3). The paper used Hung–Yeh–Harwood on the
// four corners; teleaid uses IPPE (Collins & Bartoli 2014) on all points, which gives both
// minima of the planar pose problem in closed form, then refines each with Levenberg–Marquardt
// on the reprojection error in the distorted image, and keeps the better.
#pragma once

#include <span>

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/vision/detector_params.hpp"

namespace teleaid {

inline constexpr int kMaxPosePoints = 16;

struct PlanarPose {
    Transform T_camera_target = Transform::Identity();
    double rms_px = 0.0;  // reprojection RMS of the chosen pose, distorted image
    // The other minimum: its pose and RMS. When both seeds converge to one minimum, the second
    // IPPE solution's RMS before refinement stands in (there is no real second minimum).
    Transform alternative = Transform::Identity();
    double alternative_rms_px = 0.0;
    bool distinct_minima = false;
    int iterations = 0;
    // alternative_rms / rms: how clearly the chosen pose wins (large = clear).
    double ambiguity_ratio() const { return rms_px > 0.0 ? alternative_rms_px / rms_px : 1e9; }
};

// Homography (normalised DLT) mapping model (X, Y) to image (x, y); false if degenerate.
bool homography_dlt(std::span<const Eigen::Vector2d> model, std::span<const Eigen::Vector2d> image, Eigen::Matrix3d& H);

// The two IPPE rotations and translations for model points on z = 0 (any origin) seen at
// normalised undistorted image points.
bool ippe_solutions(std::span<const Eigen::Vector3d> model, std::span<const Eigen::Vector2d> normalized,
                    Transform& first, Transform& second);

// Levenberg–Marquardt on the distorted-image reprojection error; returns the RMS (px).
double refine_pose(const CameraModel& camera, std::span<const Eigen::Vector3d> model,
                   std::span<const Eigen::Vector2d> points_px, Transform& T_camera_target, int max_iterations,
                   int* iterations = nullptr);

double reprojection_rms(const CameraModel& camera, std::span<const Eigen::Vector3d> model,
                        std::span<const Eigen::Vector2d> points_px, const Transform& T_camera_target);

// The printed face looks at the camera: the target lies in front of it (z > 0) and its z axis
// points away from it. Every pose reported, by ACQUIRE or TRACK, passes this one rule.
inline bool faces_the_camera(const Transform& T_camera_target) {
    return T_camera_target.linear()(2, 2) > 0.0 && T_camera_target.translation().z() > 0.0;
}

// The whole estimate: undistort, IPPE, refine both, choose. False if the points are degenerate
// or a pose puts the target behind the camera.
bool estimate_planar_pose(const CameraModel& camera, std::span<const Eigen::Vector3d> model,
                          std::span<const Eigen::Vector2d> points_px, const PoseParams& params, PlanarPose& out);

}  // namespace teleaid
