// teleaid evaluate: accuracy and detection rate against the synthetic camera's ground truth,
// over random scenes of an envelope, plus scenes that must not be found (3 or 4 rings of 5,
// decoys and stray CCCs only).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <numbers>
#include <string>
#include <vector>

#include "commands.hpp"
#include "config_option.hpp"
#include "json.hpp"
#include "options.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid::app {

namespace {

const char* kEvaluateHelp =
    "usage: teleaid evaluate [--config FILE] [--count N] [--negatives N] [--seed S]\n"
    "                        [--envelope full|paper] [--log OUT.jsonl] [--save-failures DIR]\n"
    "                        [--noise-max S] [--blur-max PX] [--contrast-min C] [--clutter-max N]\n"
    "                        [--decoys-max N]\n"
    "Renders N random scenes with all five rings fully visible (minor axis >= 6 px) across the\n"
    "envelope — full: depth 150-1500 mm, pitch and yaw +-70 deg, any roll, noise sigma <= 4,\n"
    "defocus <= 1.2 px, contrast >= 40%, clutter and decoys; paper: the paper's 180-720 mm,\n"
    "pitch -32..77 deg, yaw -25..40 deg — detects each and compares with the truth; then renders\n"
    "N negatives (3 or 4 of the 5 rings, or none, with decoys and stray CCCs) that must give\n"
    "found:false. Prints one JSON summary line. Deterministic for a given seed.\n";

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

}  // namespace

int cmd_evaluate(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.flag("--help") || opt.flag("-h")) {
        std::fputs(kEvaluateHelp, stdout);
        return 0;
    }
    const std::string config_path = opt.value("--config"), envelope_name = opt.value("--envelope", "full");
    const std::string log_path = opt.value("--log"), failures_dir = opt.value("--save-failures");
    auto count = opt.number("--count", 200), negatives = opt.number("--negatives", 50), seed = opt.number("--seed", 1);
    SceneEnvelope defaults;
    auto noise_max = opt.number("--noise-max", defaults.noise_max), blur_max = opt.number("--blur-max", defaults.blur_max_px);
    auto contrast_min = opt.number("--contrast-min", defaults.contrast_min);
    auto clutter_max = opt.number("--clutter-max", defaults.clutter_max), decoys_max = opt.number("--decoys-max", defaults.decoys_max);
    for (const auto* r : {&count, &negatives, &seed, &noise_max, &blur_max, &contrast_min, &clutter_max, &decoys_max})
        if (!*r) {
            std::fprintf(stderr, "teleaid evaluate: %s\n", r->message().c_str());
            return 2;
        }
    if (!opt.rest().empty() || (envelope_name != "full" && envelope_name != "paper")) {
        std::fputs(kEvaluateHelp, stderr);
        return 2;
    }
    auto loaded = config_or_default(config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid evaluate: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    SceneEnvelope envelope;
    envelope.noise_max = *noise_max;
    envelope.blur_max_px = *blur_max;
    envelope.contrast_min = *contrast_min;
    envelope.clutter_max = static_cast<int>(*clutter_max);
    envelope.decoys_max = static_cast<int>(*decoys_max);
    if (envelope_name == "paper") {
        envelope.depth_min_mm = 180.0;
        envelope.depth_max_mm = 720.0;
        envelope.pitch_min_deg = -32.0;
        envelope.pitch_max_deg = 77.0;
        envelope.yaw_min_deg = -25.0;
        envelope.yaw_max_deg = 40.0;
    }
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
        if (!failures_dir.empty() && (!d.found || worst > 5.0)) (void)write_pgm(failures_dir + "/" + name, image.view());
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
            if (!failures_dir.empty()) (void)write_pgm(failures_dir + "/negative_" + std::to_string(i) + ".pgm", image.view());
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
