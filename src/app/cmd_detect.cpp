// teleaid detect --config FILE [--repeat N] IMAGE.pgm…  (docs/DESIGN.md "teleaid detect")
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "commands.hpp"
#include "json.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid::app {

namespace {

const char* kDetectHelp =
    "usage: teleaid detect --config FILE [--repeat N] IMAGE.pgm...\n"
    "Prints one JSON object per image, one per line: image, found, points_px (model order, distorted\n"
    "image), T_camera_target (4x4 row-major, mm), reprojection_rms_px, ambiguity_ratio, ... ;\n"
    "found:false carries reason. --repeat N runs each detection N times and adds time_us, the\n"
    "median of the whole detection (threshold to pose), file reading excluded. Each image is\n"
    "searched to the end: the live pipeline's [ccc] time_budget_ms does not apply here.\n"
    "Exit status: 0 when every image was read (found or not), 1 if an image or the config could\n"
    "not be read, 2 on bad usage.\n";

}  // namespace

std::string detection_json(const std::string& image, const Detection& d) {
    json::Object o;
    o.add_string("image", image);
    o.add_bool("found", d.found);
    if (d.found) {
        o.add("points_px", json::points(d.points_px, 8));
        o.add("T_camera_target", json::matrix4(d.pose.T_camera_target));
        o.add("reprojection_rms_px", json::number(d.pose.rms_px, 6));
        o.add("ambiguity_ratio", json::number(d.pose.ambiguity_ratio(), 6));
        o.add("alternative_rms_px", json::number(d.pose.alternative_rms_px, 6));
        o.add_bool("distinct_minima", d.pose.distinct_minima);
        std::string conc = "[";
        for (int i = 0; i < kTargetPoints; ++i)
            conc += std::string(i ? ", " : "") + (d.cccs[i].concentric ? "true" : "false");
        o.add("concentric_fit", conc + "]");
    } else {
        o.add_string("reason", d.reason);
    }
    o.add_bool("symmetric", d.symmetric)
        .add_bool("completed", d.completed)
        .add("ccc_count", std::to_string(d.ccc_count));
    return o.str();
}

int cmd_detect(int argc, char** argv) {
    std::string config_path;
    int repeat = 0;
    std::vector<std::string> images;
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--help" || a == "-h") {
            std::fputs(kDetectHelp, stdout);
            return 0;
        } else if (a == "--config" && i + 1 < argc) {
            config_path = argv[++i];
        } else if (a == "--repeat" && i + 1 < argc) {
            repeat = std::atoi(argv[++i]);
            if (repeat < 1) {
                std::fprintf(stderr, "teleaid detect: --repeat needs a positive count\n");
                return 2;
            }
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "teleaid detect: unknown option '%s'\n%s", a.c_str(), kDetectHelp);
            return 2;
        } else {
            images.push_back(a);
        }
    }
    if (config_path.empty() || images.empty()) {
        std::fputs(kDetectHelp, stderr);
        return 2;
    }
    auto config = load_config(config_path);
    if (!config) {
        std::fprintf(stderr, "teleaid detect: %s\n", config.message().c_str());
        return 1;
    }
    // A file's answer must not depend on how fast this machine is (or an emulator in a test VM).
    DetectorParams params = config->detector;
    params.ccc.time_budget_ms = 0.0;
    Detector detector(config->camera, config->target, params);
    int status = 0;
    std::vector<double> times;
    for (const std::string& path : images) {
        auto image = read_pgm(path);
        if (!image) {
            std::fprintf(stderr, "teleaid detect: %s\n", image.message().c_str());
            json::Object o;
            o.add_string("image", path).add_bool("found", false).add_string("reason", image.message());
            std::printf("%s\n", o.str().c_str());
            status = 1;
            continue;
        }
        const Detection* d = &detector.detect(image->view());
        std::string line = detection_json(path, *d);
        if (repeat > 0) {
            times.clear();
            for (int k = 0; k < repeat; ++k) {
                const auto t0 = std::chrono::steady_clock::now();
                d = &detector.detect(image->view());
                times.push_back(
                    std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
            }
            std::nth_element(times.begin(), times.begin() + times.size() / 2, times.end());
            line.pop_back();
            line += ", \"time_us\": " + json::number(times[times.size() / 2], 6);
            json::Object st;  // the last run's stages, for a first look at where time goes
            st.add("threshold", json::number(d->times.threshold_us, 4))
                .add("components", json::number(d->times.components_us, 4))
                .add("ccc", json::number(d->times.ccc_us, 4))
                .add("target", json::number(d->times.target_us, 4))
                .add("pose", json::number(d->times.pose_us, 4));
            line += ", \"stage_us\": " + st.str() + "}";
        }
        std::printf("%s\n", line.c_str());
        std::fflush(stdout);
    }
    return status;
}

}  // namespace teleaid::app
