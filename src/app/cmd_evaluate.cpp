// teleaid evaluate: accuracy and detection rate against the synthetic camera's ground truth,
// over random scenes of an envelope, plus scenes that must not be found (3 or 4 rings of 5,
// decoys and stray CCCs only).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <optional>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "config_option.hpp"
#include "json.hpp"
#include "options.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/draw.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/image/png_writer.hpp"
#include "teleaid/image/rgb_image.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/track/tracker.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid::app {

namespace {

const char* kEvaluateHelp =
    "usage: teleaid evaluate [--config FILE] [--count N] [--negatives N] [--seed S]\n"
    "                        [--envelope full|paper|small] [--log OUT.jsonl] [--save-failures DIR]\n"
    "                        [--noise-max S] [--blur-max PX] [--contrast-min C] [--clutter-max N]\n"
    "                        [--decoys-max N] [--no-time-budget]\n"
    "Renders N random scenes with all five rings fully visible (minor axis >= 6 px) across the\n"
    "envelope — full: depth 150-1500 mm, pitch and yaw +-70 deg, any roll, noise sigma <= 4,\n"
    "defocus <= 1.2 px, contrast >= 40%, clutter and decoys; paper: the paper's 180-720 mm,\n"
    "pitch -32..77 deg, yaw -25..40 deg — detects each and compares with the truth; then renders\n"
    "N negatives (3 or 4 of the 5 rings, or none, with decoys and stray CCCs) that must give\n"
    "found:false. small: rings 6-12 px across, defocus 1.2-2 px, contrast 0.25-0.45, noise\n"
    "sigma 3-6, a 2-3x light ramp across the card, vignetting, 12-24 clutter shapes, 4-8 decoys.\n"
    "--no-time-budget searches each scene to the end, as teleaid detect does, instead of within\n"
    "the config's [ccc] time_budget_ms. --save-failures keeps each missed or wrong scene's image\n"
    "(DIR/scene_N.pgm, negative_N.pgm; DIR made if missing; the --log has its truth by name).\n"
    "Prints one JSON summary line. Deterministic for a given seed.\n"
    "\n"
    "       teleaid evaluate --trajectory NAME [--config FILE] [--fps F] [--frames N]\n"
    "                        [--exposure-fraction X | --exposure-ms MS] [--log OUT.jsonl]\n"
    "                        [--save-frames DIR] [--without-symmetry] [--defocus PX] [--noise S]\n"
    "                        [--tell-exposure]\n"
    "                        [--picture OUT.png --picture-frame K]\n"
    "Runs the tracker (ACQUIRE/TRACK) over N frames (default: one pass) of the synthetic camera's\n"
    "trajectory at F fps (default 30) with the exposure a fraction of the frame interval (default\n"
    "0.5), each exposure rendered as its motion happens, with defocus σ PX (default 0.6) and noise\n"
    "σ S grey levels (default 2); --tell-exposure gives the tracker the exposure time, as a V4L2\n"
    "camera in manual exposure does (by default it estimates the streak). The log has one line\n"
    "per frame with the truth, the image speed (px/frame) and ring size; scripts/score_replay.py\n"
    "scores it per speed band and ring size. --picture draws frame K (2x) with the true centres (green circles) and\n"
    "the measured ones (red crosses).\n";

struct Stats {
    std::vector<double> v;
    void add(double x) { v.push_back(x); }
    double pct(double p) {
        if (v.empty()) return NAN;
        std::sort(v.begin(), v.end());
        const double idx = p / 100.0 * double(v.size() - 1);
        const std::size_t i = static_cast<std::size_t>(idx);
        const double f = idx - double(i);
        return i + 1 < v.size() ? v[i] * (1 - f) + v[i + 1] * f : v[i];
    }
    std::string json() {
        json::Object o;
        o.add("median", json::number(pct(50), 5))
            .add("p95", json::number(pct(95), 5))
            .add("max", json::number(pct(100), 5));
        return o.str();
    }
};

// The config (`path`, or the embedded default); nullopt when it cannot be read, said on stderr.
std::optional<Config> evaluate_config(const std::string& path) {
    auto loaded = config_or_default(path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid evaluate: %s\n", loaded.message().c_str());
        return std::nullopt;
    }
    return std::move(loaded).value();
}

double rotation_error_deg(const Transform& measured, const Transform& truth) {
    return rotation_angle_between(measured.linear(), truth.linear()) * 180.0 / std::numbers::pi;
}

// The options of `evaluate --trajectory`.
struct TrajectoryArgs {
    std::string config_path, log_path, frames_dir, picture_path;
    double fps = 30.0, frames = 0.0, picture_frame = 0.0, fraction = 0.5, exposure_ms = -1.0;
    double defocus_px = 0.6, noise_sigma = 2.0;
    bool without_symmetry = false, tell_exposure = false;
    TrajectoryKind kind = TrajectoryKind::tour;
};

// Reads the options into `args`; an exit status when the command ends here (said on stderr).
std::optional<int> read_trajectory_args(Options& opt, const std::string& name, TrajectoryArgs& args) {
    args.config_path = opt.value("--config");
    args.log_path = opt.value("--log");
    args.frames_dir = opt.value("--save-frames");
    args.picture_path = opt.value("--picture");
    auto fps = opt.number("--fps", 30.0), frames = opt.number("--frames", 0.0);
    auto picture_frame = opt.number("--picture-frame", 0.0);
    args.without_symmetry = opt.flag("--without-symmetry");
    args.tell_exposure = opt.flag("--tell-exposure");
    auto fraction = opt.number("--exposure-fraction", 0.5), exposure_ms = opt.number("--exposure-ms", -1.0);
    auto defocus = opt.number("--defocus", 0.6), noise = opt.number("--noise", 2.0);
    for (const auto* r : {&fps, &frames, &fraction, &exposure_ms, &picture_frame, &defocus, &noise})
        if (!*r) {
            std::fprintf(stderr, "teleaid evaluate: %s\n", r->message().c_str());
            return 2;
        }
    const auto kind = trajectory_from_name(name);
    if (!(*defocus >= 0.0 && *defocus <= 5.0) || !(*noise >= 0.0 && *noise <= 20.0)) {
        std::fputs("teleaid evaluate: --defocus is 0..5 px and --noise 0..20 grey levels\n", stderr);
        return 2;
    }
    if (!kind || !opt.rest().empty() || !(*fps > 0.0)) {
        std::fputs(kEvaluateHelp, stderr);
        return 2;
    }
    args.fps = *fps;
    args.frames = *frames;
    args.picture_frame = *picture_frame;
    args.fraction = *fraction;
    args.exposure_ms = *exposure_ms;
    args.defocus_px = *defocus;
    args.noise_sigma = *noise;
    args.kind = *kind;
    return std::nullopt;
}

// One frame of the trajectory against its truth.
struct TrajectoryFrame {
    double speed_px = 0.0;  // the points' mean image motion per frame at mid-exposure
    double ring_px = 0.0;   // the rings' mean minor axis
    int rings_visible = 0;
    double t_err_mm = NAN, r_err_deg = NAN;  // found only
    bool correct = false;                    // found within max(2 mm, 1 % of depth) and 1°
};

TrajectoryFrame score_trajectory_frame(const SyntheticRenderer& renderer, const Trajectory& trajectory, std::int64_t k,
                                       double fps, const RenderTruth& truth, const TrackResult& r) {
    TrajectoryFrame f;
    // Image speed: central difference of the truth before and after.
    const RenderTruth before = renderer.truth(trajectory.scene(std::max<std::int64_t>(0, k - 1), fps));
    const RenderTruth after = renderer.truth(trajectory.scene(k + 1, fps));
    int in_front = 0;
    for (int i = 0; i < kTargetPoints; ++i) {
        const auto d = (after.points_px[i] - before.points_px[i]) / (k > 0 ? 2.0 : 1.0);
        if (d.allFinite()) {
            f.speed_px += d.norm();
            f.ring_px += truth.ring_minor_px[i];
            ++in_front;
        }
    }
    f.speed_px /= std::max(1, in_front);
    f.ring_px /= std::max(1, in_front);
    for (bool v : truth.visible) f.rings_visible += v;
    if (r.found) {
        f.t_err_mm = (r.T_camera_target.translation() - truth.T_camera_target.translation()).norm();
        f.r_err_deg = rotation_error_deg(r.T_camera_target, truth.T_camera_target);
        const double depth = truth.T_camera_target.translation().z();
        f.correct = f.t_err_mm <= std::max(2.0, 0.01 * depth) && f.r_err_deg <= 1.0;
    }
    return f;
}

std::string trajectory_log_line(std::int64_t k, const TrackResult& r, const RenderTruth& truth,
                                const TrajectoryFrame& f, int exposure_parts) {
    json::Object o;
    o.add("frame", std::to_string(k))
        .add("found", r.found ? "true" : "false")
        .add_string("state", r.state == TrackerState::kTrack ? "TRACK" : "ACQUIRE")
        .add_string("reason", r.reason)
        .add("truth_rings_visible", std::to_string(f.rings_visible))
        .add("speed_px", json::number(f.speed_px, 4))
        .add("ring_px", json::number(f.ring_px, 4))
        .add("depth_mm", json::number(truth.T_camera_target.translation().z(), 6))
        .add("exposure_parts", std::to_string(exposure_parts))
        .add("process_us", json::number(r.process_us, 6))
        .add("latency_us", json::number(r.process_us, 6));
    if (r.found) {
        o.add("t_err_mm", json::number(f.t_err_mm, 4)).add("r_err_deg", json::number(f.r_err_deg, 4));
        double worst = 0.0;
        for (int i = 0; i < kTargetPoints; ++i)
            if ((r.points_valid >> i & 1) && truth.visible[i])
                worst = std::max(worst, (r.points_px[i] - truth.points_px[i]).norm());
        o.add("centre_err_px", json::number(worst, 4));
    }
    return o.str();
}

// --picture: the frame as the camera saw it, magnified 2x: the truth (green circles), the
// measured centres (red crosses) and a line of what happened.
Result<void> write_frame_picture(const std::string& path, const Image& image, std::int64_t k, const RenderTruth& truth,
                                 const TrackResult& r, const TrajectoryFrame& f, double exposure_frames) {
    constexpr int kZoom = 2;
    RgbImage pic(image.width() * kZoom, image.height() * kZoom);
    for (int y = 0; y < pic.height; ++y)
        for (int x = 0; x < pic.width; ++x) {
            const std::uint8_t g = image.view().row(y / kZoom)[x / kZoom];
            std::uint8_t* px = pic.at(x, y);
            px[0] = px[1] = px[2] = g;
        }
    const Rgb green{40, 220, 40}, red{255, 40, 40}, yellow{255, 220, 0};
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector2d tp = truth.points_px[i] * kZoom;
        if (tp.allFinite()) draw_circle(pic, tp.x(), tp.y(), 5.0, green);
        if (r.found && (r.points_valid >> i & 1)) {
            const Eigen::Vector2d m = r.points_px[i] * kZoom;
            draw_cross(pic, m.x(), m.y(), 7, red);
        }
    }
    char text[160];
    std::snprintf(text, sizeof text,
                  "frame %lld  %.0f px/frame  exposure %.2f frame  %s  t err %.2f mm  r err %.2f deg",
                  static_cast<long long>(k), f.speed_px, exposure_frames, r.found ? "found" : "lost",
                  r.found ? f.t_err_mm : 0.0, r.found ? f.r_err_deg : 0.0);
    draw_text(pic, 8, 8, text, yellow, 2);
    return write_png(path, pic);
}

