// teleaid evaluate: accuracy and detection rate against the synthetic camera's ground truth,
// over random scenes of an envelope, plus scenes that must not be found (3 or 4 rings of 5,
// decoys and stray CCCs only).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "commands.hpp"
#include "config_option.hpp"
#include "json.hpp"
#include "options.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/draw.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/image/png_writer.hpp"
#include "teleaid/image/rgb_image.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/capture/trajectory.hpp"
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
    "the config's [ccc] time_budget_ms. Prints one JSON summary line. Deterministic for a given\n"
    "seed.\n"
    "\n"
    "       teleaid evaluate --trajectory NAME [--config FILE] [--fps F] [--frames N]\n"
    "                        [--exposure-fraction X | --exposure-ms MS] [--log OUT.jsonl]\n"
    "                        [--save-frames DIR] [--without-symmetry]\n"
    "                        [--picture OUT.png --picture-frame K]\n"
    "Runs the tracker (ACQUIRE/TRACK) over N frames (default: one pass) of the synthetic camera's\n"
    "trajectory at F fps (default 30) with the exposure a fraction of the frame interval (default\n"
    "0.5), each exposure rendered as its motion happens. The log has one line per frame with the\n"
    "truth, the image speed (px/frame) and ring size; scripts/score_replay.py scores it per speed\n"
    "band and ring size. --picture draws frame K (2x) with the true centres (green circles) and\n"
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
        o.add("median", json::number(pct(50), 5)).add("p95", json::number(pct(95), 5)).add("max", json::number(pct(100), 5));
        return o.str();
    }
};


