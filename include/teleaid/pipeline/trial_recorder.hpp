// Trial mode on the vision thread (paper §6.3): the panel's trial_start and trial_done, the aid
// shown or hidden as the schedule says, and each trial's time and final pose error as the vision
// system measured it. No files: finished trials come out of poll() for the housekeeping thread to
// append to the CSV (app/cmd_run_trials.hpp).
//
// Everything is on one clock, so the result does not depend on when a command reaches the vision
// thread: a command takes effect at its own time stamp, at the first frame taken at or after it
// (frames before it that were already processed stay in a short history, so "done" averages the
// frames of the last average_s before the press even when the press arrives a frame late).
//   kCapture:   frames at their capture_ns, commands at their time_ns (CLOCK_MONOTONIC; `run`);
//   kRecording: frame k at k × frame_period_ns, commands' time_ns counted from frame 0 (a
//               replay's scripted buttons, at any replay speed).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "teleaid/display/aid_frame.hpp"
#include "teleaid/image/frame.hpp"
#include "teleaid/input/command.hpp"
#include "teleaid/pipeline/spsc_ring.hpp"
#include "teleaid/trials/trials.hpp"

namespace teleaid {

struct TrialRecorderParams {
    enum class Clock { kCapture, kRecording };
    std::vector<ScheduledTrial> schedule;  // one subject's trials, in the order they are run
    std::size_t next = 0;                  // index of the first trial still to run (resuming)
    double average_s = 0.5;
    Clock clock = Clock::kCapture;
    std::int64_t frame_period_ns = 0;  // kRecording
};

// One finished trial: the CSV's seven columns and the components behind them.
struct RecordedTrial {
    TrialResult result;
    Eigen::Vector3d translation_cm = Eigen::Vector3d::Zero();  // the mean error's translation (tool frame)
    PitchYawRoll rotation_deg;                                 // the mean error rotation's angles
    int frames_averaged = 0;                                   // frames with a pose in the window
};

// The CSV's further columns after kTrialCsvHeader's seven.
inline constexpr std::string_view kTrialCsvExtraHeader = "x_cm,y_cm,z_cm,pitch_deg,yaw_deg,roll_deg,frames_averaged";
std::string recorded_trial_csv_line(const RecordedTrial& t);  // without the newline

// What a trial command did, for the log and, for kRecorded, the CSV.
struct TrialEvent {
    enum class Kind : std::uint8_t { kStarted, kRecorded, kRefused };
    Kind kind = Kind::kRefused;
    RecordedTrial trial;
    std::string message;
};

class TrialRecorder {
public:
    explicit TrialRecorder(TrialRecorderParams params);

    // Vision thread. A trial command, taking effect at its time stamp.
    void command(const CommandEvent& event);
    // Vision thread, after the vision step: records the frame's pose error, applies the commands
    // that are due, and hides the aid (aid.video_only) while a trial without it runs.
    void observe(const CapturedFrame& frame, AidFrame& aid);
    // Vision thread (or after it has stopped): the stream ended; commands still waiting are
    // applied to the frames seen.
    void finish();

    // One other thread: what the commands did, in order. False when there is nothing.
    bool poll(TrialEvent& out) { return events_.try_pop(out); }

    bool running() const { return running_; }
    std::size_t next_index() const { return next_; }

private:
    struct Sample {
        std::int64_t time_ns = 0;
        bool has_error = false;
        Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();
        Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();
    };
    std::int64_t frame_time(const CapturedFrame& frame) const;
    void apply_due(std::int64_t up_to_ns);
    void apply(const CommandEvent& event);
    void emit(TrialEvent::Kind kind, std::string message, const RecordedTrial* trial = nullptr);

    TrialRecorderParams params_;
    std::vector<Sample> history_;  // a ring of the newest frames
    std::size_t history_next_ = 0;
    std::size_t history_count_ = 0;
    std::vector<CommandEvent> pending_;  // in time order
    SpscRing<TrialEvent> events_;
    std::size_t next_ = 0;
    bool running_ = false;
    std::int64_t start_ns_ = 0;
};

}  // namespace teleaid
