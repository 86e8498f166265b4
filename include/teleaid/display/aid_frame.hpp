// Everything the overlay draws for one frame (paper §3.2), assembled by the pipeline from the
// newest TrackResult, the goal, the operator's toggles and the pipeline's own statistics.
// Plain data: the display reads it and touches nothing else.
#pragma once

#include <array>
#include <cstdint>

#include "teleaid/display/display_params.hpp"
#include "teleaid/geometry/pose_error.hpp"
#include "teleaid/vision/track_result.hpp"

namespace teleaid {

struct AidFrame {
    TrackResult track;        // the newest vision result
    std::int64_t now_ns = 0;  // when the frame is composed (for "lost for 1.2 s")

    bool has_goal = false;
    std::array<char, 48> goal_name{};  // NUL-terminated
    Transform T_camera_target_goal = Transform::Identity();
    bool has_error = false;         // track.found && has_goal
    PoseError error;                // the motion to make, in the tool frame
    bool within_tolerance = false;  // every error inside AidParams' tolerances

    AidParams aid;             // toggles, scales and tolerances, as the operator left them
    int threshold_offset = 0;  // the two contrast controls, shown when changed
    int min_contrast = 0;

    double fps = 0.0;           // frames shown per second, recent average
    double latency_ms = 0.0;    // capture to shown, recent average
    std::uint64_t dropped = 0;  // frames dropped so far
    bool camera_ok = true;      // false while the camera is missing (the last picture is kept, marked stale)
    bool video_only = false;    // a trial without the aid (paper §6.3): the video alone, no aid element, sign
                                // or error text (vision still measures)
};

}  // namespace teleaid
