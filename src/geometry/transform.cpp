#include "teleaid/geometry/transform.hpp"

#include <algorithm>
#include <cmath>

namespace teleaid {

Eigen::Matrix3d rotation_from_pitch_yaw_roll(const PitchYawRoll& pyr) {
    return (Eigen::AngleAxisd(pyr.roll, Eigen::Vector3d::UnitZ()) *
            Eigen::AngleAxisd(pyr.yaw, Eigen::Vector3d::UnitY()) *
            Eigen::AngleAxisd(pyr.pitch, Eigen::Vector3d::UnitX()))
        .toRotationMatrix();
}

PitchYawRoll pitch_yaw_roll_from_rotation(const Eigen::Matrix3d& R) {
    // R = Rz(c) Ry(b) Rx(a): R(2,0) = -sin b, R(2,1) = cos b sin a, R(2,2) = cos b cos a,
    // R(1,0) = sin c cos b, R(0,0) = cos c cos b.
    PitchYawRoll out;
    const double sb = std::clamp(-R(2, 0), -1.0, 1.0);
    out.yaw = std::asin(sb);
    if (std::abs(sb) < 1.0 - 1e-12) {
        out.pitch = std::atan2(R(2, 1), R(2, 2));
        out.roll = std::atan2(R(1, 0), R(0, 0));
    } else {
        out.roll = 0.0;
        out.pitch = std::atan2(-R(1, 2), R(1, 1));
    }
    return out;
}

Eigen::Matrix3d rotation_from_vector(const Eigen::Vector3d& rvec) {
    const double angle = rvec.norm();
    if (angle < 1e-15) return Eigen::Matrix3d::Identity();
    return Eigen::AngleAxisd(angle, rvec / angle).toRotationMatrix();
}

Eigen::Vector3d vector_from_rotation(const Eigen::Matrix3d& R) {
    const Eigen::AngleAxisd aa(R);
    return aa.axis() * aa.angle();
}

double rotation_angle_between(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
    // atan2 of sine and cosine: acos of the trace alone cannot resolve angles below ~1e-8 rad.
    const Eigen::Matrix3d M = a.transpose() * b;
    const Eigen::Vector3d vee(M(2, 1) - M(1, 2), M(0, 2) - M(2, 0), M(1, 0) - M(0, 1));
    return std::atan2(0.5 * vee.norm(), 0.5 * (M.trace() - 1.0));
}

Transform make_transform(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
    Transform T = Transform::Identity();
    T.linear() = R;
    T.translation() = t;
    return T;
}

}  // namespace teleaid
