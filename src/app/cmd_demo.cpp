// teleaid demo: the service's whole pipeline on the embedded default (the synthetic camera
// flying the "tour" trajectory, a file-backed framebuffer), with pictures a person can open.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "commands.hpp"
#include "config_option.hpp"
#include "live_session.hpp"
#include "options.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"

namespace teleaid::app {
namespace {

const char* kDemoHelp =
    "usage: teleaid demo [--config FILE] [--layout centre|wrist|paper] [--out-dir DIR] [--frames N] [--every K]\n"
    "                    [--video] [--telemetry HOST:PORT]\n"
    "Runs the live pipeline (capture, vision, display threads, as the service does) on the synthetic\n"
    "camera flying the tour trajectory (approach to the goal, fast sweeps, exit and re-entry, an\n"
    "occluder) at the config's frame rate, composing the operator's screen into a file-backed\n"
    "framebuffer. Writes into DIR (default out/demo): screen_NNNNNN.png every K frames (default 60),\n"
    "replay.jsonl (one line per frame), summary.json, and with --video screen.y4m (the composed\n"
    "screen; writing it costs the display thread a few ms per frame), and\n"
    "prints the summary: frames, poses found, error against the synthetic truth, latency.\n"
    "Without --config the embedded default (firmware-config/teleaid.toml) is used, in the paper's layout\n"
    "(§6.2): the synthetic colour scene camera full-screen watching the tool, the wrist view 1:1 upper\n"
    "right; --layout chooses another (with --config the config's [display] layout is the default). In\n"
    "layout paper the demo's scene camera is the synthetic one. --telemetry sends a\n"
    "UDP datagram per frame to HOST:PORT (repeatable; README \"Telemetry\").\n";

double percentile(std::vector<double> v, double p) {
    if (v.empty()) return NAN;
    std::sort(v.begin(), v.end());
    const std::size_t i = std::min(v.size() - 1, static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5));
    return v[i];
}

// Compares every shown pose with the synthetic camera's truth.
class TruthSink : public FrameSink {
public:
    explicit TruthSink(const Source& source) : source_(source) { reserve(); }
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override {
        ++frames;
        const auto truth = source_.truth(frame);
        const bool visible = truth && truth->rings_visible == kTargetPoints;
        visible_frames += visible;
        if (aid.track.found) {
            ++found;
            found_visible += visible;
            if (truth) {
                const double t =
                    (aid.track.T_camera_target.translation() - truth->T_camera_target.translation()).norm();
                const double r =
                    rotation_angle_between(aid.track.T_camera_target.linear(), truth->T_camera_target.linear()) *
                    180.0 / std::numbers::pi;
                if (t > 5.0 || r > 1.0) ++wrong;
                if (translation_mm.size() < translation_mm.capacity()) {
                    translation_mm.push_back(t);
                    rotation_deg.push_back(r);
                }
            }
        }
        if (process_us.size() < process_us.capacity()) {
            process_us.push_back(aid.track.process_us);
            latency_us.push_back(static_cast<double>(frame.times.vision_end_ns - frame.times.capture_ns) * 1e-3);
        }
        return {};
    }
    std::uint64_t frames = 0, found = 0, visible_frames = 0, found_visible = 0, wrong = 0;
    std::vector<double> translation_mm, rotation_deg, process_us, latency_us;

private:
    void reserve() {
        // Preallocated: the display thread must not allocate per frame.
        for (auto* v : {&translation_mm, &rotation_deg, &process_us, &latency_us}) v->reserve(100000);
    }
    const Source& source_;
};

// The command line of `teleaid demo`.
struct DemoArgs {
    std::string config_path, layout_name, out;
    bool video = false;
    std::vector<std::string> telemetry;
    long long frames = 900, every = 60;
};

// Reads the command line into `args`; an exit status when the command ends here (its help, or
// a bad option, said on stderr).
std::optional<int> read_demo_args(int argc, char** argv, DemoArgs& args) {
    Options opt(argc, argv);
    if (opt.printed_help(kDemoHelp)) return 0;
    args.config_path = opt.value("--config");
    // The paper's layout by default with the embedded config; a config's own layout otherwise.
    args.layout_name = opt.value("--layout", args.config_path.empty() ? "paper" : "");
    args.out = opt.out_dir("demo", "out/demo");
    args.video = opt.flag("--video");
    args.telemetry = opt.values("--telemetry");
    auto frames = opt.integer("--frames", 900), every = opt.integer("--every", 60);
    if (!frames || !every) {
        std::fprintf(stderr, "teleaid demo: %s\n%s", (!frames ? frames : every).message().c_str(), kDemoHelp);
        return 2;
    }
    if (*frames < 1) {
        std::fputs(kDemoHelp, stderr);
        return 2;
    }
    if (const auto rest = opt.rest(); !rest.empty()) {
        std::fprintf(stderr, "teleaid demo: unexpected argument '%s'\n%s", rest[0].c_str(), kDemoHelp);
        return 2;
    }
    args.frames = *frames;
    args.every = *every;
    return std::nullopt;
}

// The config made the demo's: the synthetic camera, live and paced like a real one (its frames
// rendered before the clock starts so rendering does not compete with the pipeline for the
// CPU), the layout asked for, in the paper's layout the synthetic scene camera. An exit status
// when the layout is not one.
std::optional<int> configure_demo(const DemoArgs& args, Config& config) {
    config.source.kind = SourceParams::Kind::synthetic;
    config.source.trajectory = config.source.trajectory.empty() ? "tour" : config.source.trajectory;
    const std::string& layout_name = args.layout_name;
    if (!layout_name.empty()) {
        if (layout_name == "paper")
            config.display.layout = DisplayParams::Layout::paper;
        else if (layout_name == "wrist")
            config.display.layout = DisplayParams::Layout::wrist;
        else if (layout_name == "centre")
            config.display.layout = DisplayParams::Layout::centre;
        else {
            std::fprintf(stderr, "teleaid demo: --layout: \"%s\" is not one of centre, wrist, paper\n%s",
                         layout_name.c_str(), kDemoHelp);
            return 2;
        }
    }
    if (config.display.layout == DisplayParams::Layout::paper) {
        // The paper's operator screen (§6.2): the synthetic scene camera watching the same tour.
        SceneSourceParams& sc = config.scene_source;
        sc.enabled = true;
        sc.source.kind = SourceParams::Kind::synthetic;
        sc.source.trajectory = config.source.trajectory;
        sc.source.paced = true;
        sc.source.frames = 0;
    }
    config.source.frames = static_cast<int>(args.frames);
    config.source.prerender = static_cast<int>(args.frames);
    config.source.live = true;
    config.source.paced = true;
    if (config.display.kind == DisplayParams::Kind::file) config.display.file = args.out + "/framebuffer.raw";
    return std::nullopt;
}

LiveOptions demo_options(const DemoArgs& args) {
    LiveOptions options;
    options.mode = Pipeline::Mode::kLive;
    options.display = true;
    options.log_path = args.out + "/replay.jsonl";
    if (args.video) options.record_y4m = args.out + "/screen.y4m";
    options.snapshot_dir = args.out;
    options.snapshot_every = static_cast<int>(args.every);
    options.telemetry_destinations = args.telemetry;
    return options;
}

// The run's summary, one JSON object.
std::string demo_summary(const PipelineStats& st, const TruthSink& truth, const std::string& out) {
    char summary[1024];
    std::snprintf(summary, sizeof summary,
                  "{\"frames\": %llu, \"shown\": %llu, \"dropped\": %llu, \"found\": %llu, "
                  "\"visible_frames\": %llu, \"found_when_visible\": %llu, \"wrong_poses\": %llu, "
                  "\"translation_err_mm\": {\"p50\": %.4f, \"p95\": %.4f}, \"rotation_err_deg\": {\"p50\": %.4f, "
                  "\"p95\": %.4f}, \"process_us\": {\"p50\": %.1f, \"p99\": %.1f}, "
                  "\"latency_us\": {\"p50\": %.1f, \"p99\": %.1f}, \"out\": \"%s\"}",
                  static_cast<unsigned long long>(st.captured), static_cast<unsigned long long>(st.shown),
                  static_cast<unsigned long long>(st.dropped_source + st.dropped_vision + st.dropped_display),
                  static_cast<unsigned long long>(truth.found), static_cast<unsigned long long>(truth.visible_frames),
                  static_cast<unsigned long long>(truth.found_visible), static_cast<unsigned long long>(truth.wrong),
                  percentile(truth.translation_mm, 0.5), percentile(truth.translation_mm, 0.95),
                  percentile(truth.rotation_deg, 0.5), percentile(truth.rotation_deg, 0.95),
                  percentile(truth.process_us, 0.5), percentile(truth.process_us, 0.99),
                  percentile(truth.latency_us, 0.5), percentile(truth.latency_us, 0.99), out.c_str());
    return summary;
}

}  // namespace

