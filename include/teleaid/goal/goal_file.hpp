// A goal: the pose T_camera_target recorded at the goal position (paper §3.1), with the camera
// and target it was taken with, because it only means something with those. Stored as TOML:
//
//   teleaid_goal = 1                       # format version
//   name = "goal-20240501-123456"
//   time = "2024-05-01T12:34:56Z"          # ISO 8601, UTC
//   T_camera_target = [[r, r, r, tx], [r, r, r, ty], [r, r, r, tz], [0, 0, 0, 1]]  # row-major, mm
//   [camera]  width, height, fx, fy, cx, cy, distortion   (the config's [camera] keys)
//   [target]  ring_outer_diameter_mm, ring_inner_diameter_mm, points_mm  (the config's [target])
#pragma once

#include <ctime>
#include <string>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/result.hpp"

namespace teleaid {

struct Goal {
    std::string name;  // letters, digits, '-', '_', '.'; names the goal's file in the goal directory
    std::string time;  // when it was recorded, ISO 8601 UTC ("2024-05-01T12:34:56Z")
    CameraModel camera;
    TargetModel target;
    Transform T_camera_target = Transform::Identity();
};

// The goal recorded now (wall-clock `when`) with this camera and target; named
// "goal-YYYYMMDD-HHMMSS" after its time.
Goal make_goal(const Transform& T_camera_target, const CameraModel& camera, const TargetModel& target,
               std::time_t when);
std::string iso_time_utc(std::time_t when);
bool valid_goal_name(const std::string& name);

// Text <-> goal. The text round-trips exactly (doubles with 17 digits). Parse errors name
// "FILE:LINE:" and the key; a rotation that is not orthonormal or a last row that is not
// [0, 0, 0, 1] is refused.
std::string goal_to_toml(const Goal& goal);
Result<Goal> parse_goal(const std::string& text, const std::string& file);

// Parses, and refuses a goal taken with another camera or target than `camera`/`target`,
// naming the first field that differs with both values
// ("FILE:LINE: camera.fx = 600 in the goal, 580 in the config: ...").
Result<Goal> parse_goal_for(const std::string& text, const std::string& file, const CameraModel& camera,
                            const TargetModel& target);

// Reads, parses and checks against the current camera and target.
Result<Goal> read_goal_file(const std::string& path, const CameraModel& camera, const TargetModel& target);
// Written atomically (image/atomic_file.hpp).
Result<void> write_goal_file(const std::string& path, const Goal& goal);

}  // namespace teleaid
