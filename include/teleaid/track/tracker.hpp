// The vision system's state machine (paper §4.6), one object per vision thread:
//
//   state         on this frame                                next state
//   NOT_TRACKING  nothing searched, video passes through       ACQUIRE when tracking is switched on
//   ACQUIRE       whole image searched (Detector::detect)      TRACK if the target was found, else ACQUIRE
//   TRACK         each CCC refined from its last ray profile,  TRACK while ≥ 4 CCCs are found (4: degraded,
//                 moved by its predicted motion; where that    the fifth searched where the pose puts it);
//                 fails, searched in a window around the       < 4: the same frame is searched whole
//                 prediction; with 4 of 5 the pose goes on     (ACQUIRE), so acquiring costs no extra frame
//                 (degraded) from those
//   any           tracking switched off                        NOT_TRACKING
//
// Each CCC's image position is predicted by an α–β–γ filter (position, velocity, acceleration).
// TRACK first refines the CCC straight from where its edges were on the last frame (its
// RingProfile, CccExtractor::track), with no threshold and no components. Only where that fails
// is its window searched: the half-size grows with the ring's apparent size and the prediction's
// uncertainty, the threshold comes from the grey levels the ring had on the last frame (then the
// window's own). The pose is continuous across frames: of the planar pose's two minima the one
// nearer the previous pose is kept.
#pragma once

#include <array>
#include <cstdint>

#include "teleaid/track/tracker_params.hpp"
#include "teleaid/vision/blurred_ccc.hpp"
#include "teleaid/vision/detector.hpp"
#include "teleaid/vision/track_result.hpp"
#include "teleaid/vision/windowed_search.hpp"

namespace teleaid {

class Tracker {
public:
    Tracker(const CameraModel& camera, const TargetModel& target, const DetectorParams& detector,
            const TrackerParams& params);

    // Processes one frame taken at `capture_ns` (CLOCK_MONOTONIC). The result is owned by the
    // tracker and valid until the next call. Allocates nothing.
    const TrackResult& process(ImageView image, std::int64_t capture_ns);

    // Tracking on (ACQUIRE on the next frame) or off (NOT_TRACKING).
    void set_enabled(bool on);
    bool enabled() const { return enabled_; }
    // Forget the target: the next frame is a full ACQUIRE.
    void reset();
    // The operator's contrast controls.
    void set_threshold_params(const ThresholdParams& p);
    const DetectorParams& detector_params() const { return detector_.params(); }
    // The camera's exposure time, ms, where it is known (Source::exposure_ms()); < 0: unknown,
    // estimated from the streaks of the rings measured while they move.
    void set_exposure_ms(double ms) { exposure_ms_ = ms; }
    // The exposure as a fraction of the frame interval, as used for the last frame.
    double exposure_fraction() const { return exposure_fraction_; }

    TrackerState state() const { return state_; }
    const CameraModel& camera() const { return detector_.camera(); }
    const TargetModel& target() const { return detector_.target(); }

    // Counters since construction.
    struct Counters {
        std::uint64_t acquires = 0;             // full-image searches
        std::uint64_t tracked = 0;              // frames tracked with all five CCCs
        std::uint64_t degraded = 0;             // frames tracked with four
        std::uint64_t losses = 0;               // TRACK → ACQUIRE transitions
        std::uint64_t points_from_profile = 0;  // CCCs refined from their last ray profile
        std::uint64_t points_from_window = 0;   // CCCs searched for in their window
        std::uint64_t points_from_blur = 0;     // CCCs measured by point symmetry (smeared, blurred)
        double blur_path_us = 0.0;              // time spent in that path, all frames
        std::uint64_t too_fast = 0;             // TRACK frames whose pose was not shown (max_trusted_streak_px)
        std::uint64_t restarts = 0;             // TRACK frames kept by looking where the rings were
        std::uint64_t shifted = 0;              // ... where the rings found said the others were
    };
    const Counters& counters() const { return counters_; }

private:
    struct PointFilter {
        Eigen::Vector2d position = Eigen::Vector2d::Zero();      // px
        Eigen::Vector2d velocity = Eigen::Vector2d::Zero();      // px per second
        Eigen::Vector2d acceleration = Eigen::Vector2d::Zero();  // px per second²
        double residual_px = 0.0;                                // recent |measurement − prediction|
        double radius_px = 0.0;                                  // apparent outer radius
        double dark_level = 0.0, bright_level = 0.0;
        bool measured = false;  // seen on the last frame
        RingProfile profile;    // where its edges were when last measured (rays = 0: none)
        Eigen::Vector2d profile_centre_px = Eigen::Vector2d::Zero();  // its centre then
        Eigen::Matrix2d outer_form = Eigen::Matrix2d::Identity();     // sharp outer boundary, x ᵀ Q x = 1
        Ccc last;                                             // the last measurement (its ellipses give the size)
        Eigen::Vector2d streak_px = Eigen::Vector2d::Zero();  // last measured motion over the exposure
    };
    // A smeared or blurred CCC by point symmetry (vision/blurred_ccc.hpp), near `predicted`.
    // streak_px: the streak the meter's mask is drawn for; motion_px: the filter's motion in one
    // frame interval (zero: unknown).
    bool measure_blurred(ImageView image, PointFilter& f, int index, const Eigen::Vector2d& predicted,
                         const Eigen::Vector2d& streak_px, const Eigen::Vector2d& motion_px, double uncertainty_px,
                         Ccc& out);
    // One CCC of TRACK: from its profile, else by searching its window. motion_px: its expected
    // motion in one frame interval (the streak follows from it).
    // held: predicted is where the point was, its motion unknown (no profile, no expected streak).
    bool track_point(ImageView image, PointFilter& f, int index, const Eigen::Vector2d& predicted,
                     const Eigen::Vector2d& motion_px, double uncertainty_px, double radius_px, double dt, bool held,
                     Ccc& out);

