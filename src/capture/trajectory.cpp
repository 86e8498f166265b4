// The synthetic camera's scripted motions (trajectory.hpp). A pass of a trajectory is a list of
// pieces, each a motion over a number of frames; a piece's pose is a closed-form function of
// the frame coordinate inside it, so any frame can be computed on its own.
#include "teleaid/capture/trajectory.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

namespace teleaid {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

// Pieces of a pass (a tour has all of them; the other trajectories one each).
enum class Piece { approach, hold_goal, retreat, sweep, exit, occluder, still };

struct PieceSpan {
    Piece piece;
    std::int64_t frames;
};

constexpr std::int64_t kSweepFrames = 240;  // per frame, not per second: px/frame is what matters
constexpr double kApproachS = 4.0;
constexpr double kHoldGoalS = 1.0;
constexpr double kRetreatS = 1.0;
constexpr double kExitS = 3.0;
constexpr double kOccluderS = 3.5;
constexpr double kStillS = 1.0;

std::int64_t frames_of(double seconds, double fps) {
    return std::max<std::int64_t>(1, std::llround(seconds * fps));
}

// The pieces of one pass; returns how many.
int pass_pieces(TrajectoryKind kind, double fps, std::array<PieceSpan, 7>& out) {
    switch (kind) {
        case TrajectoryKind::approach: out[0] = {Piece::approach, frames_of(kApproachS, fps)}; return 1;
        case TrajectoryKind::sweep: out[0] = {Piece::sweep, kSweepFrames}; return 1;
        case TrajectoryKind::exit: out[0] = {Piece::exit, frames_of(kExitS, fps)}; return 1;
        case TrajectoryKind::occluder: out[0] = {Piece::occluder, frames_of(kOccluderS, fps)}; return 1;
        case TrajectoryKind::still: out[0] = {Piece::still, frames_of(kStillS, fps)}; return 1;
        case TrajectoryKind::tour:
            out = {PieceSpan{Piece::approach, frames_of(kApproachS, fps)},
                   PieceSpan{Piece::hold_goal, frames_of(kHoldGoalS, fps)},
                   PieceSpan{Piece::retreat, frames_of(kRetreatS, fps)},
                   PieceSpan{Piece::sweep, kSweepFrames},
                   PieceSpan{Piece::exit, frames_of(kExitS, fps)},
                   PieceSpan{Piece::occluder, frames_of(kOccluderS, fps)},
                   PieceSpan{Piece::still, frames_of(kStillS, fps)}};
            return 7;
    }
    return 0;
}

// Where frame coordinate f of the whole trajectory falls: the piece and f inside it.
struct Located {
    Piece piece;
    double f;
    double frames;  // the piece's length
};

Located locate(TrajectoryKind kind, double f, double fps) {
    std::array<PieceSpan, 7> pieces{};
    const int n = pass_pieces(kind, fps, pieces);
    std::int64_t period = 0;
    for (int i = 0; i < n; ++i) period += pieces[static_cast<std::size_t>(i)].frames;
    const auto P = static_cast<double>(period);
    if (kind == TrajectoryKind::approach || kind == TrajectoryKind::still) {
        // One pass, then hold (approach: at the goal, with a tremor).
        if (f < 0.0) f = 0.0;
        if (f >= P) {
            if (kind == TrajectoryKind::approach) return {Piece::hold_goal, f - P, kHoldGoalS * fps};
            return {Piece::still, P, P};
        }
    } else {
        f = std::fmod(f, P);
        if (f < 0.0) f += P;
    }
    double start = 0.0;
    for (int i = 0; i < n; ++i) {
        const auto len = static_cast<double>(pieces[static_cast<std::size_t>(i)].frames);
        if (f < start + len || i == n - 1) return {pieces[static_cast<std::size_t>(i)].piece, f - start, len};
        start += len;
    }
    return {pieces[0].piece, 0.0, static_cast<double>(pieces[0].frames)};
}

Transform pose(double x, double y, double z, double pitch_deg, double yaw_deg, double roll_deg) {
    return make_transform(rotation_from_pitch_yaw_roll({pitch_deg * kDeg, yaw_deg * kDeg, roll_deg * kDeg}),
                          Eigen::Vector3d(x, y, z));
}

// Minimum-jerk S-curve 0 → 1 (zero velocity and acceleration at both ends).
double s_curve(double u) {
    u = std::clamp(u, 0.0, 1.0);
    return u * u * u * (10.0 + u * (-15.0 + 6.0 * u));
}

Transform interpolate(const Transform& a, const Transform& b, double u) {
    const Eigen::Quaterniond qa(a.linear()), qb(b.linear());
    const Eigen::Vector3d t = (1.0 - u) * a.translation() + u * b.translation();
    return make_transform(qa.slerp(u, qb).toRotationMatrix(), t);
}

// The pose moved sideways so that its origin's image moves by (du, dv) px (at the pose's depth).
Transform shifted_px(const Transform& base, const CameraModel& cam, double du, double dv) {
    Transform T = base;
    const double z = base.translation().z();
    T.translation() += Eigen::Vector3d(du * z / cam.fx, dv * z / cam.fy, 0.0);
    return T;
}

// A value that goes a → b on an S-curve between times t0 and t1 (constant outside).
double ramp(double t, double t0, double t1, double a, double b) {
    return a + (b - a) * s_curve((t - t0) / (t1 - t0));
}

// The sweep's phase: angular rate rising linearly from w_min to w_max over the first half of the
// piece and falling back over the second, with w_min chosen so that the pass ends where it began
// (a whole number of periods).
struct SweepShape {
    double amp_u_px = 160.0;
    double amp_v_px = 40.0;  // at half the horizontal rate
    double peak_speed_px = 55.0;
    double w_max = 0.0, w_min = 0.0;
    SweepShape() {
        // |d(u, v)/df| <= w * sqrt(A² + B²/4): the peak speed bounds w_max.
        w_max = peak_speed_px / std::sqrt(amp_u_px * amp_u_px + 0.25 * amp_v_px * amp_v_px);
        const double N = static_cast<double>(kSweepFrames);
        // Total phase N (w_min + w_max) / 2 = 2π k, with the vertical (half rate) also closing.
        const double k = std::floor(N * (0.03 + w_max) / (4.0 * std::numbers::pi));
        w_min = 4.0 * std::numbers::pi * k / N - w_max;
    }
    double phase(double f) const {
        const double N = static_cast<double>(kSweepFrames);
        auto rising = [&](double g) { return w_min * g + (w_max - w_min) * g * g / N; };
        f = std::clamp(f, 0.0, N);
        if (f <= 0.5 * N) return rising(f);
        return 2.0 * rising(0.5 * N) - rising(N - f);
    }
};

}  // namespace

