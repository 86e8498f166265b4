// What the operator asks for, from whichever panel: GPIO buttons, a keyboard or a script.
// Commands travel input → vision/display through an SPSC ring; each takes effect within a frame.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

namespace teleaid {

enum class Command : std::uint8_t {
    kToggleCrosshairs,
    kToggleWireframe,
    kToggleOrientationReticle,
    kToggleOrientationText,
    kToggleTranslationReticle,
    kToggleTranslationText,
    kToggleTracking,    // NOT_TRACKING ↔ ACQUIRE
    kSetGoalToCurrent,  // the current pose becomes the goal
    kSaveGoal,          // write the goal to the goal file (atomically)
    kLoadGoal,          // read the goal file again
    kSetGoalToObject,   // the goal is the object's own frame (T_camera_target = identity)
    kNextGoal,          // cycle through the stored goals
    kClearGoal,
    kContrastUp,  // the paper's two operator contrast controls (§4.6): threshold offset
    kContrastDown,
    kMinContrastUp,  // and the minimum edge contrast
    kMinContrastDown,
    kSnapshot,    // a PNG of the composed screen
    kTrialStart,  // trial mode (paper §6.3): the start signal of the next scheduled trial
    kTrialDone,   // the subject's "done": the trial's time and final error are recorded
    kCount
};

// The config's and the log's name of a command ("toggle_crosshairs", …).
std::string_view to_string(Command c);
std::optional<Command> command_from_string(std::string_view name);

struct CommandEvent {
    Command command = Command::kCount;
    std::int64_t time_ns = 0;  // CLOCK_MONOTONIC of the press (kernel timestamp for GPIO)
};

}  // namespace teleaid
