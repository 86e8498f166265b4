// Pose error against a goal (docs/DESIGN.md "Pose error", paper §3.1 and Appendix 1).
#pragma once

#include "teleaid/geometry/transform.hpp"

namespace teleaid {

enum class PoseErrorMode {
    // T_tool_goaltool = T_tool_camera · T_camera_target(now) · T_camera_target(goal)⁻¹ · T_tool_camera⁻¹
    exact,
    // The paper's display: T_camera_target(goal)⁻¹ · T_camera_target(now) (Appendix 1), whose
    // translation carries an extra rotation term when the orientation is off.
    paper,
};

struct PoseError {
    Transform T_tool_goaltool;       // the motion to make, in the current tool frame
    PitchYawRoll rotation;           // R = Rz(roll) Ry(yaw) Rx(pitch) of T_tool_goaltool
    Eigen::Vector3d translation_mm;  // T_tool_goaltool's translation
};

PoseError compute_pose_error(const Transform& T_camera_target_now, const Transform& T_camera_target_goal,
                             const Transform& T_tool_camera, PoseErrorMode mode);

}  // namespace teleaid