std::optional<TrajectoryKind> trajectory_from_name(std::string_view name) {
    for (const TrajectoryKind k : {TrajectoryKind::approach, TrajectoryKind::sweep, TrajectoryKind::exit,
                                   TrajectoryKind::occluder, TrajectoryKind::tour, TrajectoryKind::still})
        if (name == trajectory_name(k)) return k;
    return std::nullopt;
}

const char* trajectory_name(TrajectoryKind kind) {
    switch (kind) {
        case TrajectoryKind::approach: return "approach";
        case TrajectoryKind::sweep: return "sweep";
        case TrajectoryKind::exit: return "exit";
        case TrajectoryKind::occluder: return "occluder";
        case TrajectoryKind::tour: return "tour";
        case TrajectoryKind::still: return "still";
    }
    return "?";
}

Transform Trajectory::goal_pose() { return pose(12.0, -6.0, 280.0, 5.0, 8.0, -4.0); }
Transform Trajectory::home_pose() { return pose(0.0, 0.0, 450.0, 8.0, -10.0, 3.0); }

Trajectory::Trajectory(TrajectoryKind kind, const CameraModel& camera, const TargetModel& target,
                       TrajectoryOptions options)
    : kind_(kind), camera_(camera), target_(target), options_(options) {}

std::int64_t Trajectory::period_frames(double fps) const {
    std::array<PieceSpan, 7> pieces{};
    const int n = pass_pieces(kind_, fps, pieces);
    std::int64_t period = 0;
    for (int i = 0; i < n; ++i) period += pieces[static_cast<std::size_t>(i)].frames;
    return period;
}

