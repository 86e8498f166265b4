#include "teleaid/geometry/pose_error.hpp"

namespace teleaid {

PoseError compute_pose_error(const Transform& T_camera_target_now, const Transform& T_camera_target_goal,
                             const Transform& T_tool_camera, PoseErrorMode mode) {
    PoseError out;
    if (mode == PoseErrorMode::exact) {
        out.T_tool_goaltool =
            T_tool_camera * T_camera_target_now * T_camera_target_goal.inverse() * T_tool_camera.inverse();
    } else {
        out.T_tool_goaltool = T_camera_target_goal.inverse() * T_camera_target_now;
    }
    out.rotation = pitch_yaw_roll_from_rotation(out.T_tool_goaltool.linear());
    out.translation_mm = out.T_tool_goaltool.translation();
    return out;
}

}  // namespace teleaid
