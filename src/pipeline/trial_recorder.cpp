#include "teleaid/pipeline/trial_recorder.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>

namespace teleaid {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;
constexpr std::size_t kHistoryFrames = 2048;  // the window at up to 4 kHz for 0.5 s
constexpr std::size_t kEventSlots = 64;

std::string trial_name(const ScheduledTrial& t) {
    return "trial " + std::to_string(t.trial) + " (subject " + std::to_string(t.subject) + ", start location " +
           std::to_string(t.start_location) + ", aid " + (t.aid ? "shown" : "hidden") + ")";
}

}  // namespace

std::string recorded_trial_csv_line(const RecordedTrial& t) {
    char extra[200];
    std::snprintf(extra, sizeof extra, ",%.4f,%.4f,%.4f,%.4f,%.4f,%.4f,%d", t.translation_cm.x(), t.translation_cm.y(),
                  t.translation_cm.z(), t.rotation_deg.pitch, t.rotation_deg.yaw, t.rotation_deg.roll,
                  t.frames_averaged);
    return trial_csv_line(t.result) + extra;
}

TrialRecorder::TrialRecorder(TrialRecorderParams params)
    : params_(std::move(params)), history_(kHistoryFrames), events_(kEventSlots), next_(params_.next) {
    pending_.reserve(16);
}

std::int64_t TrialRecorder::frame_time(const CapturedFrame& frame) const {
    if (params_.clock == TrialRecorderParams::Clock::kRecording)
        return static_cast<std::int64_t>(frame.sequence) * params_.frame_period_ns;
    return frame.times.capture_ns;
}

void TrialRecorder::command(const CommandEvent& event) {
    // Kept in time order (stable: two presses at one time stamp keep their order).
    const auto at =
        std::upper_bound(pending_.begin(), pending_.end(), event,
                         [](const CommandEvent& a, const CommandEvent& b) { return a.time_ns < b.time_ns; });
    pending_.insert(at, event);
}

void TrialRecorder::observe(const CapturedFrame& frame, AidFrame& aid) {
    const std::int64_t t = frame_time(frame);
    Sample& s = history_[history_next_];
    s.time_ns = t;
    s.has_error = aid.has_error;
    if (aid.has_error) {
        s.translation_mm = aid.error.T_tool_goaltool.translation();
        s.rotation = Eigen::Quaterniond(aid.error.T_tool_goaltool.linear());
    }
    history_next_ = (history_next_ + 1) % history_.size();
    history_count_ = std::min(history_count_ + 1, history_.size());
    // After recording: a command stamped with this frame's own time counts this frame as before it.
    apply_due(t);
    aid.video_only = running_ && next_ < params_.schedule.size() && !params_.schedule[next_].aid;
}

void TrialRecorder::finish() { apply_due(std::numeric_limits<std::int64_t>::max()); }

void TrialRecorder::apply_due(std::int64_t up_to_ns) {
    std::size_t n = 0;
    while (n < pending_.size() && pending_[n].time_ns <= up_to_ns) apply(pending_[n++]);
    pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
}

void TrialRecorder::emit(TrialEvent::Kind kind, std::string message, const RecordedTrial* trial) {
    TrialEvent e;
    e.kind = kind;
    e.message = std::move(message);
    if (trial) e.trial = *trial;
    // The ring holds 64 unread events; the housekeeping thread reads it several times a second.
    (void)events_.try_push(std::move(e));
}

void TrialRecorder::apply(const CommandEvent& event) {
    const std::size_t total = params_.schedule.size();
    if (event.command == Command::kTrialStart) {
        if (next_ >= total) {
            emit(TrialEvent::Kind::kRefused,
                 "trial_start: all " + std::to_string(total) + " scheduled trials are recorded");
            return;
        }
        const bool restart = running_;
        running_ = true;
        start_ns_ = event.time_ns;
        emit(TrialEvent::Kind::kStarted, (restart ? "restarted " : "started ") + trial_name(params_.schedule[next_]) +
                                             ", " + std::to_string(next_ + 1) + " of " + std::to_string(total));
        return;
    }
    if (event.command != Command::kTrialDone) return;
    if (!running_) {
        emit(TrialEvent::Kind::kRefused, "trial_done: no trial running (trial_start first)");
        return;
    }
    const ScheduledTrial& scheduled = params_.schedule[next_];
    // The frames of the last average_s up to the press that had a pose and a goal.
    const auto window_ns = static_cast<std::int64_t>(std::llround(params_.average_s * 1e9));
    Eigen::Vector3d sum_mm = Eigen::Vector3d::Zero();
    Eigen::Vector4d sum_q = Eigen::Vector4d::Zero();
    Eigen::Vector4d first_q = Eigen::Vector4d::Zero();
    int frames = 0;
    for (std::size_t i = 0; i < history_count_; ++i) {
        const Sample& s = history_[(history_next_ + history_.size() - 1 - i) % history_.size()];
        if (s.time_ns > event.time_ns) continue;
        if (s.time_ns <= event.time_ns - window_ns) break;
        if (!s.has_error) continue;
        sum_mm += s.translation_mm;
        Eigen::Vector4d q = s.rotation.coeffs();
        // q and -q are one rotation: average them on one side.
        if (frames == 0)
            first_q = q;
        else if (q.dot(first_q) < 0.0)
            q = -q;
        sum_q += q;
        ++frames;
    }
    if (frames == 0) {
        char window[32];
        std::snprintf(window, sizeof window, "%g", params_.average_s);
        emit(TrialEvent::Kind::kRefused, "trial_done: " + trial_name(scheduled) +
                                             " not recorded: no pose error measured in the last " + window +
                                             " s (target not tracked, or no goal); trial_start runs it again");
        running_ = false;
        return;
    }
    RecordedTrial r;
    r.result.subject = scheduled.subject;
    r.result.trial = scheduled.trial;
    r.result.start_location = scheduled.start_location;
    r.result.aid = scheduled.aid;
    r.result.time_s = static_cast<double>(event.time_ns - start_ns_) * 1e-9;
    const Eigen::Vector3d mean_mm = sum_mm / frames;
    const Eigen::Quaterniond mean_q = Eigen::Quaterniond(Eigen::Vector4d(sum_q / frames)).normalized();
    r.result.position_error_cm = mean_mm.norm() / 10.0;
    r.result.orientation_error_deg = kRadToDeg * Eigen::AngleAxisd(mean_q).angle();
    r.translation_cm = mean_mm / 10.0;
    const PitchYawRoll pyr = pitch_yaw_roll_from_rotation(mean_q.toRotationMatrix());
    r.rotation_deg = PitchYawRoll{pyr.pitch * kRadToDeg, pyr.yaw * kRadToDeg, pyr.roll * kRadToDeg};
    r.frames_averaged = frames;
    char text[160];
    std::snprintf(text, sizeof text, ": %.2f s, position error %.3f cm, orientation error %.3f deg (%d frames)",
                  r.result.time_s, r.result.position_error_cm, r.result.orientation_error_deg, frames);
    emit(TrialEvent::Kind::kRecorded, "done " + trial_name(scheduled) + text, &r);
    running_ = false;
    ++next_;
}

}  // namespace teleaid