// The tracker over a trajectory, one log line per frame.
int evaluate_trajectory(Options& opt, const std::string& name) {
    TrajectoryArgs args;
    if (const std::optional<int> status = read_trajectory_args(opt, name, args)) return *status;
    std::optional<Config> loaded = evaluate_config(args.config_path);
    if (!loaded) return 1;
    Config& config = *loaded;
    // Comparison: the detector and tracker as they were before issue 11's blur measurement.
    if (args.without_symmetry) {
        config.tracker.symmetry_path = false;
        config.detector.ccc.symmetry_candidates = 0;
    }
    TrajectoryOptions topt;
    topt.exposure_ms = args.exposure_ms;
    topt.exposure_fraction = args.fraction;
    topt.noise_sigma = args.noise_sigma;
    topt.blur_sigma_px = args.defocus_px;
    const double fps = args.fps;
    const Trajectory trajectory(args.kind, config.camera, config.target, topt);
    SyntheticRenderer renderer(config.camera, config.target);
    Tracker tracker(config.camera, config.target, config.detector, config.tracker);
    if (args.tell_exposure)
        tracker.set_exposure_ms(args.exposure_ms >= 0.0 ? args.exposure_ms : args.fraction * 1e3 / fps);
    Image image(config.camera.width, config.camera.height);
    std::array<SceneParams, Trajectory::kMaxExposureParts> parts{};
    std::ofstream log;
    if (!args.log_path.empty()) log.open(args.log_path);
    const std::int64_t n = args.frames > 0.0 ? static_cast<std::int64_t>(args.frames) : trajectory.period_frames(fps);
    const auto period_ns = static_cast<std::int64_t>(1e9 / fps);
    int visible = 0, correct = 0, wrong = 0, found_count = 0;
    for (std::int64_t k = 0; k < n; ++k) {
        const SceneParams mid = trajectory.scene(k, fps);
        const int np = trajectory.exposure_parts(k, fps, parts);
        const RenderTruth truth = renderer.render_exposure(
            mid, std::span<const SceneParams>(parts.data(), static_cast<std::size_t>(np)), image.mutable_view());
        // The capture timestamp is the exposure's middle, where the truth is.
        const TrackResult& r = tracker.process(image.view(), (k + 1) * period_ns);
        const TrajectoryFrame f = score_trajectory_frame(renderer, trajectory, k, fps, truth, r);
        if (r.found) {
            ++found_count;
            correct += f.correct && f.rings_visible == 5;
            wrong += !f.correct;
        }
        visible += f.rings_visible == 5;
        if (log) log << trajectory_log_line(k, r, truth, f, np) << "\n";
        if (!args.picture_path.empty() && k == static_cast<std::int64_t>(args.picture_frame))
            if (auto w = write_frame_picture(args.picture_path, image, k, truth, r, f, trajectory.exposure_frames(fps));
                !w) {
                std::fprintf(stderr, "teleaid evaluate: %s\n", w.message().c_str());
                return 1;
            }
        if (!args.frames_dir.empty()) {
            char file[64];
            std::snprintf(file, sizeof file, "/frame_%05lld.pgm", static_cast<long long>(k));
            if (auto w = write_pgm(args.frames_dir + file, image.view()); !w) {
                std::fprintf(stderr, "teleaid evaluate: --save-frames: %s\n", w.message().c_str());
                return 1;
            }
        }
    }
    json::Object o;
    o.add_string("trajectory", name)
        .add("fps", json::number(fps, 3))
        .add("exposure_frames", json::number(trajectory.exposure_frames(fps), 3))
        .add("frames", std::to_string(n))
        .add("visible_frames", std::to_string(visible))
        .add("found", std::to_string(found_count))
        .add("correct_on_visible", std::to_string(correct))
        .add("correct_fraction", json::number(visible ? double(correct) / visible : NAN, 4))
        .add("wrong", std::to_string(wrong));
    std::printf("%s\n", o.str().c_str());
    return wrong == 0 ? 0 : 3;
}

