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
enum class Piece { approach, hold_goal, retreat, sweep, exit, occluder, still, fast, whips, edges, long_approach };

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
// Issue 11's sequences, per frame (px/frame is what matters).
constexpr std::int64_t kFastFrames = 300;
constexpr std::int64_t kWhipFrames = 150;
constexpr std::int64_t kEdgeFrames = 150;
constexpr std::int64_t kLongApproachFrames = 180;
constexpr double kDimLight = 0.4;

std::int64_t frames_of(double seconds, double fps) { return std::max<std::int64_t>(1, std::llround(seconds * fps)); }

// The pieces of one pass; returns how many.
int pass_pieces(TrajectoryKind kind, double fps, std::array<PieceSpan, 7>& out) {
    switch (kind) {
        case TrajectoryKind::approach: out[0] = {Piece::approach, frames_of(kApproachS, fps)}; return 1;
        case TrajectoryKind::sweep: out[0] = {Piece::sweep, kSweepFrames}; return 1;
        case TrajectoryKind::exit: out[0] = {Piece::exit, frames_of(kExitS, fps)}; return 1;
        case TrajectoryKind::occluder: out[0] = {Piece::occluder, frames_of(kOccluderS, fps)}; return 1;
        case TrajectoryKind::still: out[0] = {Piece::still, frames_of(kStillS, fps)}; return 1;
        case TrajectoryKind::fast: out[0] = {Piece::fast, kFastFrames}; return 1;
        case TrajectoryKind::hard:
            out[0] = {Piece::whips, kWhipFrames};
            out[1] = {Piece::edges, kEdgeFrames};
            out[2] = {Piece::long_approach, kLongApproachFrames};
            return 3;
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
double ramp(double t, double t0, double t1, double a, double b) { return a + (b - a) * s_curve((t - t0) / (t1 - t0)); }

// The sweep's phase: angular rate rising linearly from w_min to w_max over the first half of the
// piece and falling back over the second, with w_min chosen so that the pass ends where it began
// (a whole number of periods).
struct SweepShape {
    double amp_u_px = 160.0;
    double amp_v_px = 40.0;  // at half the horizontal rate
    double peak_speed_px = 55.0;
    std::int64_t frames = kSweepFrames;
    double w_max = 0.0, w_min = 0.0;
    SweepShape(double amp_u = 160.0, double amp_v = 40.0, double peak = 55.0, std::int64_t n = kSweepFrames)
        : amp_u_px(amp_u), amp_v_px(amp_v), peak_speed_px(peak), frames(n) {
        // |d(u, v)/df| <= w * sqrt(A² + B²/4): the peak speed bounds w_max.
        w_max = peak_speed_px / std::sqrt(amp_u_px * amp_u_px + 0.25 * amp_v_px * amp_v_px);
        const double N = static_cast<double>(frames);
        // Total phase N (w_min + w_max) / 2 = 2π k, with the vertical (half rate) also closing.
        const double k = std::floor(N * (0.03 + w_max) / (4.0 * std::numbers::pi));
        w_min = 4.0 * std::numbers::pi * k / N - w_max;
    }
    double phase(double f) const {
        const double N = static_cast<double>(frames);
        auto rising = [&](double g) { return w_min * g + (w_max - w_min) * g * g / N; };
        f = std::clamp(f, 0.0, N);
        if (f <= 0.5 * N) return rising(f);
        return 2.0 * rising(0.5 * N) - rising(N - f);
    }
};

}  // namespace

std::optional<TrajectoryKind> trajectory_from_name(std::string_view name) {
    for (const TrajectoryKind k :
         {TrajectoryKind::approach, TrajectoryKind::sweep, TrajectoryKind::exit, TrajectoryKind::occluder,
          TrajectoryKind::tour, TrajectoryKind::still, TrajectoryKind::fast, TrajectoryKind::hard})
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
        case TrajectoryKind::fast: return "fast";
        case TrajectoryKind::hard: return "hard";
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
            if (t < 1.0)
                du = ramp(t, 0.0, 1.0, 0.0, 560.0);
            else if (t < 1.8)
                du = 560.0;
            else
                du = ramp(t, 1.8, 2.8, 560.0, 0.0);
            return shifted_px(home, cam, du, 0.0);
        }
        case Piece::fast: {
            // Sweeps rising to 60 px/frame (the points' image speed, rotation included) and back,
            // with a slow rock of the card (pitch, yaw a few degrees) on top.
            static const SweepShape shape(150.0, 50.0, 57.0, kFastFrames);
            const double phi = shape.phase(f);
            const double g = 2.0 * std::numbers::pi * f / static_cast<double>(kFastFrames);
            Transform T = shifted_px(home, cam, shape.amp_u_px * std::sin(phi), shape.amp_v_px * std::sin(0.5 * phi));
            T.linear() =
                T.linear() * rotation_from_pitch_yaw_roll(
                                 {4.0 * kDeg * std::sin(g), 5.0 * kDeg * std::sin(2.0 * g), 3.0 * kDeg * std::sin(g)});
            return T;
        }
        case Piece::whips: {
            // Out to the left slowly, then whips between −140 and +140 px: minimum-jerk moves of
            // 280 px in n frames, peak 1.875 × 280 / n px/frame (n = 9, 7, 5.3: 58, 75, 99),
            // 10 frames' rest between them, and slowly back.
            constexpr double kAmp = 140.0, kRest = 10.0, kSlow = 20.0;
            constexpr std::array<double, 3> kLen{9.0, 7.0, 5.3};
            const double N = static_cast<double>(kWhipFrames);
            if (f < kSlow) return shifted_px(home, cam, -kAmp * s_curve(f / kSlow), 0.0);
            if (f >= N - kSlow) return shifted_px(home, cam, -kAmp * (1.0 - s_curve((f - (N - kSlow)) / kSlow)), 0.0);
            double start = kSlow, at = -kAmp;
            for (double len : kLen)
                for (int k = 0; k < 2; ++k) {
                    start += kRest;
                    const double to = -at;
                    if (f < start) return shifted_px(home, cam, at, 0.0);
                    if (f < start + len) return shifted_px(home, cam, at + (to - at) * s_curve((f - start) / len), 0.0);
                    start += len;
                    at = to;
                }
            return shifted_px(home, cam, at, 0.0);
        }
        case Piece::edges: {
            // Partial exits: 300 px right (the right-hand rings leave the image), back, 300 px
            // left, back; about 12.6 px/frame at most.
            const double u = f / static_cast<double>(kEdgeFrames);
            const double du = u < 0.5 ? 300.0 * std::sin(2.0 * std::numbers::pi * u)
                                      : -300.0 * std::sin(2.0 * std::numbers::pi * (u - 0.5));
            return shifted_px(home, cam, du, 0.0);
        }
        case Piece::long_approach: {
            // 1.5 m to 0.2 m on an S-curve, off-axis and turning, then back to the home pose.
            const Transform far = pose(-60.0, 40.0, 1500.0, -12.0, 20.0, 10.0);
            const Transform near = pose(4.0, -3.0, 200.0, 6.0, -8.0, -5.0);
            const double N = static_cast<double>(kLongApproachFrames);
            const double inn = 0.15 * N, out = 0.75 * N;
            if (f < inn) return interpolate(home, far, s_curve(f / inn));
            if (f < out) return interpolate(far, near, s_curve((f - inn) / (out - inn)));
            return interpolate(near, home, s_curve((f - out) / (N - out)));
        }
        case Piece::occluder:
        case Piece::still: return home;
    }
    return home;
}