// The tracker over a trajectory, one log line per frame.
int evaluate_trajectory(Options& opt, const std::string& name) {
    const std::string config_path = opt.value("--config"), log_path = opt.value("--log");
    const std::string frames_dir = opt.value("--save-frames"), picture_path = opt.value("--picture");
    auto fps = opt.number("--fps", 30.0), frames = opt.number("--frames", 0.0);
    auto picture_frame = opt.number("--picture-frame", 0.0);
    const bool without_symmetry = opt.flag("--without-symmetry");
    auto fraction = opt.number("--exposure-fraction", 0.5), exposure_ms = opt.number("--exposure-ms", -1.0);
    for (const auto* r : {&fps, &frames, &fraction, &exposure_ms, &picture_frame})
        if (!*r) {
            std::fprintf(stderr, "teleaid evaluate: %s\n", r->message().c_str());
            return 2;
        }
    const auto kind = trajectory_from_name(name);
    if (!kind || !opt.rest().empty() || !(*fps > 0.0)) {
        std::fputs(kEvaluateHelp, stderr);
        return 2;
    }
    auto loaded = config_or_default(config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid evaluate: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    // Comparison: the detector and tracker as they were before issue 11's blur measurement.
    if (without_symmetry) {
        config.tracker.symmetry_path = false;
        config.detector.ccc.symmetry_candidates = 0;
    }
    TrajectoryOptions topt;
    topt.exposure_ms = *exposure_ms;
    topt.exposure_fraction = *fraction;
    topt.noise_sigma = 2.0;
    topt.blur_sigma_px = 0.6;
    const Trajectory trajectory(*kind, config.camera, config.target, topt);
    SyntheticRenderer renderer(config.camera, config.target);
    Tracker tracker(config.camera, config.target, config.detector, config.tracker);
    Image image(config.camera.width, config.camera.height);
    std::array<SceneParams, Trajectory::kMaxExposureParts> parts{};
    std::ofstream log;
    if (!log_path.empty()) log.open(log_path);
    const std::int64_t n = *frames > 0.0 ? static_cast<std::int64_t>(*frames) : trajectory.period_frames(*fps);
    const auto period_ns = static_cast<std::int64_t>(1e9 / *fps);
    int visible = 0, correct = 0, wrong = 0, found_count = 0;
    for (std::int64_t k = 0; k < n; ++k) {
        const SceneParams mid = trajectory.scene(k, *fps);
        const int np = trajectory.exposure_parts(k, *fps, parts);
        const RenderTruth truth =
            renderer.render_exposure(mid, std::span<const SceneParams>(parts.data(), static_cast<std::size_t>(np)), image.mutable_view());
        // The capture timestamp is the exposure's middle, where the truth is.
        const TrackResult& r = tracker.process(image.view(), (k + 1) * period_ns);
        // Image speed: the points' mean motion per frame at mid-exposure (central difference).
        const RenderTruth before = renderer.truth(trajectory.scene(std::max<std::int64_t>(0, k - 1), *fps));
        const RenderTruth after = renderer.truth(trajectory.scene(k + 1, *fps));
        double speed = 0.0, ring = 0.0;
        int in_front = 0;
        for (int i = 0; i < kTargetPoints; ++i) {
            const auto d = (after.points_px[i] - before.points_px[i]) / (k > 0 ? 2.0 : 1.0);
            if (d.allFinite()) {
                speed += d.norm();
                ring += truth.ring_minor_px[i];
                ++in_front;
            }
        }
        speed /= std::max(1, in_front);
        ring /= std::max(1, in_front);
        int rings_visible = 0;
        for (bool v : truth.visible) rings_visible += v;
        double t_err = NAN, r_err = NAN;
        if (r.found) {
            ++found_count;
            t_err = (r.T_camera_target.translation() - truth.T_camera_target.translation()).norm();
            r_err = rotation_angle_between(r.T_camera_target.linear(), truth.T_camera_target.linear()) * 180.0 / std::numbers::pi;
            const double depth = truth.T_camera_target.translation().z();
            const bool ok = t_err <= std::max(2.0, 0.01 * depth) && r_err <= 1.0;
            correct += ok && rings_visible == 5;
            wrong += !ok;
        }
        visible += rings_visible == 5;
        if (log) {
            json::Object o;
            o.add("frame", std::to_string(k))
                .add("found", r.found ? "true" : "false")
                .add_string("state", r.state == TrackerState::kTrack ? "TRACK" : "ACQUIRE")
                .add_string("reason", r.reason)
                .add("truth_rings_visible", std::to_string(rings_visible))
                .add("speed_px", json::number(speed, 4))
                .add("ring_px", json::number(ring, 4))
                .add("depth_mm", json::number(truth.T_camera_target.translation().z(), 6))
                .add("exposure_parts", std::to_string(np))
                .add("process_us", json::number(r.process_us, 6))
                .add("latency_us", json::number(r.process_us, 6));
            if (r.found) {
                o.add("t_err_mm", json::number(t_err, 4)).add("r_err_deg", json::number(r_err, 4));
                double worst = 0.0;
                for (int i = 0; i < kTargetPoints; ++i)
                    if ((r.points_valid >> i & 1) && truth.visible[i]) worst = std::max(worst, (r.points_px[i] - truth.points_px[i]).norm());
                o.add("centre_err_px", json::number(worst, 4));
            }
            log << o.str() << "\n";
        }
        if (!picture_path.empty() && k == static_cast<std::int64_t>(*picture_frame)) {
            // The frame as the camera saw it, magnified 2x: the truth (green), the measured
            // centres (red) and the measured streaks through them (yellow).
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
            std::snprintf(text, sizeof text, "frame %lld  %.0f px/frame  exposure %.2f frame  %s  t err %.2f mm  r err %.2f deg",
                          static_cast<long long>(k), speed, trajectory.exposure_frames(*fps), r.found ? "found" : "lost",
                          r.found ? t_err : 0.0, r.found ? r_err : 0.0);
            draw_text(pic, 8, 8, text, yellow, 2);
            if (auto w = write_png(picture_path, pic); !w) {
                std::fprintf(stderr, "teleaid evaluate: %s\n", w.message().c_str());
                return 1;
            }
        }
        if (!frames_dir.empty()) {
            char file[64];
            std::snprintf(file, sizeof file, "/frame_%05lld.pgm", static_cast<long long>(k));
            if (auto w = write_pgm(frames_dir + file, image.view()); !w) {
                std::fprintf(stderr, "teleaid evaluate: --save-frames: %s\n", w.message().c_str());
                return 1;
            }
        }
    }
    json::Object o;
    o.add_string("trajectory", name)
        .add("fps", json::number(*fps, 3))
        .add("exposure_frames", json::number(trajectory.exposure_frames(*fps), 3))
        .add("frames", std::to_string(n))
        .add("visible_frames", std::to_string(visible))
        .add("found", std::to_string(found_count))
        .add("correct_on_visible", std::to_string(correct))
        .add("correct_fraction", json::number(visible ? double(correct) / visible : NAN, 4))
        .add("wrong", std::to_string(wrong));
    std::printf("%s\n", o.str().c_str());
    return wrong == 0 ? 0 : 3;
}

}  // namespace

