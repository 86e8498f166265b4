// The synthetic camera as a frame source: the renderer (sim/renderer.hpp) moving along a
// trajectory (trajectory.hpp), with the exact truth of every frame.
//
// Modes:
// - rendered per grab (the default): frame k is due at start + k / fps. Live, a grab returns
//   the newest frame whose time has come, stamped with that time; frames nobody took in time
//   are dropped and counted in dropped_before (rendering itself takes milliseconds, so a
//   render slower than the period drops frames too, as a real camera would for a slow reader).
//   Not live (a replay), every frame is yielded in order, paced or flat out.
// - prerendered: prerender(count) renders frames 0..count−1 before the clock starts; frame k
//   then shows prerendered frame k mod count (its truth too), served from memory with the
//   same timing rules. This is the bench's source: no render time in the loop.
// grab() allocates nothing in either mode once started.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "teleaid/capture/frame_pool.hpp"
#include "teleaid/capture/source.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid {

struct SyntheticSourceOptions {
    TrajectoryKind trajectory = TrajectoryKind::tour;
    TrajectoryOptions scene;  // exposure (motion blur), noise, seed
    double fps = 60.0;        // frame rate of the clock and of the trajectory
    int buffers = 4;          // frames held at once at most
    bool paced = true;        // false: frames as fast as they are taken (never dropped)
    bool live = true;         // false: never drop, wait for the pipeline (a replay)
    std::int64_t frames = 0;  // kEnd after this many frames (0: endless)
};

// Threading: every method from one thread (the capture thread), except truth(), which may be
// called from any thread for a frame it holds (the frame's truth is written before grab()
// returns it and not touched again until it is released).
class SyntheticSource final : public Source {
public:
    SyntheticSource(const CameraModel& camera, const TargetModel& target, SyntheticSourceOptions options);

    // Renders `count` (>= 1) frames now; call before start(). Allocates count images.
    Result<void> prerender(int count);
    int prerendered() const { return static_cast<int>(prerendered_.size()); }

    // Restarts the clock and the trajectory at frame 0.
    Result<void> start() override;
    void stop() override;
    Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) override;
    void release(const CapturedFrame& frame) override;

    int buffer_count() const override { return options_.buffers; }
    int width() const override { return renderer_.camera().width; }
    int height() const override { return renderer_.camera().height; }
    bool live() const override { return options_.live; }
    std::string describe() const override;
    // The exposure its frames are rendered with (CapturedFrame::exposure_ms).
    double exposure_ms() const { return 1000.0 * trajectory_.exposure_frames(options_.fps) / options_.fps; }
    std::optional<FrameTruth> truth(const CapturedFrame& frame) const override;

    const Trajectory& trajectory() const { return trajectory_; }
    // Frames dropped since start() (live only).
    std::uint64_t dropped_total() const { return dropped_total_; }

private:
    struct Slot {
        FrameTruth truth;
        std::uint64_t sequence = 0;
    };

    // Frame k's exposure (its parts when the motion over it is more than a shift).
    RenderTruth render_frame(std::int64_t k, MutableImageView out);

    SyntheticSourceOptions options_;
    SyntheticRenderer renderer_;
    std::array<SceneParams, Trajectory::kMaxExposureParts> parts_{};
    Trajectory trajectory_;
    FramePool pool_;  // images when rendering per grab; held flags only when prerendered
    std::vector<Slot> slots_;
    std::vector<Image> prerendered_;
    std::vector<FrameTruth> prerendered_truth_;
    ReplayPacer pacer_;  // paced, not live
    LiveClock clock_;    // paced and live
    std::int64_t next_index_ = 0;
    std::uint64_t dropped_total_ = 0;
    bool started_ = false;
};

}  // namespace teleaid