// The options of `evaluate` over an envelope.
struct EnvelopeArgs {
    std::string config_path, envelope_name, log_path, failures_dir;
    bool no_time_budget = false;
    int count = 200, negatives = 50;
    std::uint64_t seed = 1;
    SceneEnvelope envelope;
};

// Reads the options into `args`; an exit status when the command ends here (said on stderr).
std::optional<int> read_envelope_args(Options& opt, EnvelopeArgs& args) {
    args.config_path = opt.value("--config");
    args.envelope_name = opt.value("--envelope", "full");
    args.log_path = opt.value("--log");
    args.failures_dir = opt.value("--save-failures");
    args.no_time_budget = opt.flag("--no-time-budget");
    auto count = opt.number("--count", 200), negatives = opt.number("--negatives", 50), seed = opt.number("--seed", 1);
    SceneEnvelope defaults;
    Config camera_config = default_config();
    if (!envelope_from_name(args.envelope_name, camera_config.camera, defaults)) {
        std::fputs(kEvaluateHelp, stderr);
        return 2;
    }
    auto noise_max = opt.number("--noise-max", defaults.noise_max),
         blur_max = opt.number("--blur-max", defaults.blur_max_px);
    auto contrast_min = opt.number("--contrast-min", defaults.contrast_min);
    auto clutter_max = opt.number("--clutter-max", defaults.clutter_max),
         decoys_max = opt.number("--decoys-max", defaults.decoys_max);
    for (const auto* r : {&count, &negatives, &seed, &noise_max, &blur_max, &contrast_min, &clutter_max, &decoys_max})
        if (!*r) {
            std::fprintf(stderr, "teleaid evaluate: %s\n", r->message().c_str());
            return 2;
        }
    if (!opt.rest().empty()) {
        std::fputs(kEvaluateHelp, stderr);
        return 2;
    }
    // Made before the first scene, so that a bad path ends the run at once, not at its first failure.
    if (std::error_code ec; !args.failures_dir.empty() && !std::filesystem::is_directory(args.failures_dir) &&
                            !std::filesystem::create_directories(args.failures_dir, ec)) {
        std::fprintf(stderr, "teleaid evaluate: --save-failures: %s: cannot create: %s\n", args.failures_dir.c_str(),
                     ec ? ec.message().c_str() : "not a directory");
        return 1;
    }
    args.count = static_cast<int>(*count);
    args.negatives = static_cast<int>(*negatives);
    args.seed = static_cast<std::uint64_t>(*seed);
    args.envelope = defaults;
    args.envelope.noise_max = *noise_max;
    args.envelope.blur_max_px = *blur_max;
    args.envelope.contrast_min = *contrast_min;
    args.envelope.clutter_max = static_cast<int>(*clutter_max);
    args.envelope.decoys_max = static_cast<int>(*decoys_max);
    return std::nullopt;
}

