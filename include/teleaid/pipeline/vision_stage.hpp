// The vision thread's work for one frame, without the thread: apply the operator's commands,
// run the tracker, compare the pose with the goal, and fill the AidFrame the display draws.
// Pure logic over plain state; the Pipeline calls it from the vision thread only.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string_view>

#include "teleaid/config/config.hpp"
#include "teleaid/display/aid_frame.hpp"
#include "teleaid/image/frame.hpp"
#include "teleaid/input/command.hpp"
#include "teleaid/track/tracker.hpp"

namespace teleaid {

struct Goal {
    std::array<char, 48> name{};  // NUL-terminated
    Transform T_camera_target = Transform::Identity();
};

// Something the vision thread wants done off the real-time path (file writes, snapshots).
struct HousekeepingRequest {
    enum class Kind : std::uint8_t { kSaveGoal, kLoadGoal, kNextGoal, kSaveState, kSnapshot };
    Kind kind = Kind::kSaveState;
    bool has_goal = false;
    Goal goal;
};

class VisionStage {
public:
    explicit VisionStage(const Config& config);

    // Applies one operator command. Returns a request for the housekeeping thread, if any.
    std::optional<HousekeepingRequest> apply(const CommandEvent& event);

    // Runs the tracker on `frame` and fills `out` (allocates nothing).
    void process(CapturedFrame& frame, AidFrame& out);

    void set_goal(const Goal& goal);
    void clear_goal() { has_goal_ = false; }
    bool has_goal() const { return has_goal_; }
    const Goal& goal() const { return goal_; }
    const AidParams& aid() const { return aid_; }
    void set_aid(const AidParams& aid) { aid_ = aid; }
    const ThresholdParams& threshold() const { return threshold_; }
    void set_threshold(const ThresholdParams& p);
    void set_tracking(bool on) { tracker_.set_enabled(on); }
    const Tracker& tracker() const { return tracker_; }

private:
    Config config_;
    Tracker tracker_;
    AidParams aid_;
    ThresholdParams threshold_;
    bool has_goal_ = false;
    Goal goal_;
    std::optional<Transform> last_pose_;  // the newest pose, for "set goal to current"
};

}  // namespace teleaid
