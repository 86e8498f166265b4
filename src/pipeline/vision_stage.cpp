#include "teleaid/pipeline/vision_stage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

namespace teleaid {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;
constexpr int kContrastStep = 4;  // grey levels per press of a contrast button

void copy_name(std::array<char, 48>& dst, const std::array<char, 48>& src) {
    std::memcpy(dst.data(), src.data(), dst.size());
    dst.back() = '\0';
}

}  // namespace

VisionStage::VisionStage(const Config& config)
    : config_(config),
      tracker_(config.camera, config.target, config.detector, config.tracker),
      aid_(config.aid),
      threshold_(config.detector.threshold) {}

void VisionStage::set_goal(const Goal& goal) {
    goal_ = goal;
    goal_.name.back() = '\0';
    has_goal_ = true;
}

void VisionStage::set_threshold(const ThresholdParams& p) {
    threshold_ = p;
    tracker_.set_threshold_params(p);
}

std::optional<HousekeepingRequest> VisionStage::apply(const CommandEvent& event) {
    HousekeepingRequest save_state{HousekeepingRequest::Kind::kSaveState, false, {}};
    switch (event.command) {
        case Command::kToggleCrosshairs: aid_.crosshairs = !aid_.crosshairs; return save_state;
        case Command::kToggleWireframe: aid_.wireframe = !aid_.wireframe; return save_state;
        case Command::kToggleOrientationReticle: aid_.orientation_reticle = !aid_.orientation_reticle; return save_state;
        case Command::kToggleOrientationText: aid_.orientation_text = !aid_.orientation_text; return save_state;
        case Command::kToggleTranslationReticle: aid_.translation_reticle = !aid_.translation_reticle; return save_state;
        case Command::kToggleTranslationText: aid_.translation_text = !aid_.translation_text; return save_state;
        case Command::kToggleTracking: tracker_.set_enabled(!tracker_.enabled()); return std::nullopt;
        case Command::kSetGoalToCurrent: {
            if (!last_pose_) return std::nullopt;  // nothing seen: the goal stays
            Goal g;
            std::snprintf(g.name.data(), g.name.size(), "%s", "current pose");
            g.T_camera_target = *last_pose_;
            set_goal(g);
            return std::nullopt;
        }
        case Command::kSetGoalToObject: {
            Goal g;
            std::snprintf(g.name.data(), g.name.size(), "%s", "object frame");
            g.T_camera_target = Transform::Identity();
            set_goal(g);
            return std::nullopt;
        }
        case Command::kClearGoal: has_goal_ = false; return std::nullopt;
        case Command::kSaveGoal: {
            if (!has_goal_) return std::nullopt;
            HousekeepingRequest r{HousekeepingRequest::Kind::kSaveGoal, true, goal_};
            return r;
        }
        case Command::kLoadGoal: return HousekeepingRequest{HousekeepingRequest::Kind::kLoadGoal, false, {}};
        case Command::kNextGoal: return HousekeepingRequest{HousekeepingRequest::Kind::kNextGoal, false, {}};
        case Command::kSnapshot: return HousekeepingRequest{HousekeepingRequest::Kind::kSnapshot, false, {}};
        case Command::kContrastUp:
        case Command::kContrastDown: {
            ThresholdParams p = threshold_;
            const int step = event.command == Command::kContrastUp ? kContrastStep : -kContrastStep;
            p.threshold_offset = std::clamp(p.threshold_offset + step, -128, 127);
            set_threshold(p);
            return save_state;
        }
        case Command::kMinContrastUp:
        case Command::kMinContrastDown: {
            ThresholdParams p = threshold_;
            const int step = event.command == Command::kMinContrastUp ? kContrastStep : -kContrastStep;
            p.min_contrast = std::clamp(p.min_contrast + step, 1, 255);
            set_threshold(p);
            return save_state;
        }
        case Command::kCount: break;
    }
    return std::nullopt;
}

void VisionStage::process(CapturedFrame& frame, AidFrame& out) {
    const TrackResult& r = tracker_.process(frame.luma, frame.times.capture_ns);
    out.track = r;
    if (r.found) last_pose_ = r.T_camera_target;
    out.has_goal = has_goal_;
    if (has_goal_) {
        copy_name(out.goal_name, goal_.name);
        out.T_camera_target_goal = goal_.T_camera_target;
    } else {
        out.goal_name[0] = '\0';
    }
    out.has_error = r.found && has_goal_;
    out.within_tolerance = false;
    if (out.has_error) {
        out.error = compute_pose_error(r.T_camera_target, goal_.T_camera_target, config_.T_tool_camera,
                                       config_.pose_error_mode);
        const Eigen::Vector3d& t = out.error.translation_mm;
        const double deg[3] = {out.error.rotation.pitch * kRadToDeg, out.error.rotation.yaw * kRadToDeg,
                               out.error.rotation.roll * kRadToDeg};
        out.within_tolerance = t.cwiseAbs().maxCoeff() <= aid_.tolerance_mm &&
                               std::max({std::abs(deg[0]), std::abs(deg[1]), std::abs(deg[2])}) <= aid_.tolerance_deg;
    }
    out.aid = aid_;
    out.threshold_offset = threshold_.threshold_offset;
    out.min_contrast = threshold_.min_contrast;
}

}  // namespace teleaid
