// The synthetic scene camera (issue 12, paper §6.2): a fixed colour camera behind and to the
// right of the task (sim/scene_view.hpp) watching the tool fly the wrist camera's trajectory.
// Live like a camera: its clock runs whether or not anyone grabs, and grab() takes the newest
// frame due. Each frame is planar 4:2:0 colour (CapturedFrame::colour) with its luma.
#pragma once

#include <cstdint>
#include <string>

#include "teleaid/capture/frame_pool.hpp"
#include "teleaid/capture/source.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/sim/scene_view.hpp"

namespace teleaid {

struct SyntheticSceneSourceOptions {
    SceneViewOptions view;
    TrajectoryKind trajectory = TrajectoryKind::tour;
    double fps = 30.0;             // the scene camera's rate
    double trajectory_fps = 60.0;  // the wrist camera's rate, which the trajectory is defined at
    int buffers = 4;
    bool paced = true;        // false: frames as fast as they are taken
    std::int64_t frames = 0;  // kEnd after this many (0: endless)
};

// Threading: every method from one thread (the scene capture thread); a held frame's pixels may
// be read from any thread until it is released.
class SyntheticSceneSource final : public Source {
public:
    SyntheticSceneSource(const CameraModel& wrist_camera, const TargetModel& target,
                         SyntheticSceneSourceOptions options);
    ~SyntheticSceneSource() override;

    Result<void> start() override;
    void stop() override;
    Result<GrabStatus> grab(CapturedFrame& out, int timeout_ms) override;
    void release(const CapturedFrame& frame) override;

    int buffer_count() const override { return options_.buffers; }
    int width() const override { return options_.view.width; }
    int height() const override { return options_.view.height; }
    bool live() const override { return true; }
    std::string describe() const override;

private:
    SyntheticSceneSourceOptions options_;
    Trajectory trajectory_;
    SceneViewRenderer renderer_;
    FramePool pool_;
    LiveClock clock_;
    std::int64_t next_index_ = 0;
    bool started_ = false;
};

}  // namespace teleaid