    bool acquire(ImageView image, std::int64_t capture_ns);
    // The pose rests on rings smeared past max_trusted_streak_px (counted, reason set).
    // off_card_edges: measured with the card's edges kept out (TRACK), else the shorter limit.
    bool too_smeared(const std::array<Ccc, kTargetPoints>& cccs, unsigned mask, bool off_card_edges);
    bool track(ImageView image, std::int64_t capture_ns);
    // What one TRACK frame measured of the five.
    struct TrackedPoints {
        std::array<Eigen::Vector2d, kTargetPoints> predicted{};
        std::array<Eigen::Vector2d, kTargetPoints> points{};  // measured centres (mask)
        std::array<Ccc, kTargetPoints> found{};
        std::uint8_t mask = 0;
        int measured = 0;
    };
    // Where each point is looked for: where its filter predicts it, or where it was.
    enum class Hypothesis { kFilter, kHeld };
    // Each point at its hypothesis: measured from its profile, by symmetry or in its window.
    // shift_px moves every filter prediction (and its motion) by what the points found at the
    // predictions say the target moved less or more; tp.predicted stays the filter's.
    void measure_points(ImageView image, double dt, Hypothesis hypothesis, TrackedPoints& tp,
                        const Eigen::Vector2d& shift_px = Eigen::Vector2d::Zero());
    // Some point moved far enough last frame that its prediction and where it was differ.
    bool moving(double dt) const;
    // Two windows caught the same ring.
    bool two_points_merged(const TrackedPoints& tp) const;
    // Degraded (four measured): the fifth where the four's pose puts it, with the window's own threshold.
    void find_the_fifth(ImageView image, TrackedPoints& tp);
    // restart: the points were found where they were, not where predicted; the filters start again.
    void update_filters(const TrackedPoints& tp, double dt, bool restart);
    // How far from its prediction a point may be: its motion's half and twice its recent error.
    static double prediction_uncertainty_px(const PointFilter& f, double dt) {
        return 0.5 * (f.velocity * dt).norm() + 2.0 * f.residual_px + 2.0;
    }
    void start_tracking(const Detection& d, std::int64_t capture_ns);
    // Solves the pose from the points measured this frame; keeps the minimum nearest the previous pose.
    bool solve_tracked(int measured, const std::array<Eigen::Vector2d, kTargetPoints>& points, std::uint8_t mask);
    void mark_lost(std::int64_t capture_ns);

    TrackerParams params_;
    Detector detector_;
    WindowedSearch window_;
    CccExtractor profile_tracker_;
    BlurredRingMeter blur_meter_;
    // The exposure, for the expected streak: known (exposure_ms_ >= 0, from the camera), or
    // as a fraction of the frame interval estimated from the streaks measured (starting at
    // half, what a camera on auto exposure indoors runs at; the symmetry mask tolerates the error).
    double exposure_ms_ = -1.0;
    double exposure_fraction_ = 0.5;
    bool symmetric_points_ = false;  // this frame's pose rests on point-symmetry centres
    std::array<PointFilter, kTargetPoints> filters_{};
    Transform previous_pose_ = Transform::Identity();
    std::int64_t previous_ns_ = 0;
    std::int64_t lost_since_ns_ = 0;
    std::int64_t frames_since_found_ = 0;
    // The largest ring radius of the last frame found (px): for a few frames after a loss,
    // ACQUIRE tells the detector the target is not a far, small one (DetectHint).
    double last_ring_radius_px_ = 0.0;
    static constexpr std::int64_t kRecentFrames = 5;
    bool enabled_ = true;
    TrackerState state_ = TrackerState::kAcquire;
    TrackResult result_;
    Counters counters_;
};

}  // namespace teleaid
