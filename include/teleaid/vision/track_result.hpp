// What the vision stage says about one frame: the tracker's state and, when the target is
// found, its five points and pose. Plain data, copied into rings and logs; here, below the
// tracker that fills it and the display that draws it (docs/DESIGN.md "Layering").
#pragma once

#include <array>
#include <cstdint>

#include <Eigen/Core>

#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/vision/stage_times.hpp"

namespace teleaid {

// Paper §4.6. kNotTracking: video passes through, nothing searched. kAcquire: the whole image
// is searched. kTrack: each CCC is refined from its last ray profile at its predicted position,
// or searched in a small window around the prediction where that fails.
enum class TrackerState : std::uint8_t { kNotTracking, kAcquire, kTrack };

const char* to_string(TrackerState s);  // "not_tracking", "acquire", "track" (docs/DESIGN.md "teleaid replay")

struct TrackResult {
    TrackerState state = TrackerState::kNotTracking;  // the state this frame was processed in
    bool found = false;                               // a pose for this frame
    bool degraded = false;          // the pose rests on four of five CCCs (the fifth is being searched)
    std::uint8_t points_valid = 0;  // bit i set: points_px[i] was measured in this frame
    std::array<Eigen::Vector2d, kTargetPoints> points_px{};  // model order, distorted image
    std::array<double, kTargetPoints> ring_radius_px{};      // apparent outer radius of each CCC
    Transform T_camera_target = Transform::Identity();
    double reprojection_rms_px = 0.0;
    // The planar pose's other minimum's reprojection RMS over the chosen pose's (as
    // PlanarPose::ambiguity_ratio; large: unambiguous; below 1 where TRACK keeps the worse-fitting
    // minimum because it is nearer the previous pose). A pose warm-started from the previous frame's (TRACK) has no
    // second minimum computed: it carries the ratio of the pose it descends from, the last one
    // solved from scratch (ACQUIRE, or TRACK where the warm start lost its basin). 0 until found.
    double ambiguity_ratio = 0.0;
    const char* reason = "";         // why not found (a static string)
    std::int64_t lost_since_ns = 0;  // when the target was last lost (0: never found or tracking)
    std::int64_t frames_since_found = 0;
    StageTimes times;         // vision stages of this frame
    double process_us = 0.0;  // whole vision step
};

}  // namespace teleaid