int cmd_evaluate(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.flag("--help") || opt.flag("-h")) {
        std::fputs(kEvaluateHelp, stdout);
        return 0;
    }
    if (const std::string trajectory = opt.value("--trajectory"); !trajectory.empty())
        return evaluate_trajectory(opt, trajectory);
    const std::string config_path = opt.value("--config"), envelope_name = opt.value("--envelope", "full");
    const std::string log_path = opt.value("--log"), failures_dir = opt.value("--save-failures");
    const bool no_time_budget = opt.flag("--no-time-budget");
    auto count = opt.number("--count", 200), negatives = opt.number("--negatives", 50), seed = opt.number("--seed", 1);
    SceneEnvelope defaults;
    Config camera_config = default_config();
    if (!envelope_from_name(envelope_name, camera_config.camera, defaults)) {
        std::fputs(kEvaluateHelp, stderr);
        return 2;
    }
    auto noise_max = opt.number("--noise-max", defaults.noise_max), blur_max = opt.number("--blur-max", defaults.blur_max_px);
    auto contrast_min = opt.number("--contrast-min", defaults.contrast_min);
    auto clutter_max = opt.number("--clutter-max", defaults.clutter_max), decoys_max = opt.number("--decoys-max", defaults.decoys_max);
    for (const auto* r : {&count, &negatives, &seed, &noise_max, &blur_max, &contrast_min, &clutter_max, &decoys_max})
        if (!*r) {
            std::fprintf(stderr, "teleaid evaluate: %s\n", r->message().c_str());
            return 2;
        }
    if (!opt.rest().empty()) {
        std::fputs(kEvaluateHelp, stderr);
        return 2;
    }
    auto loaded = config_or_default(config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid evaluate: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    if (no_time_budget) config.detector.ccc.time_budget_ms = 0.0;
    SceneEnvelope envelope = defaults;
    envelope.noise_max = *noise_max;
    envelope.blur_max_px = *blur_max;
    envelope.contrast_min = *contrast_min;
    envelope.clutter_max = static_cast<int>(*clutter_max);
    envelope.decoys_max = static_cast<int>(*decoys_max);
    std::ofstream log;
    if (!log_path.empty()) log.open(log_path);

    SyntheticRenderer renderer(config.camera, config.target);
    Detector detector(config.camera, config.target, config.detector);
    Image image(config.camera.width, config.camera.height);
    Stats centre, trans, depth, rot, time_us, rms;
    int detected = 0, wrong = 0, missed = 0;
    const int n = static_cast<int>(*count);
    for (int i = 0; i < n; ++i) {
        const SceneParams scene = sample_scene(renderer, envelope, static_cast<std::uint64_t>(*seed) * 1000003u + i);
        const RenderTruth truth = renderer.render(scene, image.mutable_view());
        const Detection& d = detector.detect(image.view());
        time_us.add(d.times.total_us);
        double worst = 0.0;
        if (d.found) {
            for (int k = 0; k < kTargetPoints; ++k) worst = std::max(worst, (d.points_px[k] - truth.points_px[k]).norm());
            if (worst > 5.0) {
                ++wrong;
            } else {
                ++detected;
                for (int k = 0; k < kTargetPoints; ++k) centre.add((d.points_px[k] - truth.points_px[k]).norm());
                const Transform& T = d.pose.T_camera_target;
                trans.add((T.translation() - truth.T_camera_target.translation()).norm());
                depth.add(std::abs(T.translation().z() - truth.T_camera_target.translation().z()));
                rot.add(rotation_angle_between(T.linear(), truth.T_camera_target.linear()) * 180.0 / std::numbers::pi);
                rms.add(d.pose.rms_px);
            }
        } else {
            ++missed;
        }
        const std::string name = "scene_" + std::to_string(i) + ".pgm";
        if (log) log << "{\"truth\": " << truth_json(name, truth, scene) << ", \"result\": " << detection_json(name, d) << "}\n";
        if (!failures_dir.empty() && (!d.found || worst > 5.0))
            if (auto w = write_pgm(failures_dir + "/" + name, image.view()); !w) {
                std::fprintf(stderr, "teleaid evaluate: --save-failures: %s\n", w.message().c_str());
                return 1;
            }
    }
    // Negatives: the target incomplete or absent, decoys and stray CCCs around.
    int false_found = 0;
    const int nn = static_cast<int>(*negatives);
    for (int i = 0; i < nn; ++i) {
        SceneParams scene = sample_scene(renderer, envelope, static_cast<std::uint64_t>(*seed) * 7919u + 500000u + i);
        const int kind = i % 3;  // 0: four rings, 1: three rings, 2: no target, decoys only
        if (kind == 0) scene.ring_present[i % kTargetPoints] = false;
        if (kind == 1) {
            scene.ring_present[i % kTargetPoints] = false;
            scene.ring_present[(i + 2) % kTargetPoints] = false;
        }
        if (kind == 2) scene.ring_present = {false, false, false, false, false};
        scene.decoys = std::max(scene.decoys, 3);
        scene.extra_cccs = 1 + i % 3;
        renderer.render(scene, image.mutable_view());
        const Detection& d = detector.detect(image.view());
        if (d.found) {
            ++false_found;
            if (!failures_dir.empty())
                if (auto w = write_pgm(failures_dir + "/negative_" + std::to_string(i) + ".pgm", image.view()); !w) {
                    std::fprintf(stderr, "teleaid evaluate: --save-failures: %s\n", w.message().c_str());
                    return 1;
                }
        }
    }
    json::Object o;
    o.add_string("envelope", envelope_name)
        .add("images", std::to_string(n))
        .add("detected", std::to_string(detected))
        .add("detection_rate", json::number(n ? double(detected) / n : NAN, 5))
        .add("missed", std::to_string(missed))
        .add("wrong", std::to_string(wrong))
        .add("negatives", std::to_string(nn))
        .add("found_on_negatives", std::to_string(false_found))
        .add("centre_err_px", centre.json())
        .add("translation_err_mm", trans.json())
        .add("depth_err_mm", depth.json())
        .add("rotation_err_deg", rot.json())
        .add("reprojection_rms_px", rms.json())
        .add("detect_time_us", time_us.json());
    std::printf("%s\n", o.str().c_str());
    return wrong == 0 && false_found == 0 ? 0 : 3;
}

}  // namespace teleaid::app
