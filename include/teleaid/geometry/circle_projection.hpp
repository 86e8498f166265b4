// The image of a circle of the target plane: a conic, whose centre and area say where a ring
// should appear and how large, given a pose.
#pragma once

#include <Eigen/Core>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/transform.hpp"

namespace teleaid {

struct ProjectedCircle {
    Eigen::Vector2d centre_ideal_px = Eigen::Vector2d::Zero();  // the ellipse's centre, undistorted image
    double area_px2 = 0.0;                                      // its area
};

// The circle of radius `radius_mm` about `centre_mm` (target frame, z = 0) under T_camera_target,
// through the pinhole (no distortion). False if the circle is not imaged as an ellipse (it
// reaches the camera's plane) or the numbers are not finite.
bool project_circle(const CameraModel& camera, const Transform& T_camera_target, const Eigen::Vector3d& centre_mm,
                    double radius_mm, ProjectedCircle& out);

}  // namespace teleaid