// Light on the card as a fraction of full.
double piece_light(Piece piece) { return piece == Piece::edges || piece == Piece::long_approach ? kDimLight : 1.0; }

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
    if (t < 1.2)
        oc.u_px = ramp(t, 0.0, 1.2, u_in, u5);
    else if (t < 2.0)
        oc.u_px = u5;
    else
        oc.u_px = ramp(t, 2.0, 3.2, u5, u_out);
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
    const double half_exposure_frames = 0.5 * exposure_frames(fps);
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
    s.white_level = s.black_level + piece_light(at.piece) * (s.white_level - s.black_level);
    s.noise_sigma = options_.noise_sigma;
    s.blur_sigma_px = options_.blur_sigma_px;
    s.shading = 0.12;
    s.shading_dir = 0.6;
    s.supersample = options_.supersample;
    // A fresh noise pattern per frame, the same for the same frame.
    s.seed = options_.seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(frame_index) + 1;
    return s;
}

double Trajectory::exposure_frames(double fps) const {
    const double ms = options_.exposure_ms < 0.0 ? options_.exposure_fraction * 1e3 / fps : options_.exposure_ms;
    return std::max(0.0, ms * 1e-3 * fps);
}

int Trajectory::exposure_parts(std::int64_t frame_index, double fps,
                               std::array<SceneParams, kMaxExposureParts>& parts) const {
    const SceneParams mid = scene(frame_index, fps);
    parts[0] = mid;
    const double e = exposure_frames(fps);
    if (!(e > 0.0)) return 1;
    const Located at = locate(kind_, static_cast<double>(frame_index), fps);
    const double fa = std::max(0.0, at.f - 0.5 * e);
    const double fb = at.piece == Piece::hold_goal ? at.f + 0.5 * e : std::min(at.frames, at.f + 0.5 * e);
    if (!(fb > fa)) return 1;
    // How far the motion is from one uniform shift at constant speed: the points' paths against
    // the centre's straight one, at the ends and the middle.
    auto points_at = [&](double f) {
        const Transform T = piece_pose(at.piece, f, at.frames, fps, camera_);
        std::array<Eigen::Vector2d, kTargetPoints + 1> p{};
        Eigen::Vector3d centre = Eigen::Vector3d::Zero();
        for (int i = 0; i < kTargetPoints; ++i) {
            const Eigen::Vector3d Q = T * target_.points_mm[static_cast<std::size_t>(i)];
            centre += Q / kTargetPoints;
            p[static_cast<std::size_t>(i)] = Q.z() > 0.0 ? camera_.project(Q) : Eigen::Vector2d(0.0, 0.0);
        }
        p[kTargetPoints] = camera_.project(centre);
        return p;
    };
    const auto pa = points_at(fa), pb = points_at(fb), pm = points_at(0.5 * (fa + fb));
    double deviation = 0.0;
    for (int i = 0; i <= kTargetPoints; ++i) {
        const auto k = static_cast<std::size_t>(i);
        deviation = std::max(deviation, ((pb[k] - pa[k]) - (pb[kTargetPoints] - pa[kTargetPoints])).norm());
        // Off the chord at mid-exposure: a curved path or a changing speed.
        deviation = std::max(deviation, (pm[k] - 0.5 * (pa[k] + pb[k])).norm() * 4.0);
    }
    const int n = std::clamp(static_cast<int>(std::ceil(deviation / 0.25)), 1, kMaxExposureParts);
    if (n == 1) return 1;
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();
    for (const auto& p : target_.points_mm) centre += p / kTargetPoints;
    for (int k = 0; k < n; ++k) {
        SceneParams& s = parts[static_cast<std::size_t>(k)];
        s = mid;
        const double f0 = fa + (fb - fa) * k / n, f1 = fa + (fb - fa) * (k + 1) / n;
        s.T_camera_target = piece_pose(at.piece, 0.5 * (f0 + f1), at.frames, fps, camera_);
        const Eigen::Vector3d a = piece_pose(at.piece, f0, at.frames, fps, camera_) * centre;
        const Eigen::Vector3d b = piece_pose(at.piece, f1, at.frames, fps, camera_) * centre;
        s.motion_blur_px[0] = s.motion_blur_px[1] = 0.0;
        if (a.z() > 0.0 && b.z() > 0.0) {
            const Eigen::Vector2d d = camera_.project(b) - camera_.project(a);
            s.motion_blur_px[0] = d.x();
            s.motion_blur_px[1] = d.y();
        }
    }
    return n;
}

}  // namespace teleaid
