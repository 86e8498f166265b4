// What the operator has set from the panel, and what each command does to it (paper §4.6):
// the six aid toggles, tracking on/off, the two contrast controls, and the goal.
//
// CommandHandler is pure (no files, no clock): it applies a command to an OperatorState and
// says what changed, so the pipeline can apply that within one frame. The file side of the
// goal commands (save, load, next) is GoalStore's (goal/goal_store.hpp), done off the vision
// thread by the Housekeeper (housekeeper.hpp). Here in pipeline because it joins display's
// toggles, input's commands and goal's files (docs/DESIGN.md "Layering").
#pragma once

#include <cstdint>
#include <ctime>
#include <optional>
#include <string>

#include "teleaid/display/display_params.hpp"
#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/target_model.hpp"
#include "teleaid/goal/goal_file.hpp"
#include "teleaid/input/command.hpp"
#include "teleaid/vision/detector_params.hpp"

namespace teleaid {

struct OperatorState {
    AidParams aid;             // the six toggles (the drawing parameters come along unchanged)
    int threshold_offset = 0;  // ThresholdParams::threshold_offset, contrast control 2
    int min_contrast = 24;     // ThresholdParams::min_contrast, contrast control 1
    bool tracking = true;      // false: NOT_TRACKING, the video passes through untouched
    std::optional<Goal> goal;  // none: no pose error is shown

    // The configured settings ([aid], [threshold]) and no goal.
    static OperatorState initial(const AidParams& aid, const ThresholdParams& threshold);
    // The contrast controls into the detector's parameters.
    void apply_to(ThresholdParams& threshold) const {
        threshold.threshold_offset = threshold_offset;
        threshold.min_contrast = min_contrast;
    }
};

// Bits of CommandOutcome::changed: which part of the state a command changed.
enum StateChange : std::uint32_t {
    kChangedAid = 1u << 0,
    kChangedThreshold = 1u << 1,
    kChangedTracking = 1u << 2,
    kChangedGoal = 1u << 3,
};

struct CommandOutcome {
    // File work a command asks for; CommandHandler leaves it to the caller: VisionStage hands
    // it over as a HousekeepingRequest, the Housekeeper does it. kSnapshot is the display's.
    enum class Io : std::uint8_t { kNone, kSaveGoal, kLoadGoal, kNextGoal, kSnapshot };

    Command command = Command::kCount;
    std::uint32_t changed = 0;   // StateChange bits
    bool refused = false;        // no effect (no pose to take a goal from, no goal to save)
    bool state_to_save = false;  // the persisted settings changed: write the state file
    Io io = Io::kNone;
    std::string message;  // one line for the log and the screen ("crosshairs off", …)
};

class CommandHandler {
public:
    // The camera and target (for new goals) and the contrast steps per press ([buttons]
    // threshold_offset_step, min_contrast_step).
    CommandHandler(const CameraModel& camera, const TargetModel& target, int threshold_offset_step,
                   int min_contrast_step);

    // `T_camera_target_now`: the pose in the current frame if the target is tracked.
    // `wall_time`: names and dates a goal set now.
    CommandOutcome apply(OperatorState& state, Command command, const std::optional<Transform>& T_camera_target_now,
                         std::time_t wall_time) const;

private:
    CameraModel camera_;
    TargetModel target_;
    int threshold_offset_step_ = 2;
    int min_contrast_step_ = 4;
};

}  // namespace teleaid
