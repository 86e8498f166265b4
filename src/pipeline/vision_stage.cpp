#include "teleaid/pipeline/vision_stage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <numbers>

namespace teleaid {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

}  // namespace

HousekeepingRequest housekeeping_request(const CommandOutcome& o, const OperatorState& state) {
    HousekeepingRequest r;
    r.message = o.message;
    switch (o.io) {
        case CommandOutcome::Io::kSaveGoal: r.kind = HousekeepingRequest::Kind::kSaveGoal; break;
        case CommandOutcome::Io::kLoadGoal: r.kind = HousekeepingRequest::Kind::kLoadGoal; break;
        case CommandOutcome::Io::kNextGoal: r.kind = HousekeepingRequest::Kind::kNextGoal; break;
        case CommandOutcome::Io::kSnapshot: r.kind = HousekeepingRequest::Kind::kSnapshot; break;
        case CommandOutcome::Io::kNone:
            r.kind = o.state_to_save ? HousekeepingRequest::Kind::kSaveState : HousekeepingRequest::Kind::kLog;
            break;
    }
    r.state = state;
    return r;
}

VisionStage::VisionStage(const VisionStageParams& params)
    : params_(params),
      tracker_(params.camera, params.target, params.detector, params.tracker),
      handler_(params.camera, params.target, params.threshold_offset_step, params.min_contrast_step),
      state_(OperatorState::initial(params.aid, params.detector.threshold)) {}

void VisionStage::set_state(const OperatorState& state) {
    state_ = state;
    ThresholdParams p = params_.detector.threshold;
    state_.apply_to(p);
    tracker_.set_threshold_params(p);
    tracker_.set_enabled(state_.tracking);
}

std::optional<HousekeepingRequest> VisionStage::apply(const CommandEvent& event) {
    if (trials_ && (event.command == Command::kTrialStart || event.command == Command::kTrialDone)) {
        trials_->command(event);  // what it did comes out of the recorder's poll()
        return std::nullopt;
    }
    const CommandOutcome o = handler_.apply(state_, event.command, last_pose_, std::time(nullptr));
    if (o.changed & kChangedThreshold) {
        ThresholdParams p = params_.detector.threshold;
        state_.apply_to(p);
        tracker_.set_threshold_params(p);
    }
    if (o.changed & kChangedTracking) tracker_.set_enabled(state_.tracking);
    return housekeeping_request(o, state_);
}

void VisionStage::process(CapturedFrame& frame, AidFrame& out) {
    if (force_acquire_) tracker_.reset();
    tracker_.set_exposure_ms(frame.exposure_ms);
    const TrackResult& r = tracker_.process(frame.luma, frame.times.capture_ns);
    out.track = r;
    if (r.found) last_pose_ = r.T_camera_target;
    const std::optional<Goal>& goal = state_.goal;
    out.has_goal = goal.has_value();
    if (goal) {
        std::snprintf(out.goal_name.data(), out.goal_name.size(), "%s", goal->name.c_str());
        out.T_camera_target_goal = goal->T_camera_target;
    } else {
        out.goal_name[0] = '\0';
    }
    out.has_error = r.found && goal.has_value();
    out.within_tolerance = false;
    out.aid = state_.aid;
    if (out.has_error) {
        out.error = compute_pose_error(r.T_camera_target, goal->T_camera_target, params_.T_tool_camera,
                                       params_.pose_error_mode);
        const Eigen::Vector3d& t = out.error.translation_mm;
        const double worst_deg =
            kRadToDeg * std::max({std::abs(out.error.rotation.pitch), std::abs(out.error.rotation.yaw),
                                  std::abs(out.error.rotation.roll)});
        out.within_tolerance = t.cwiseAbs().maxCoeff() <= out.aid.tolerance_mm && worst_deg <= out.aid.tolerance_deg;
    }
    out.threshold_offset = state_.threshold_offset;
    out.min_contrast = state_.min_contrast;
    out.video_only = false;
    if (trials_) trials_->observe(frame, out);
}

}  // namespace teleaid