// The scenes with the whole target: detected (within 5 px), wrong or missed, and the errors of
// the detected ones.
struct PositiveTally {
    Stats centre, trans, depth, rot, time_us, rms;
    int detected = 0, wrong = 0, missed = 0;

    // Counts one scene; true when it failed (not found, or a point more than 5 px off).
    bool add(const Detection& d, const RenderTruth& truth) {
        time_us.add(d.times.total_us);
        if (!d.found) {
            ++missed;
            return true;
        }
        double worst = 0.0;
        for (int k = 0; k < kTargetPoints; ++k) worst = std::max(worst, (d.points_px[k] - truth.points_px[k]).norm());
        if (worst > 5.0) {
            ++wrong;
            return true;
        }
        ++detected;
        for (int k = 0; k < kTargetPoints; ++k) centre.add((d.points_px[k] - truth.points_px[k]).norm());
        const Transform& T = d.pose.T_camera_target;
        trans.add((T.translation() - truth.T_camera_target.translation()).norm());
        depth.add(std::abs(T.translation().z() - truth.T_camera_target.translation().z()));
        rot.add(rotation_error_deg(T, truth.T_camera_target));
        rms.add(d.pose.rms_px);
        return false;
    }
};

// Negative i: the target incomplete or absent (four rings, three, none by turns), decoys and
// stray CCCs around.
SceneParams negative_scene(const SyntheticRenderer& renderer, const EnvelopeArgs& args, int i) {
    SceneParams scene = sample_scene(renderer, args.envelope, args.seed * 7919u + 500000u + i);
    const int kind = i % 3;  // 0: four rings, 1: three rings, 2: no target, decoys only
    if (kind == 0) scene.ring_present[i % kTargetPoints] = false;
    if (kind == 1) {
        scene.ring_present[i % kTargetPoints] = false;
        scene.ring_present[(i + 2) % kTargetPoints] = false;
    }
    if (kind == 2) scene.ring_present = {false, false, false, false, false};
    scene.decoys = std::max(scene.decoys, 3);
    scene.extra_cccs = 1 + i % 3;
    return scene;
}

