#include "teleaid/pipeline/operator_state.hpp"

#include <algorithm>

namespace teleaid {
namespace {

// The contrast controls' ranges (the config's [threshold] limits).
constexpr int kOffsetMin = -128, kOffsetMax = 127;
constexpr int kMinContrastMin = 1, kMinContrastMax = 255;

CommandOutcome toggle(bool& flag, Command c, const char* what) {
    flag = !flag;
    CommandOutcome o;
    o.command = c;
    o.changed = kChangedAid;
    o.state_to_save = true;
    o.message = std::string(what) + (flag ? " on" : " off");
    return o;
}

CommandOutcome step(int& value, int delta, int lo, int hi, Command c, const char* what) {
    CommandOutcome o;
    o.command = c;
    const int next = std::clamp(value + delta, lo, hi);
    if (next == value) {
        o.refused = true;
        o.message = std::string(what) + " already at its limit " + std::to_string(value);
        return o;
    }
    value = next;
    o.changed = kChangedThreshold;
    o.state_to_save = true;
    o.message = std::string(what) + " " + std::to_string(value);
    return o;
}

}  // namespace

OperatorState OperatorState::initial(const AidParams& aid, const ThresholdParams& threshold) {
    OperatorState s;
    s.aid = aid;
    s.threshold_offset = threshold.threshold_offset;
    s.min_contrast = threshold.min_contrast;
    return s;
}

CommandHandler::CommandHandler(const CameraModel& camera, const TargetModel& target, int threshold_offset_step,
                               int min_contrast_step)
    : camera_(camera),
      target_(target),
      threshold_offset_step_(threshold_offset_step),
      min_contrast_step_(min_contrast_step) {}

CommandOutcome CommandHandler::apply(OperatorState& s, Command c, const std::optional<Transform>& pose,
                                     std::time_t wall_time) const {
    CommandOutcome o;
    o.command = c;
    switch (c) {
        case Command::kToggleCrosshairs: return toggle(s.aid.crosshairs, c, "crosshairs");
        case Command::kToggleWireframe: return toggle(s.aid.wireframe, c, "wireframe");
        case Command::kToggleOrientationReticle: return toggle(s.aid.orientation_reticle, c, "orientation reticle");
        case Command::kToggleOrientationText: return toggle(s.aid.orientation_text, c, "orientation text");
        case Command::kToggleTranslationReticle: return toggle(s.aid.translation_reticle, c, "translation reticle");
        case Command::kToggleTranslationText: return toggle(s.aid.translation_text, c, "translation text");
        case Command::kToggleTracking:
            s.tracking = !s.tracking;
            o.changed = kChangedTracking;
            o.state_to_save = true;
            o.message = s.tracking ? "tracking on" : "tracking off";
            return o;
        case Command::kSetGoalToCurrent:
            if (!pose) {
                o.refused = true;
                o.message = "no target in view: goal unchanged";
                return o;
            }
            s.goal = make_goal(*pose, camera_, target_, wall_time);
            o.changed = kChangedGoal;
            o.message = "goal set to the current pose (" + s.goal->name + ")";
            return o;
        case Command::kSetGoalToObject:
            // The paper's "goal pose = the object's coordinate frame": T_camera_target = I.
            s.goal = make_goal(Transform::Identity(), camera_, target_, wall_time);
            s.goal->name = "object-frame";
            o.changed = kChangedGoal;
            o.message = "goal set to the object's frame";
            return o;
        case Command::kClearGoal:
            if (!s.goal) {
                o.refused = true;
                o.message = "no goal to clear";
                return o;
            }
            s.goal.reset();
            o.changed = kChangedGoal;
            o.message = "goal cleared";
            return o;
        case Command::kSaveGoal:
            if (!s.goal) {
                o.refused = true;
                o.message = "no goal to save";
                return o;
            }
            o.io = CommandOutcome::Io::kSaveGoal;
            o.message = "saving goal " + s.goal->name;
            return o;
        case Command::kLoadGoal:
            o.io = CommandOutcome::Io::kLoadGoal;
            o.message = "loading the goal file";
            return o;
        case Command::kNextGoal:
            o.io = CommandOutcome::Io::kNextGoal;
            o.message = "loading the next stored goal";
            return o;
        case Command::kContrastUp:
            return step(s.threshold_offset, threshold_offset_step_, kOffsetMin, kOffsetMax, c, "threshold offset");
        case Command::kContrastDown:
            return step(s.threshold_offset, -threshold_offset_step_, kOffsetMin, kOffsetMax, c, "threshold offset");
        case Command::kMinContrastUp:
            return step(s.min_contrast, min_contrast_step_, kMinContrastMin, kMinContrastMax, c, "minimum contrast");
        case Command::kMinContrastDown:
            return step(s.min_contrast, -min_contrast_step_, kMinContrastMin, kMinContrastMax, c, "minimum contrast");
        case Command::kSnapshot:
            o.io = CommandOutcome::Io::kSnapshot;
            o.message = "snapshot";
            return o;
        case Command::kTrialStart:
        case Command::kTrialDone:
            // The trial recorder's (pipeline/trial_recorder.hpp); reaching here means trial mode is off.
            o.refused = true;
            o.message = "trial mode is off (no [trials] schedule)";
            return o;
        case Command::kCount: break;
    }
    o.refused = true;
    o.message = "unknown command";
    return o;
}

}  // namespace teleaid
