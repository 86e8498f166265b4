#include "teleaid/track/tracker.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "teleaid/geometry/circle_projection.hpp"
#include "teleaid/vision/planar_pose.hpp"

namespace teleaid {
namespace {

using Clock = std::chrono::steady_clock;

double us_since(Clock::time_point t0) { return std::chrono::duration<double, std::micro>(Clock::now() - t0).count(); }

// The frame interval assumed when timestamps are missing or implausible (a 60 fps camera).
constexpr double kDefaultDt = 1.0 / 60.0;
// Streaks longer than this (px) go to the point-symmetry measurement first.
constexpr double kBlurPathStreakPx = 4.0;
// A ring measured at another size than its filter's is another CCC (perspective changes a
// ring's size by far less between two frames).
constexpr double kMinSizeRatio = 0.6, kMaxSizeRatio = 1.67;
// The residual's memory: recent |measurement − prediction| weighs 1 − kResidualMemory.
constexpr double kResidualMemory = 0.7;
// A point not seen this frame follows the pose, trusted to this many pixels at least.
constexpr double kUnseenResidualPx = 4.0;
// Measured across the card's edges (ACQUIRE: no pose to place them), a streak longer than this
// (px) pulls the corner rings' centres by half a pixel and the rotation past 1 degree.
constexpr double kMaxStreakAcrossCardEdgesPx = 20.0;
// Below this motion per frame (px) the filter's prediction is as good as where the point was.
constexpr double kHeldMinMotionPx = 6.0;
// The exposure assumed for the symmetry meter's mask where the camera does not give it (a
// fraction of the frame interval; auto exposure indoors runs near half).
constexpr double kUnknownExposureFraction = 0.5;
// The filter's predictions are moved to where the points found say the target is, past this (px).
constexpr double kMinShiftPx = 3.0;
// The window's margin for the fifth ring, where the pose of the four puts it.
constexpr double kFifthSearchMarginPx = 4.0;

// x ᵀ Q x = 1 of an ellipse.
Eigen::Matrix2d ellipse_form(const EllipseParams& e) {
    const double c = std::cos(e.angle), s = std::sin(e.angle);
    Eigen::Matrix2d R;
    R << c, -s, s, c;
    const Eigen::Vector2d inv2(1.0 / std::max(0.5, e.semi_major * e.semi_major),
                               1.0 / std::max(0.5, e.semi_minor * e.semi_minor));
    return R * inv2.asDiagonal() * R.transpose();
}

// The projected circle centre minus the darkness centroid of the ring's image (ideal px): the
// point-symmetry centre of a ring seen in perspective sits near that centroid.
Eigen::Vector2d ring_centre_offset(const CameraModel& cam, const TargetModel& target, const Transform& T, int i) {
    const Eigen::Vector3d& P = target.points_mm[static_cast<std::size_t>(i)];
    ProjectedCircle outer, inner;
    if (!project_circle(cam, T, P, target.ring_outer_radius_mm(), outer) ||
        !project_circle(cam, T, P, target.ring_inner_radius_mm(), inner) || !(outer.area_px2 > inner.area_px2))
        return Eigen::Vector2d::Zero();
    const Eigen::Vector3d Pc = T * P;
    const Eigen::Vector2d projected(cam.fx * Pc.x() / Pc.z() + cam.cx, cam.fy * Pc.y() / Pc.z() + cam.cy);
    const Eigen::Vector2d offset =
        projected - (outer.area_px2 * outer.centre_ideal_px - inner.area_px2 * inner.centre_ideal_px) /
                        (outer.area_px2 - inner.area_px2);
    return offset.allFinite() && offset.norm() < 5.0 ? offset : Eigen::Vector2d::Zero();
}

}  // namespace

Tracker::Tracker(const CameraModel& camera, const TargetModel& target, const DetectorParams& detector,
                 const TrackerParams& params)
    : params_(params), detector_(camera, target, detector), blur_meter_(200 * 200) {
    DetectorParams tracking = detector;
    tracking.ccc.rays = params.rays;
    tracking.ccc.ray_step_px = 0.5;
    window_.configure(static_cast<int>(std::ceil(2.0 * params.max_window_px)) + 2, tracking);
    profile_tracker_.configure(tracking.ccc);
}

void Tracker::set_enabled(bool on) {
    if (on == enabled_) return;
    enabled_ = on;
    state_ = on ? TrackerState::kAcquire : TrackerState::kNotTracking;
}

void Tracker::reset() {
    if (enabled_) state_ = TrackerState::kAcquire;
    // Forgotten: the next acquisition takes no motion from where the target was.
    for (PointFilter& f : filters_) {
        f.measured = false;
        f.velocity.setZero();
    }
}

void Tracker::set_threshold_params(const ThresholdParams& p) { detector_.set_threshold_params(p); }

void Tracker::mark_lost(std::int64_t capture_ns) {
    if (frames_since_found_ >= 0 && lost_since_ns_ == 0) lost_since_ns_ = capture_ns;
}

const TrackResult& Tracker::process(ImageView image, std::int64_t capture_ns) {
    const auto t0 = Clock::now();
    result_.found = false;
    result_.degraded = false;
    result_.points_valid = 0;
    result_.reason = "";
    result_.times = StageTimes{};
    if (!enabled_) {
        state_ = TrackerState::kNotTracking;
        result_.state = state_;
        result_.reason = "tracking is off";
    } else {
        if (state_ == TrackerState::kNotTracking) state_ = TrackerState::kAcquire;
        bool found = false;
        if (state_ == TrackerState::kTrack) {
            result_.state = TrackerState::kTrack;
            found = track(image, capture_ns);
            if (!found) {
                // Fewer than four CCCs: this same frame is searched whole, so a target that
                // jumped is found again without waiting for the next frame.
                ++counters_.losses;
                state_ = TrackerState::kAcquire;
            }
        }
        if (!found && state_ == TrackerState::kAcquire) {
            result_.state = TrackerState::kAcquire;
            found = acquire(image, capture_ns);
        }
        if (found) {
            state_ = TrackerState::kTrack;
            lost_since_ns_ = 0;
            frames_since_found_ = 0;
            last_ring_radius_px_ = *std::max_element(result_.ring_radius_px.begin(), result_.ring_radius_px.end());
        } else {
            mark_lost(capture_ns);
            ++frames_since_found_;
        }
    }
    result_.lost_since_ns = lost_since_ns_;
    result_.frames_since_found = frames_since_found_;
    previous_ns_ = capture_ns;
    result_.process_us = us_since(t0);
    return result_;
}

bool Tracker::acquire(ImageView image, std::int64_t capture_ns) {
    ++counters_.acquires;
    DetectHint hint;
    if (frames_since_found_ < kRecentFrames) hint.recent_ring_radius_px = last_ring_radius_px_;
    const Detection& d = detector_.detect(image, hint);
    result_.times = d.times;
    if (!d.found) {
        result_.reason = d.reason;
        return false;
    }
    // Found on the last frame too (TRACK lost it on this one): the motion since is known.
    const bool continuing = frames_since_found_ == 0 && previous_ns_ > 0;
    double dt = continuing ? static_cast<double>(capture_ns - previous_ns_) * 1e-9 : 0.0;
    if (!(dt > 0.0 && dt < 0.5)) dt = 0.0;
    std::array<Eigen::Vector2d, kTargetPoints> velocity{};
    for (int i = 0; i < kTargetPoints; ++i)
        velocity[i] = dt > 0.0 && filters_[i].measured ? Eigen::Vector2d((d.points_px[i] - filters_[i].position) / dt)
                                                       : Eigen::Vector2d::Zero();
    start_tracking(d, capture_ns);
    for (int i = 0; i < kTargetPoints; ++i) {
        PointFilter& f = filters_[i];
        f.velocity = velocity[i];
        if (f.streak_px.dot(f.velocity) < 0.0) f.streak_px = -f.streak_px;
        // A jump since the last frame: the next prediction is no better than that.
        if (dt > 0.0) f.residual_px = std::max(f.residual_px, 0.25 * (velocity[i] * dt).norm());
    }
    result_.found = true;
    result_.points_valid = 0x1f;
    result_.points_px = d.points_px;
    for (int i = 0; i < kTargetPoints; ++i) result_.ring_radius_px[i] = ring_radius_px(d.cccs[i]);
    result_.T_camera_target = d.pose.T_camera_target;
    result_.reprojection_rms_px = d.pose.rms_px;
    result_.ambiguity_ratio = d.pose.ambiguity_ratio();
    // ACQUIRE knows no pose, so not where the card's edges are.
    if (too_smeared(d.cccs, 0x1f, false)) result_.found = false;  // tracking starts, the pose is not shown
    return true;
}

bool Tracker::too_smeared(const std::array<Ccc, kTargetPoints>& cccs, unsigned mask, bool off_card_edges) {
    double streak_px = 0.0;
    for (int i = 0; i < kTargetPoints; ++i)
        if ((mask >> i & 1) && cccs[i].from_symmetry) streak_px = std::max(streak_px, cccs[i].streak_px.norm());
    const double limit_px = off_card_edges ? params_.max_trusted_streak_px
                                           : std::min(params_.max_trusted_streak_px, kMaxStreakAcrossCardEdgesPx);
    if (streak_px <= limit_px) return false;
    result_.reason = "moving too fast to measure (the rings are smeared too long)";
    ++counters_.too_fast;
    return true;
}

void Tracker::start_tracking(const Detection& d, std::int64_t) {
    for (int i = 0; i < kTargetPoints; ++i) {
        PointFilter& f = filters_[i];
        f.position = d.points_px[i];
        f.velocity.setZero();
        f.acceleration.setZero();
        f.residual_px = 2.0;  // unknown motion: start with a generous window
        f.radius_px = ring_radius_px(d.cccs[i]);
        f.dark_level = d.cccs[i].dark_level;
        f.bright_level = d.cccs[i].bright_level;
        f.measured = true;
        f.profile = d.cccs[i].profile;
        f.profile_centre_px = d.cccs[i].centre_px;
        f.outer_form = ellipse_form(d.cccs[i].outer);
        f.last = d.cccs[i];
        f.streak_px = d.cccs[i].streak_px;
    }
    previous_pose_ = d.pose.T_camera_target;
}

bool Tracker::track(ImageView image, std::int64_t capture_ns) {
    const auto t0 = Clock::now();
    double dt = previous_ns_ > 0 ? static_cast<double>(capture_ns - previous_ns_) * 1e-9 : kDefaultDt;
    if (!(dt > 0.0 && dt < 0.5)) dt = kDefaultDt;
    TrackedPoints tp;
    measure_points(image, dt, Hypothesis::kFilter, tp);
    // A whip slowing down: the filter's acceleration overshoots, the streak expected is too long
    // and the corner rings' masks too thin beside the card's edges. The points that were found
    // (the fifth, off the edges, often is) say by how much; the others are looked for again there.
    if (tp.measured > 0 && tp.measured < kTargetPoints - 1) {
        Eigen::Vector2d shift = Eigen::Vector2d::Zero();
        for (int i = 0; i < kTargetPoints; ++i)
            if (tp.mask >> i & 1) shift += (tp.points[i] - tp.predicted[i]) / tp.measured;
        if (shift.norm() > kMinShiftPx) {
            TrackedPoints shifted;
            measure_points(image, dt, Hypothesis::kFilter, shifted, shift);
            if (shifted.measured > tp.measured) tp = shifted;
            if (tp.measured >= kTargetPoints - 1) ++counters_.shifted;
        }
    }
    // A whip reverses within a frame or two, and the filter's prediction then overshoots by
    // the whole motion: before the frame is searched whole (which smeared frames cost ten
    // times a TRACK step), the points are looked for where they were, under the same checks.
    const bool restart = tp.measured < kTargetPoints - 1 && moving(dt);
    if (restart) {
        TrackedPoints held;
        measure_points(image, dt, Hypothesis::kHeld, held);
        if (held.measured > tp.measured) tp = held;
        if (tp.measured >= kTargetPoints - 1) ++counters_.restarts;
    }
    if (two_points_merged(tp)) {
        result_.reason = "two tracked CCCs merged";
        result_.times.ccc_us = us_since(t0);
        return false;
    }
    result_.times.ccc_us = us_since(t0);
    if (tp.measured < kTargetPoints - 1) {
        result_.reason = "fewer than four CCCs tracked";
        return false;
    }
    const auto t1 = Clock::now();
    symmetric_points_ = false;
    for (int i = 0; i < kTargetPoints; ++i)
        symmetric_points_ = symmetric_points_ || ((tp.mask >> i & 1) && tp.found[i].from_symmetry);
    if (!solve_tracked(tp.measured, tp.points, tp.mask)) {
        result_.times.pose_us = us_since(t1);
        return false;
    }
    if (tp.measured == kTargetPoints - 1) find_the_fifth(image, tp);
    result_.times.pose_us = us_since(t1);
    update_filters(tp, dt, restart);
    previous_pose_ = result_.T_camera_target;
    result_.found = true;
    // Held where they were, the rings were measured for no streak, so across the card's edges.
    if (too_smeared(tp.found, tp.mask, !restart)) result_.found = false;  // the track goes on, the pose is not shown
    result_.degraded = tp.measured < kTargetPoints;
    result_.points_valid = tp.mask;
    for (int i = 0; i < kTargetPoints; ++i)
        result_.points_px[i] = (tp.mask >> i & 1) ? tp.points[i] : filters_[i].position;
    ++(result_.degraded ? counters_.degraded : counters_.tracked);
    return true;
}

bool Tracker::moving(double dt) const {
    for (const PointFilter& f : filters_)
        if (f.measured && (f.velocity * dt).norm() > kHeldMinMotionPx) return true;
    return false;
}

void Tracker::measure_points(ImageView image, double dt, Hypothesis hypothesis, TrackedPoints& tp,
                             const Eigen::Vector2d& shift_px) {
    for (int i = 0; i < kTargetPoints; ++i) {
        PointFilter& f = filters_[i];
        const bool held = hypothesis == Hypothesis::kHeld;
        const Eigen::Vector2d motion = held ? Eigen::Vector2d::Zero() : Eigen::Vector2d(f.velocity * dt + shift_px);
        if (held)
            tp.predicted[i] = f.position;
        else
            tp.predicted[i] = f.position + f.velocity * dt + 0.5 * f.acceleration * dt * dt;
        const Eigen::Vector2d search_at = tp.predicted[i] + shift_px;
        const double radius = std::clamp(params_.window_scale * f.radius_px + prediction_uncertainty_px(f, dt),
                                         params_.min_window_px, params_.max_window_px);
        if (!(search_at.allFinite())) continue;
        Ccc c;
        // The profile is trusted to the filter's recent prediction error, not the window's margin.
        const double profile_uncertainty = 1.5 * f.residual_px + 1.0;
        if (!track_point(image, f, i, search_at, motion, held ? 0.0 : profile_uncertainty, radius, dt, held, c))
            continue;
        // A ring of a very different size is another CCC, not this one.
        const double r = ring_radius_px(c);
        if (f.radius_px > 0.0 && (r < kMinSizeRatio * f.radius_px || r > kMaxSizeRatio * f.radius_px)) continue;
        tp.found[i] = c;
        tp.points[i] = c.centre_px;
        tp.mask |= static_cast<std::uint8_t>(1u << i);
        ++tp.measured;
    }
}

bool Tracker::two_points_merged(const TrackedPoints& tp) const {
    for (int i = 0; i < kTargetPoints; ++i)
        for (int j = i + 1; j < kTargetPoints; ++j)
            if ((tp.mask >> i & 1) && (tp.mask >> j & 1) &&
                (tp.points[i] - tp.points[j]).norm() < 0.5 * (filters_[i].radius_px + filters_[j].radius_px))
                return true;
    return false;
}

void Tracker::find_the_fifth(ImageView image, TrackedPoints& tp) {
    const CameraModel& cam = detector_.camera();
    const TargetModel& target = detector_.target();
    int missing = 0;
    while (tp.mask >> missing & 1) ++missing;
    const Eigen::Vector2d expected = cam.project(result_.T_camera_target * target.points_mm[missing]);
    const double radius = std::clamp(params_.window_scale * filters_[missing].radius_px + kFifthSearchMarginPx,
                                     params_.min_window_px, params_.max_window_px);
    Ccc c;
    if (!expected.allFinite() || !window_.search(image, expected, radius, WindowLevels{}, cam, target, c)) return;
    std::array<Eigen::Vector2d, kTargetPoints> all = tp.points;
    all[missing] = c.centre_px;
    const Transform keep = result_.T_camera_target;
    const double keep_rms = result_.reprojection_rms_px;
    if (solve_tracked(kTargetPoints, all, 0x1f)) {
        tp.found[missing] = c;
        tp.points = all;
        tp.mask = 0x1f;
        tp.measured = kTargetPoints;
    } else {
        result_.T_camera_target = keep;
        result_.reprojection_rms_px = keep_rms;
    }
}

void Tracker::update_filters(const TrackedPoints& tp, double dt, bool restart) {
    const CameraModel& cam = detector_.camera();
    const TargetModel& target = detector_.target();
    // α–β–γ update of every measured point; the others follow the pose.
    for (int i = 0; i < kTargetPoints; ++i) {
        PointFilter& f = filters_[i];
        if (tp.mask >> i & 1) {
            const Ccc& found = tp.found[i];
            const Eigen::Vector2d innovation = tp.points[i] - tp.predicted[i];
            if (restart) {
                // The motion turned: the filter starts again from the last two positions, as
                // after an ACQUIRE that follows a found frame.
                f.velocity = f.measured ? Eigen::Vector2d((tp.points[i] - f.position) / dt) : Eigen::Vector2d::Zero();
                f.acceleration.setZero();
                f.position = tp.points[i];
                f.residual_px = std::max(f.residual_px, 0.25 * (f.velocity * dt).norm());
            } else {
                f.position = tp.predicted[i] + params_.alpha * innovation;
                f.velocity += (params_.beta / dt) * innovation + f.acceleration * dt;
                f.acceleration += (2.0 * params_.gamma / (dt * dt)) * innovation;
                f.residual_px = kResidualMemory * f.residual_px + (1.0 - kResidualMemory) * innovation.norm();
            }
            f.radius_px = ring_radius_px(found);
            f.dark_level = found.dark_level;
            f.bright_level = found.bright_level;
            f.measured = true;
            f.profile = found.profile;
            f.profile_centre_px = found.centre_px;
            if (!found.from_symmetry) {
                f.outer_form = ellipse_form(found.outer);
                f.last = found;
                f.streak_px.setZero();
            }
        } else {
            const Eigen::Vector2d was = f.position;
            f.position = cam.project(result_.T_camera_target * target.points_mm[i]);
            // It moves as the pose did (a ring lost at a whip's top speed is looked for ahead).
            f.velocity =
                restart || !f.position.allFinite() ? Eigen::Vector2d::Zero() : Eigen::Vector2d((f.position - was) / dt);
            f.acceleration.setZero();
            f.residual_px = std::max(f.residual_px, kUnseenResidualPx);
            f.measured = false;
            f.profile.rays = 0;
        }
        result_.ring_radius_px[i] = f.radius_px;
    }
}

bool Tracker::measure_blurred(ImageView image, PointFilter& f, int index, const Eigen::Vector2d& predicted,
                              const Eigen::Vector2d& streak_px, const Eigen::Vector2d& motion_px, double uncertainty_px,
                              Ccc& out) {
    if (!params_.symmetry_path) return false;
    const auto t0 = Clock::now();
    const CameraModel& cam = detector_.camera();
    const TargetModel& target = detector_.target();
    BlurredRingGuess guess;
    guess.centre_px = predicted;
    guess.outer_form = f.outer_form;
    guess.inner_over_outer = target.ring_inner_over_outer();
    guess.streak_px = streak_px;
    guess.uncertainty_px = uncertainty_px;
    guess.card_edge_count = card_edges_px(cam, target, previous_pose_, index, predicted, guess.card_edges);
    BlurredRing ring;
    const bool ok = blur_meter_.measure(image, guess, BlurredRingLimits{}, ring);
    counters_.blur_path_us += us_since(t0);
    if (!ok) return false;
    // The measured streak must be the motion predicted (direction and length), within the
    // prediction's uncertainty: a different streak is something else smeared by something else.
    if ((ring.streak_px - streak_px).norm() > 0.5 * streak_px.norm() + uncertainty_px + 3.0) return false;
    out = f.last;
    out.from_symmetry = true;
    out.streak_px = ring.streak_px;
    out.profile.rays = 0;
    // The symmetry centre is the darkness centroid of the ring's perspective image, not the
    // projected circle centre: move it by their offset under the last pose.
    const Eigen::Vector2d offset = ring_centre_offset(cam, target, previous_pose_, index);
    out.centre_px = ring.centre_px + offset;
    out.centroid_px = ring.centre_px;
    Eigen::Vector2d xy;
    if (!cam.normalized_from_pixel(out.centre_px, xy)) return false;
    out.centre_ideal_px = Eigen::Vector2d(cam.fx * xy.x() + cam.cx, cam.fy * xy.y() + cam.cy);
    out.outer.centre += out.centre_ideal_px - f.last.centre_ideal_px;
    out.inner.centre += out.centre_ideal_px - f.last.centre_ideal_px;
    out.bright_level = ring.background;
    out.dark_level = ring.background - ring.darkness;
    f.streak_px = ring.streak_px;
    // Where the camera does not say, its exposure follows from the streaks: their length along
    // the motion over the motion in one frame interval (an exponential mean, fast motion only,
    // where the length is well measured).
    const double motion = motion_px.norm();
    // (Not where the card's edges cut the mask: the streak measured is then short.)
    if (exposure_ms_ < 0.0 && motion > 12.0 && ring.pixels_left_out == 0) {
        const double along = std::abs(ring.streak_px.dot(motion_px / motion));
        exposure_fraction_ = std::clamp(0.8 * exposure_fraction_ + 0.2 * (along / motion), 0.05, 1.0);
    }
    ++counters_.points_from_blur;
    return true;
}

bool Tracker::track_point(ImageView image, PointFilter& f, int index, const Eigen::Vector2d& predicted,
                          const Eigen::Vector2d& motion, double uncertainty_px, double radius_px, double dt, bool held,
                          Ccc& out) {
    const CameraModel& cam = detector_.camera();
    const TargetModel& target = detector_.target();
    // The motion over the exposure the filter expects.
    if (exposure_ms_ >= 0.0 && dt > 0.0) exposure_fraction_ = std::clamp(1e-3 * exposure_ms_ / dt, 0.0, 1.0);
    // Held where it was, the motion is unknown (zero): the meter then follows the streak it measures.
    const Eigen::Vector2d streak = motion * exposure_fraction_;
    // Where the camera does not say, the meter's mask is drawn for at least half the frame's
    // motion: a mask shorter than the streak cuts its ends off, the streak measured comes out
    // short, and an estimate fed by it only shrinks (to a twentieth, on the fast sequence).
    const Eigen::Vector2d mask_streak =
        exposure_ms_ >= 0.0 ? streak : Eigen::Vector2d(motion * std::max(exposure_fraction_, kUnknownExposureFraction));
    const double blur_uncertainty = prediction_uncertainty_px(f, dt);
    // The exposure is a guess (half the frame; a camera with a shorter one pays for the
    // symmetry path where the fast paths would do): smeared rings must not reach the fast
    // paths, whose edges a smear biases.
    const bool smeared = std::max(streak.norm(), f.streak_px.norm()) > kBlurPathStreakPx;
    if (smeared && measure_blurred(image, f, index, predicted, mask_streak, motion, blur_uncertainty, out)) return true;
    if (params_.profile_tracking && !held && f.measured && f.profile.rays > 0 &&
        profile_tracker_.track(image, f.profile, predicted - f.profile_centre_px, uncertainty_px, cam, target, out) &&
        (out.centre_px - predicted).norm() <= radius_px) {
        ++counters_.points_from_profile;
        return true;
    }
    ++counters_.points_from_window;
    const WindowLevels levels{f.dark_level, f.bright_level};
    if (window_.search(image, predicted, radius_px, levels, cam, target, out) ||
        window_.search(image, predicted, radius_px, WindowLevels{}, cam, target, out))
        return true;
    return !smeared && measure_blurred(image, f, index, predicted, mask_streak, motion, blur_uncertainty, out);
}

bool Tracker::solve_tracked(int measured, const std::array<Eigen::Vector2d, kTargetPoints>& points, std::uint8_t mask) {
    const CameraModel& cam = detector_.camera();
    const TargetModel& target = detector_.target();
    const DetectorParams& dp = detector_.params();
    std::array<Eigen::Vector3d, kTargetPoints> model{};
    std::array<Eigen::Vector2d, kTargetPoints> image{};
    double mean_radius = 0.0;
    int n = 0;
    for (int i = 0; i < kTargetPoints; ++i)
        if (mask >> i & 1) {
            model[n] = target.points_mm[i];
            image[n] = points[i];
            mean_radius += filters_[i].radius_px / measured;
            ++n;
        }
    const std::span<const Eigen::Vector3d> m(model.data(), static_cast<std::size_t>(n));
    const std::span<const Eigen::Vector2d> p(image.data(), static_cast<std::size_t>(n));
    // Smeared rings' centres are good to a few tenths of a px where they are right at all: a
    // pose from them must fit as well as that (a wrong one from a bad streak fits worse).
    const double max_rms = symmetric_points_ ? 0.5 * dp.target.max_reprojection_rms_px
                                             : dp.target.max_reprojection_rms_px + 0.02 * mean_radius;

    // Warm start from the previous pose: Levenberg–Marquardt stays in the previous pose's basin,
    // which is what keeps the pose continuous.
    Transform T = previous_pose_;
    double rms = refine_pose(cam, m, p, T, dp.pose.max_iterations);
    double ambiguity = result_.ambiguity_ratio;  // carried: the pose this one descends from
    if (!(rms <= max_rms) || !(T.translation().z() > 0.0)) {
        // Lost the basin (fast motion): both minima from scratch, the one nearer the previous pose.
        PlanarPose pose;
        if (!estimate_planar_pose(cam, m, p, dp.pose, pose)) {
            result_.reason = "tracked points have no pose";
            return false;
        }
        T = pose.T_camera_target;
        rms = pose.rms_px;
        ambiguity = pose.ambiguity_ratio();
        if (pose.distinct_minima && pose.alternative_rms_px <= max_rms &&
            rotation_angle_between(pose.alternative.linear(), previous_pose_.linear()) <
                rotation_angle_between(T.linear(), previous_pose_.linear())) {
            T = pose.alternative;
            rms = pose.alternative_rms_px;
            ambiguity = pose.alternative_rms_px > 0.0 ? pose.rms_px / pose.alternative_rms_px : 1e9;
        }
    }
    if (!(rms <= max_rms)) {
        result_.reason = "tracked points do not fit the target";
        return false;
    }
    if (!faces_the_camera(T)) {
        result_.reason = "tracked pose faces away";
        return false;
    }
    result_.T_camera_target = T;
    result_.reprojection_rms_px = rms;
    result_.ambiguity_ratio = ambiguity;
    return true;
}

}  // namespace teleaid
