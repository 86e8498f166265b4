// Scripted motions of the synthetic camera: each a pure, deterministic function from a frame
// index and a frame rate to the scene the renderer draws (pose, motion blur, occluder, noise).
//
//   approach  from 900 mm away, off-axis and rotated, to the goal pose over 4 s (an S-curve),
//             then holding still near it (a tremor of a few tenths of a mm), forever;
//   sweep     fast lateral sweeps about the home pose, 240 frames whose speed rises to a peak
//             of about 57 px/frame and falls again (defined per frame, so at any fps);
//   exit      the target slides out of the image to the right, stays out, and comes back;
//   occluder  a dark bar (a gripper finger) slides across in front, stops over P5 and leaves;
//   tour      approach, back to the home pose, sweep, exit, occluder, still; then again;
//   still     the home pose, only the sensor noise changes;
//   fast      issue 11's 30 fps test: 300 frames of sweeps about the home pose whose speed rises
//             to 60 px/frame and falls again, with a little rotation;
//   hard      issue 11's hard test: whips to 100 px/frame, partial exits over the image's left
//             and right edges in dim light (40%), an approach from 1.5 m to 0.2 m (40% light).
// sweep, exit, occluder, fast and hard start and end at the home pose and repeat; approach and
// still hold.
//
// Motion blur is always the image motion of the target's centre during the exposure, so it
// matches the motion by construction.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid {

enum class TrajectoryKind { approach, sweep, exit, occluder, tour, still, fast, hard };

// "approach", "sweep", "exit", "occluder", "tour", "still", "fast", "hard"; nullopt for anything else.
std::optional<TrajectoryKind> trajectory_from_name(std::string_view name);
const char* trajectory_name(TrajectoryKind kind);

struct TrajectoryOptions {
    // Exposure time: motion blur = image motion over it (0: none). < 0: exposure_fraction of
    // the frame interval (a camera on auto exposure indoors runs at about half).
    double exposure_ms = 2.0;
    double exposure_fraction = 0.5;
    double noise_sigma = 1.5;    // grey levels
    double blur_sigma_px = 0.5;  // defocus
    std::uint64_t seed = 1;      // noise: frame k uses a seed derived from (seed, k)
    int supersample = 8;         // renderer samples per pixel edge
};

class Trajectory {
public:
    Trajectory(TrajectoryKind kind, const CameraModel& camera, const TargetModel& target,
               TrajectoryOptions options = {});

    // The scene of frame `frame_index` (>= 0) at `fps` (> 0) frames per second. Pure: the same
    // arguments always give the same scene.
    SceneParams scene(std::int64_t frame_index, double fps) const;
    // The same frame as the parts of its exposure for SyntheticRenderer::render_exposure:
    // one part when the motion over the exposure is a uniform image shift to within 0.25 px,
    // else up to kMaxExposureParts sub-intervals, each with its own pose and blur. Returns the
    // number of parts; `mid` (= scene()) gets the truth and noise.
    static constexpr int kMaxExposureParts = 16;
    int exposure_parts(std::int64_t frame_index, double fps, std::array<SceneParams, kMaxExposureParts>& parts) const;
    // Exposure in frame intervals.
    double exposure_frames(double fps) const;
    // The pose and occluder at a real-valued frame coordinate (frame_index ± a fraction).
    Transform pose_at(double frame, double fps) const;
    ImageOccluder occluder_at(double frame, double fps) const;

    // Frames in one pass: tour, sweep, exit and occluder repeat after it; approach and still
    // hold their last pose after it.
    std::int64_t period_frames(double fps) const;

    TrajectoryKind kind() const { return kind_; }
    const TrajectoryOptions& options() const { return options_; }

    // The approach's goal (T_camera_target at the goal position) and the home pose the other
    // motions move about.
    static Transform goal_pose();
    static Transform home_pose();

private:
    TrajectoryKind kind_;
    CameraModel camera_;
    TargetModel target_;
    TrajectoryOptions options_;
};

}  // namespace teleaid
