// Rigid transforms (docs/DESIGN.md "Transforms and units"). `T_a_b` maps coordinates in frame b
// into frame a; millimetres and radians. Rotation shown to people: R = Rz(roll) · Ry(yaw) · Rx(pitch).
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace teleaid {

using Transform = Eigen::Isometry3d;

struct PitchYawRoll {
    double pitch = 0.0;  // about x, radians
    double yaw = 0.0;    // about y
    double roll = 0.0;   // about z
};

Eigen::Matrix3d rotation_from_pitch_yaw_roll(const PitchYawRoll& pyr);
// Inverse of the above; at gimbal lock (|yaw| = 90°) roll is set to 0.
PitchYawRoll pitch_yaw_roll_from_rotation(const Eigen::Matrix3d& R);

// Rotation vector (axis × angle) ↔ matrix.
Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& rvec);
Eigen::Vector3d vector_from_rotation(const Eigen::Matrix3d& R);

// Angle of R_a⁻¹ R_b in radians: the distance between two orientations.
double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

Transform make_transform(const Eigen::Matrix3d& R, const Eigen::Vector3d& t);

}  // namespace teleaid
