// teleaid replay --config FILE --log OUT.jsonl SOURCE  (docs/DESIGN.md "teleaid replay")
#include <sys/stat.h>

#include <chrono>
#include <cstdio>
#include <ctime>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "cmd_run_trials.hpp"
#include "commands.hpp"
#include "input_thread.hpp"
#include "live_session.hpp"
#include "options.hpp"
#include "teleaid/capture/frame_pool.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/devices/make_command_source.hpp"
#include "teleaid/image/y4m.hpp"
#include "teleaid/input/scripted_input.hpp"
#include "teleaid/pipeline/housekeeper.hpp"
#include "teleaid/service/unit_directories.hpp"

namespace teleaid::app {
namespace {

// Bounds for --frames: a synthetic replay is never endless, and prerendered frames fit in memory.
constexpr long long kMaxSyntheticFrames = 10'000'000;
constexpr double kMaxPrerenderGiB = 2.0;

const char* kReplayHelp =
    "usage: teleaid replay --config FILE --log OUT.jsonl [options] SEQUENCE.y4m | PGM_DIR\n"
    "       teleaid replay --config FILE --log OUT.jsonl --source synthetic [--trajectory NAME] [--frames N]\n"
    "Runs the live pipeline and the tracker state machine (the service's code) on a recording and\n"
    "writes one JSON object per frame: frame, sequence, state (not_tracking|acquire|track), found,\n"
    "points_px, T_camera_target, reprojection_rms_px, degraded, process_us (vision time),\n"
    "latency_us (capture timestamp to end of vision), stage_us, and for the synthetic camera its\n"
    "truth (truth_T_camera_target, truth_rings_visible). Every frame of the file is processed.\n"
    "options:\n"
    "  --log FILE         the per-frame log ('-' for stdout)\n"
    "  --out OUT.y4m      the composed operator screen as 4:2:0 video\n"
    "  --snapshots DIR    a PNG of the screen every --every N frames (default 30)\n"
    "  --fast             files flat out instead of at their frame rate (latency then includes queueing)\n"
    "  --source synthetic the synthetic camera ([source] trajectory, or --trajectory NAME:\n"
    "                     approach, sweep, exit, occluder, tour, still), --frames N (default 300)\n"
    "  --goal-to-approach the goal is the approach trajectory's goal pose (pose error in the log)\n"
    "  --panel            the config's [buttons] (a script, say) drive the replay as they drive the\n"
    "                     service, with [goal]'s files: state and goal read at start, saves written,\n"
    "                     the state written at the end (exit 1 when a save fails); a snapshot goes\n"
    "                     where `run` puts it ([service] snapshot_file), with --out or --snapshots\n"
    "  --scene SCENE.y4m  the scene camera's recording (4:2:0 colour or mono), played frame for frame\n"
    "                     beside the wrist one, composed as [display] layout \"paper\" (--out, --snapshots)\n"
    "  --buttons SCRIPT   panel presses from a script (input/scripted_input.hpp's format) on the\n"
    "                     recording's clock: time 0 is frame 0, frame k is at k/fps. trial_start and\n"
    "                     trial_done take effect at their time exactly ([trials]: the results CSV);\n"
    "                     other commands as soon as they are read\n"
    "  --telemetry HOST:PORT  a UDP datagram per frame to HOST:PORT as well (repeatable; README\n"
    "                     \"Telemetry\"), beside the config's [telemetry] destinations\n";

// The command line of `teleaid replay`.
struct ReplayArgs {
    std::string config_path, log_path, out_y4m, snapshots, source_kind, trajectory, buttons_script, scene_y4m;
    bool fast = false, goal_to_approach = false, panel = false;
    std::vector<std::string> telemetry;
    long long every = 30, frames = 300;
    std::vector<std::string> rest;
};

// Reads the command line into `args`; an exit status when the command ends here (its help, or
// a bad option, said on stderr).
std::optional<int> read_replay_args(int argc, char** argv, ReplayArgs& args) {
    Options opt(argc, argv);
    if (opt.printed_help(kReplayHelp)) return 0;
    args.config_path = opt.value("--config");
    args.log_path = opt.value("--log");
    args.out_y4m = opt.value("--out");
    args.snapshots = opt.value("--snapshots");
    args.source_kind = opt.value("--source");
    args.trajectory = opt.value("--trajectory");
    args.fast = opt.flag("--fast");
    args.goal_to_approach = opt.flag("--goal-to-approach");
    args.panel = opt.flag("--panel");
    args.telemetry = opt.values("--telemetry");
    args.buttons_script = opt.value("--buttons");
    args.scene_y4m = opt.value("--scene");
    auto every = opt.integer("--every", 30, 1, 1'000'000),
         frames = opt.integer("--frames", 300, 1, kMaxSyntheticFrames);
    if (!every || !frames) {
        std::fprintf(stderr, "teleaid replay: %s\n", (!every ? every : frames).message().c_str());
        return 2;
    }
    args.every = *every;
    args.frames = *frames;
    args.rest = opt.rest();
    const bool synthetic = args.source_kind == "synthetic";
    if (args.config_path.empty() || args.log_path.empty() || (args.rest.size() != 1 && !synthetic) ||
        (args.rest.size() > 0 && synthetic) || (!args.source_kind.empty() && !synthetic)) {
        std::fputs(kReplayHelp, stderr);
        return 2;
    }
    return std::nullopt;
}

// The config's [source] made the replay's: the synthetic camera seeing every frame, or the
// recording named. An exit status when that cannot be.
std::optional<int> set_replay_source(const ReplayArgs& args, Config& config) {
    SourceParams& src = config.source;
    if (args.source_kind == "synthetic") {
        src.kind = SourceParams::Kind::synthetic;
        if (!args.trajectory.empty()) src.trajectory = args.trajectory;
        src.frames = static_cast<int>(args.frames);
        src.live = false;  // a replay sees every frame
        src.prerender = args.fast ? 0 : src.frames;
        const double prerender_gib =
            static_cast<double>(src.prerender) * config.camera.width * config.camera.height / (1u << 30);
        if (prerender_gib > kMaxPrerenderGiB) {
            std::fprintf(stderr,
                         "teleaid replay: --frames %lld would prerender %.1f GiB of frames (at most %.0f): use --fast "
                         "(each frame rendered when grabbed) or fewer frames\n",
                         args.frames, prerender_gib, kMaxPrerenderGiB);
            return 2;
        }
    } else {
        struct stat st {};
        if (stat(args.rest[0].c_str(), &st) != 0) {
            std::fprintf(stderr, "teleaid replay: %s: no such file or directory\n", args.rest[0].c_str());
            return 1;
        }
        src.kind = S_ISDIR(st.st_mode) ? SourceParams::Kind::pgm_dir : SourceParams::Kind::y4m;
        src.path = args.rest[0];
    }
    src.paced = !args.fast;
    return std::nullopt;
}

// --buttons: the script's presses on the recording's clock.
Result<std::unique_ptr<ScriptedInput>> load_button_script(const std::string& path, const Config& config) {
    auto map = ButtonMap::from_bindings(config.input.bindings);
    if (!map) return map.error();
    ScriptedInput::Options so;
    so.realtime = false;
    so.start_ns = 0;  // script time = recording time
    return ScriptedInput::from_file(path, std::move(map).value(),
                                    DebounceParams{config.input.debounce_ms, config.input.long_press_ms}, so);
}

LiveOptions replay_options(const ReplayArgs& args) {
    LiveOptions options;
    options.mode = Pipeline::Mode::kLossless;
    options.display = !args.out_y4m.empty() || !args.snapshots.empty();
    options.log_path = args.log_path;
    options.record_y4m = args.out_y4m;
    options.snapshot_dir = args.snapshots;
    options.snapshot_every = static_cast<int>(args.every);
    options.scene_y4m = args.scene_y4m;
    options.telemetry_destinations = args.telemetry;
    return options;
}

// The recording's frame rate: the clock of scripted presses and of trial times (the file is
// known to be a regular Y4M file once the session has been made).
double recording_fps(const SourceParams& src) {
    double fps = src.fps;
    if (src.kind == SourceParams::Kind::y4m) {
        if (auto reader = Y4mReader::open(src.path); reader.ok() && (*reader)->header().fps_num > 0)
            fps = static_cast<double>((*reader)->header().fps_num) / (*reader)->header().fps_den;
    }
    return fps;
}

// Posts every press of the script to the running pipeline; false (said on stderr) when the
// script cannot start. Not in real time: every press is read at once, stamped with its script
// time.
bool post_script(ScriptedInput& script, LiveSession& s) {
    if (Result<void> r = script.start(); !r.ok()) {
        std::fprintf(stderr, "teleaid replay: %s\n", r.message().c_str());
        return false;
    }
    std::vector<CommandEvent> events;
    for (;;) {
        events.clear();
        const Result<WaitStatus> w = script.wait(0, events);
        for (const CommandEvent& e : events)
            while (!s.pipeline().post_command(e) && !s.pipeline().stats().finished)
                std::this_thread::sleep_for(std::chrono::milliseconds(1));
        if (!w.ok()) {
            std::fprintf(stderr, "teleaid replay: %s\n", w.message().c_str());
            break;
        }
        if (*w == WaitStatus::kEnd) break;
    }
    return true;
}

// --panel: the config's buttons drive the replay to its end, the housekeeper doing the saves
// as in the service; then the session stops. Whether every save was written; nullopt (said on
// stderr) when the buttons cannot be opened.
std::optional<bool> run_with_panel(const Config& config, LiveSession& s, Housekeeper& housekeeper) {
    auto input = make_command_source(config.input);
    if (!input) {
        std::fprintf(stderr, "teleaid replay: --panel: %s\n", input.message().c_str());
        return std::nullopt;
    }
    bool saved_all = true;
    auto buttons = std::make_unique<InputThread>(std::move(input).value(), s.pipeline());
    while (!s.pipeline().stats().finished) {
        saved_all = housekeeper.drain(s.pipeline(), true) && saved_all;
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    buttons.reset();
    s.stop();
    saved_all = housekeeper.drain(s.pipeline(), false) && saved_all;
    saved_all = housekeeper.save_final(s.vision().state()) && saved_all;
    return saved_all;
}

// What the stopped replay says on stderr, and its exit status.
int report_replay(LiveSession& s, TrialSession* trial_session, bool saved_all) {
    bool trials_written = true;
    if (trial_session) {
        // The threads are joined: presses after the last frame are applied to what was seen.
        trial_session->recorder().finish();
        trials_written = trial_session->drain();
        std::fprintf(stderr, "teleaid replay: %d trials recorded to %s\n", trial_session->recorded(),
                     trial_session->results_path().c_str());
    }
    const PipelineStats st = s.pipeline().stats();
    std::fprintf(stderr, "teleaid replay: %llu frames, %llu shown, %llu source errors\n",
                 static_cast<unsigned long long>(st.captured), static_cast<unsigned long long>(st.shown),
                 static_cast<unsigned long long>(st.source_errors));
    if (const TelemetrySink* t = s.telemetry())
        std::fprintf(stderr, "teleaid replay: telemetry: %s\n", t->summary().c_str());
    // A damaged recording ends the replay: what came before it was shown and logged.
    if (s.pipeline().source_failed()) {
        std::fprintf(stderr, "teleaid replay: %s\n", s.pipeline().source_error().c_str());
        return 1;
    }
    if (!saved_all) {
        std::fprintf(stderr, "teleaid replay: the operator's state or a goal was not saved\n");
        return 1;
    }
    return trials_written ? 0 : 1;
}

}  // namespace

int cmd_replay(int argc, char** argv) {
    ReplayArgs args;
    if (const std::optional<int> status = read_replay_args(argc, argv, args)) return *status;
    auto loaded = load_config(args.config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid replay: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    if (const std::optional<int> status = set_replay_source(args, config)) return *status;

    std::unique_ptr<ScriptedInput> script;
    if (!args.buttons_script.empty()) {
        auto loaded_script = load_button_script(args.buttons_script, config);
        if (!loaded_script) {
            std::fprintf(stderr, "teleaid replay: %s\n", loaded_script.message().c_str());
            return 1;
        }
        script = std::move(loaded_script).value();
    }
    std::unique_ptr<TrialSession> trial_session;  // before the session, which borrows its recorder
    auto session = LiveSession::create(config, replay_options(args));
    if (!session) {
        std::fprintf(stderr, "teleaid replay: %s\n", session.message().c_str());
        return 1;
    }
    LiveSession& s = **session;
    // --panel: the service's housekeeping (pipeline/housekeeper.hpp) and button thread.
    std::optional<Housekeeper> housekeeper;
    if (args.panel) {
        housekeeper.emplace(goal_store(config));
        s.vision().set_state(housekeeper->load_at_start(initial_operator_state(config)));
        if (DisplaySink* d = s.display()) {
            d->snapshot_path(snapshot_file(config.service));
            housekeeper->on_snapshot([d] { d->request_snapshot(); });
        }
    }
    auto trials = TrialSession::create(config, TrialRecorderParams::Clock::kRecording,
                                       period_ns_of(recording_fps(config.source)));
    if (!trials) {
        std::fprintf(stderr, "teleaid replay: %s\n", trials.message().c_str());
        return 1;
    }
    trial_session = std::move(trials).value();

    if (args.goal_to_approach) {
        Goal g = make_goal(Trajectory::goal_pose(), config.camera, config.target, std::time(nullptr));
        g.name = "approach-goal";
        s.vision().set_goal(g);
    }
    if (trial_session) s.vision().set_trial_recorder(&trial_session->recorder());
    if (Result<void> r = s.start(); !r.ok()) {
        std::fprintf(stderr, "teleaid replay: %s\n", r.message().c_str());
        return 1;
    }
    if (script && !post_script(*script, s)) return 1;
    bool saved_all = true;
    if (housekeeper) {
        const std::optional<bool> saved = run_with_panel(config, s, *housekeeper);
        if (!saved) return 1;
        saved_all = *saved;
    } else {
        s.wait_finished();
        s.stop();
    }
    return report_replay(s, trial_session.get(), saved_all);
}

}  // namespace teleaid::app