namespace {

Transform piece_pose(Piece piece, double f, double frames, double fps, const CameraModel& cam) {
    const double t = f / fps;
    const Transform home = Trajectory::home_pose();
    switch (piece) {
        case Piece::approach: {
            const Transform start = pose(140.0, 70.0, 900.0, -15.0, 25.0, 20.0);
            return interpolate(start, Trajectory::goal_pose(), s_curve(f / frames));
        }
        case Piece::hold_goal: {
            // A hand holding still: a few tenths of a millimetre and a few hundredths of a degree.
            const Transform g = Trajectory::goal_pose();
            const double w = 2.0 * std::numbers::pi * t;
            const Eigen::Vector3d dt(0.3 * std::sin(1.3 * w), 0.2 * std::sin(0.7 * w + 1.0), 0.25 * std::sin(0.9 * w));
            const Eigen::Matrix3d dR = rotation_from_pitch_yaw_roll(
                {0.04 * kDeg * std::sin(1.1 * w), 0.03 * kDeg * std::sin(0.6 * w + 2.0), 0.0});
            return make_transform(g.linear() * dR, g.translation() + dt);
        }
        case Piece::retreat: return interpolate(Trajectory::goal_pose(), home, s_curve(f / frames));
        case Piece::sweep: {
            static const SweepShape shape;
            const double phi = shape.phase(f);
            return shifted_px(home, cam, shape.amp_u_px * std::sin(phi), shape.amp_v_px * std::sin(0.5 * phi));
        }
        case Piece::exit: {
            // Out to the right until the whole card is beyond the edge, a pause, back.
            double du = 0.0;
            if (t < 1.0) du = ramp(t, 0.0, 1.0, 0.0, 560.0);
            else if (t < 1.8) du = 560.0;
            else du = ramp(t, 1.8, 2.8, 560.0, 0.0);
            return shifted_px(home, cam, du, 0.0);
        }
        case Piece::occluder:
        case Piece::still: return home;
    }
    return home;
}

ImageOccluder piece_occluder(Piece piece, double f, double fps, const CameraModel& cam, const TargetModel& target) {
    ImageOccluder oc;
    if (piece != Piece::occluder) return oc;
    const double t = f / fps;
    // A vertical dark bar from the top edge down past the card's lower row, entering from the
    // left, stopping over P5 for 0.8 s, leaving to the right.
    oc.half_width_px = 22.0;
    oc.half_length_px = 290.0;
    oc.angle = 0.5 * std::numbers::pi;
    oc.v_px = 60.0;
    oc.reflectance = 0.12;
    const double u5 = cam.project(Trajectory::home_pose() * target.points_mm[4]).x();
    const double u_in = -2.0 * oc.half_width_px, u_out = cam.width + 2.0 * oc.half_width_px;
    if (t < 1.2) oc.u_px = ramp(t, 0.0, 1.2, u_in, u5);
    else if (t < 2.0) oc.u_px = u5;
    else oc.u_px = ramp(t, 2.0, 3.2, u5, u_out);
    return oc;
}

}  // namespace

Transform Trajectory::pose_at(double frame, double fps) const {
    const Located at = locate(kind_, frame, fps);
    return piece_pose(at.piece, at.f, at.frames, fps, camera_);
}

ImageOccluder Trajectory::occluder_at(double frame, double fps) const {
    const Located at = locate(kind_, frame, fps);
    return piece_occluder(at.piece, at.f, fps, camera_, target_);
}

SceneParams Trajectory::scene(std::int64_t frame_index, double fps) const {
    const Located at = locate(kind_, static_cast<double>(frame_index), fps);
    SceneParams s;
    s.T_camera_target = piece_pose(at.piece, at.f, at.frames, fps, camera_);
    s.occluder = piece_occluder(at.piece, at.f, fps, camera_, target_);

    // Motion blur: the image motion of the target's centre over the exposure, sampled inside
    // the same piece (a cut between pieces is not motion).
    const double half_exposure_frames = 0.5 * options_.exposure_ms * 1e-3 * fps;
    if (half_exposure_frames > 0.0) {
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (const auto& p : target_.points_mm) centre += p;
        centre /= static_cast<double>(kTargetPoints);
        const double fa = std::max(0.0, at.f - half_exposure_frames);
        const double fb = at.piece == Piece::hold_goal ? at.f + half_exposure_frames
                                                       : std::min(at.frames, at.f + half_exposure_frames);
        const Eigen::Vector3d a = piece_pose(at.piece, fa, at.frames, fps, camera_) * centre;
        const Eigen::Vector3d b = piece_pose(at.piece, fb, at.frames, fps, camera_) * centre;
        if (a.z() > 0.0 && b.z() > 0.0) {
            const Eigen::Vector2d d = camera_.project(b) - camera_.project(a);
            s.motion_blur_px[0] = d.x();
            s.motion_blur_px[1] = d.y();
        }
    }
    s.noise_sigma = options_.noise_sigma;
    s.blur_sigma_px = options_.blur_sigma_px;
    s.shading = 0.12;
    s.shading_dir = 0.6;
    s.supersample = options_.supersample;
    // A fresh noise pattern per frame, the same for the same frame.
    s.seed = options_.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(frame_index) + 1;
    return s;
}

}  // namespace teleaid
