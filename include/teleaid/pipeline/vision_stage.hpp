// The vision thread's work for one frame, without the thread: apply the operator's commands,
// run the tracker, compare the pose with the goal, and fill the AidFrame the display draws.
// Commands are applied here, between frames, so each takes effect on the very next frame and
// "set goal" takes the newest pose; file work (saving and loading goals, the state file) is
// handed to the housekeeping thread as a HousekeepingRequest. Called from the vision thread only.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "teleaid/display/aid_frame.hpp"
#include "teleaid/display/display_params.hpp"
#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/pose_error.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/image/frame.hpp"
#include "teleaid/input/command.hpp"
#include "teleaid/pipeline/operator_state.hpp"
#include "teleaid/pipeline/trial_recorder.hpp"
#include "teleaid/track/tracker.hpp"
#include "teleaid/track/tracker_params.hpp"
#include "teleaid/vision/detector_params.hpp"

namespace teleaid {

// Something the vision thread wants done off the real-time path.
struct HousekeepingRequest {
    enum class Kind : std::uint8_t { kSaveGoal, kLoadGoal, kNextGoal, kSaveState, kSnapshot, kLog };
    Kind kind = Kind::kSaveState;
    OperatorState state;  // the operator's settings and goal after the command
    std::string message;  // what the command did, for the log
};

// What a command's outcome leaves for the housekeeping thread (VisionStage::apply): its file
// work, or only its message for the log, with the state after it.
HousekeepingRequest housekeeping_request(const CommandOutcome& outcome, const OperatorState& state);

// What the vision stage is made of (config/from_config.hpp assembles it from a Config).
struct VisionStageParams {
    CameraModel camera;
    TargetModel target;
    DetectorParams detector;
    TrackerParams tracker;
    Transform T_tool_camera = Transform::Identity();
    PoseErrorMode pose_error_mode = PoseErrorMode::exact;
    AidParams aid;                  // the operator's toggles at start
    int threshold_offset_step = 2;  // contrast steps per press ([buttons])
    int min_contrast_step = 4;
};

class VisionStage {
public:
    explicit VisionStage(const VisionStageParams& params);

    // Applies one operator command (CommandHandler, operator_state.hpp). Returns the file
    // work it asks for, if any. Allocates only when a goal is set (its name).
    std::optional<HousekeepingRequest> apply(const CommandEvent& event);

    // Runs the tracker on `frame` and fills `out`. Allocates nothing.
    void process(CapturedFrame& frame, AidFrame& out);

    // The whole operator state at once (loaded at start, or a goal loaded from a file).
    void set_state(const OperatorState& state);
    const OperatorState& state() const { return state_; }
    void set_goal(const std::optional<Goal>& goal) { state_.goal = goal; }

    // Trial mode (borrowed, outliving the stage; null: off): trial_start and trial_done go to it,
    // and it sees every processed frame.
    void set_trial_recorder(TrialRecorder* recorder) { trials_ = recorder; }
    TrialRecorder* trial_recorder() const { return trials_; }

    // Benchmarking: search the whole image on every frame (the worst case), never TRACK.
    void set_force_acquire(bool on) { force_acquire_ = on; }
    const Tracker& tracker() const { return tracker_; }

private:
    VisionStageParams params_;
    Tracker tracker_;
    CommandHandler handler_;
    OperatorState state_;
    std::optional<Transform> last_pose_;  // the newest pose, for "set goal to current"
    bool force_acquire_ = false;
    TrialRecorder* trials_ = nullptr;
};

}  // namespace teleaid