// --save-failures: the image of a scene that failed; false (said on stderr) when it cannot be written.
bool save_failure(const std::string& path, const Image& image) {
    if (auto w = write_pgm(path, image.view()); !w) {
        std::fprintf(stderr, "teleaid evaluate: --save-failures: %s\n", w.message().c_str());
        return false;
    }
    return true;
}

std::string envelope_summary(const EnvelopeArgs& args, PositiveTally& p, int false_found) {
    const int n = args.count;
    json::Object o;
    o.add_string("envelope", args.envelope_name)
        .add("images", std::to_string(n))
        .add("detected", std::to_string(p.detected))
        .add("detection_rate", json::number(n ? double(p.detected) / n : NAN, 5))
        .add("missed", std::to_string(p.missed))
        .add("wrong", std::to_string(p.wrong))
        .add("negatives", std::to_string(args.negatives))
        .add("found_on_negatives", std::to_string(false_found))
        .add("centre_err_px", p.centre.json())
        .add("translation_err_mm", p.trans.json())
        .add("depth_err_mm", p.depth.json())
        .add("rotation_err_deg", p.rot.json())
        .add("reprojection_rms_px", p.rms.json())
        .add("detect_time_us", p.time_us.json());
    return o.str();
}

}  // namespace

int cmd_evaluate(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.printed_help(kEvaluateHelp)) return 0;
    if (const std::string trajectory = opt.value("--trajectory"); !trajectory.empty())
        return evaluate_trajectory(opt, trajectory);
    EnvelopeArgs args;
    if (const std::optional<int> status = read_envelope_args(opt, args)) return *status;
    std::optional<Config> loaded = evaluate_config(args.config_path);
    if (!loaded) return 1;
    Config& config = *loaded;
    if (args.no_time_budget) config.detector.ccc.time_budget_ms = 0.0;
    std::ofstream log;
    if (!args.log_path.empty()) log.open(args.log_path);

    SyntheticRenderer renderer(config.camera, config.target);
    Detector detector(config.camera, config.target, config.detector);
    Image image(config.camera.width, config.camera.height);
    PositiveTally positives;
    for (int i = 0; i < args.count; ++i) {
        const SceneParams scene = sample_scene(renderer, args.envelope, args.seed * 1000003u + i);
        const RenderTruth truth = renderer.render(scene, image.mutable_view());
        const Detection& d = detector.detect(image.view());
        const bool failed = positives.add(d, truth);
        const std::string name = "scene_" + std::to_string(i) + ".pgm";
        if (log)
            log << "{\"truth\": " << truth_json(name, truth, scene) << ", \"result\": " << detection_json(name, d)
                << "}\n";
        if (!args.failures_dir.empty() && failed && !save_failure(args.failures_dir + "/" + name, image)) return 1;
    }
    int false_found = 0;
    for (int i = 0; i < args.negatives; ++i) {
        renderer.render(negative_scene(renderer, args, i), image.mutable_view());
        const Detection& d = detector.detect(image.view());
        if (d.found) {
            ++false_found;
            if (!args.failures_dir.empty() &&
                !save_failure(args.failures_dir + "/negative_" + std::to_string(i) + ".pgm", image))
                return 1;
        }
    }
    std::printf("%s\n", envelope_summary(args, positives, false_found).c_str());
    return positives.wrong == 0 && false_found == 0 ? 0 : 3;
}

}  // namespace teleaid::app