int cmd_demo(int argc, char** argv) {
    DemoArgs args;
    if (const std::optional<int> status = read_demo_args(argc, argv, args)) return *status;
    const std::string& out = args.out;
    auto loaded = config_or_default(args.config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid demo: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    std::error_code ec;
    std::filesystem::create_directories(out, ec);
    if (ec) {
        std::fprintf(stderr, "teleaid demo: %s: cannot create: %s\n", out.c_str(), ec.message().c_str());
        return 1;
    }
    if (const std::optional<int> status = configure_demo(args, config)) return *status;

    std::fprintf(stderr, "teleaid demo: rendering %d frames of the '%s' trajectory...\n", config.source.frames,
                 config.source.trajectory.c_str());
    auto session = LiveSession::create(config, demo_options(args));
    if (!session) {
        std::fprintf(stderr, "teleaid demo: %s\n", session.message().c_str());
        return 1;
    }
    LiveSession& s = **session;
    Goal goal = make_goal(Trajectory::goal_pose(), config.camera, config.target, std::time(nullptr));
    goal.name = "approach-goal";
    s.vision().set_goal(goal);
    TruthSink truth(s.source());
    // The truth sink rides along with the others (it is only read after the run).
    LiveSession::add_sink(s, &truth);
    std::fprintf(stderr, "teleaid demo: running the pipeline at %d fps...\n", config.source.fps);
    if (Result<void> r = s.start(); !r.ok()) {
        std::fprintf(stderr, "teleaid demo: %s\n", r.message().c_str());
        return 1;
    }
    s.wait_finished();
    s.stop();
    const std::string summary = demo_summary(s.pipeline().stats(), truth, out);
    std::printf("%s\n", summary.c_str());
    if (const TelemetrySink* t = s.telemetry())
        std::fprintf(stderr, "teleaid demo: telemetry: %s\n", t->summary().c_str());
    if (std::FILE* f = std::fopen((out + "/summary.json").c_str(), "w")) {
        std::fprintf(f, "%s\n", summary.c_str());
        std::fclose(f);
    }
    std::fprintf(stderr, "teleaid demo: pictures in %s/screen_*.png%s\n", out.c_str(),
                 args.video ? ", video screen.y4m" : "");
    return truth.wrong == 0 ? 0 : 3;
}

}  // namespace teleaid::app
