// teleaid run: the service on the wrist-camera box (docs/DESIGN.md "Threads"). The main thread does
// the housekeeping: signals, sd_notify (READY, STATUS, WATCHDOG, STOPPING), goal and state
// files; the input thread turns button presses into commands; the pipeline's three threads do
// the rest.
#include <signal.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <memory>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "commands.hpp"
#include "live_session.hpp"
#include "options.hpp"
#include "teleaid/capture/backoff.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/devices/make_command_source.hpp"
#include "teleaid/goal/goal_store.hpp"
#include "teleaid/pipeline/state_file.hpp"
#include "teleaid/service/logging.hpp"
#include "teleaid/service/notifier.hpp"

namespace teleaid::app {
namespace {

const char* kRunHelp =
    "usage: teleaid run --config FILE [--log OUT.jsonl] [--snapshot FILE.png] [--telemetry HOST:PORT]...\n"
    "The service: the camera ([source]), the tracker, the operator's screen ([display]) and the\n"
    "button panel ([buttons]), with the goal and the operator's settings kept in [goal]'s files.\n"
    "Under systemd (Type=notify) it sends READY=1 once frames reach the screen, STATUS= with the\n"
    "tracker state and frame rate, WATCHDOG=1 only while frames flow, STOPPING=1 on the way out.\n"
    "Signals: SIGTERM/SIGINT stop cleanly (stream off, screen restored, state saved); SIGHUP reloads\n"
    "the config (or keeps the old one and says why); SIGUSR1 stalls the vision thread (testing the\n"
    "watchdog). A camera or framebuffer missing at start is retried with backoff.\n"
    "options: --log FILE   one JSON line per frame shown (as `teleaid replay`)\n"
    "         --snapshot F where the panel's snapshot command writes (default /tmp/teleaid-snapshot.png)\n"
    "         --telemetry HOST:PORT  a UDP datagram per frame to HOST:PORT, beside [telemetry]'s (repeatable)\n";

// Waits for one of the blocked signals for up to `ms`; 0 when none came.
int wait_signal(const sigset_t& set, int ms) {
    timespec ts{ms / 1000, (ms % 1000) * 1'000'000L};
    const int sig = sigtimedwait(&set, nullptr, &ts);
    return sig > 0 ? sig : 0;
}

std::string status_text(const PipelineStats& st, double fps) {
    const char* state = "not tracking";
    if (st.state == TrackerState::kAcquire) state = "acquiring";
    if (st.state == TrackerState::kTrack) state = st.degraded ? "tracking (degraded)" : "tracking";
    if (st.state != TrackerState::kNotTracking && !st.found) state = "target lost, acquiring";
    char buf[160];
    std::snprintf(buf, sizeof buf, "%s, %.1f fps, %llu dropped, %llu camera errors", state, fps,
                  static_cast<unsigned long long>(st.dropped_source + st.dropped_vision + st.dropped_display),
                  static_cast<unsigned long long>(st.source_errors));
    return buf;
}

// The button panel on its own thread: presses become commands in the pipeline's ring.
class InputThread {
public:
    InputThread(std::unique_ptr<CommandSource> source, Pipeline& pipeline)
        : source_(std::move(source)), pipeline_(pipeline) {
        if (!source_) return;
        if (Result<void> r = source_->start(); !r.ok()) spdlog::warn("buttons: {}", r.message());
        thread_ = std::thread([this] { loop(); });
    }
    ~InputThread() {
        if (!source_) return;
        stop_.store(true);
        source_->wake();
        thread_.join();
        source_->stop();
    }

private:
    void loop() {
        std::vector<CommandEvent> events;
        events.reserve(64);
        bool reported = false;
        while (!stop_.load()) {
            events.clear();
            const Result<WaitStatus> w = source_->wait(500, events);
            for (const CommandEvent& e : events) {
                spdlog::debug("buttons: {}", to_string(e.command));
                if (!pipeline_.post_command(e)) spdlog::warn("buttons: command queue full, '{}' dropped", to_string(e.command));
            }
            if (!w.ok()) {
                if (!reported) spdlog::error("buttons: {}", w.message());
                reported = true;
                std::this_thread::sleep_for(std::chrono::milliseconds(200));
                continue;
            }
            reported = false;
            if (*w == WaitStatus::kEnd) return;
        }
    }
    std::unique_ptr<CommandSource> source_;
    Pipeline& pipeline_;
    std::atomic<bool> stop_{false};
    std::thread thread_;
};

// The operator's settings and goal from [goal]'s files (warnings for what is refused).
OperatorState load_operator_state(const Config& config, const GoalStore& store) {
    OperatorState st = initial_operator_state(config);
    if (!config.goal.state_file.empty()) {
        if (Result<void> r = load_state_file(config.goal.state_file, st); !r.ok())
            spdlog::warn("state: {} (the config's settings are used)", r.message());
    }
    if (!config.goal.file.empty()) {
        if (auto g = store.load_goal(); g.ok()) {
            spdlog::info("goal: '{}' loaded from {}", g->name, config.goal.file);
            st.goal = std::move(g).value();
        } else {
            spdlog::warn("goal: {}", g.message());
        }
    }
    return st;
}

void handle(const HousekeepingRequest& r, const GoalStore& store, LiveSession& session) {
    using K = HousekeepingRequest::Kind;
    switch (r.kind) {
        case K::kLog:
            if (!r.message.empty()) spdlog::info("panel: {}", r.message);
            return;
        case K::kSaveState:
            spdlog::info("panel: {}", r.message);
            if (!store.params().state_file.empty())
                if (Result<void> w = save_state_file(store.params().state_file, r.state); !w.ok())
                    spdlog::error("state: {}", w.message());
            return;
        case K::kSaveGoal:
            spdlog::info("panel: {}", r.message);
            if (!r.state.goal) return;
            if (store.params().file.empty()) {
                spdlog::warn("goal: no [goal] file configured: '{}' not saved", r.state.goal->name);
                return;
            }
            if (Result<void> w = store.save_goal(*r.state.goal); !w.ok()) {
                spdlog::error("goal: {}", w.message());
            } else {
                spdlog::info("goal: '{}' saved to {}", r.state.goal->name, store.params().file);
            }
            return;
        case K::kLoadGoal:
        case K::kNextGoal: {
            spdlog::info("panel: {}", r.message);
            std::vector<std::string> skipped;
            auto g = r.kind == K::kLoadGoal ? store.load_goal()
                                            : store.next_goal(r.state.goal ? r.state.goal->name : "", &skipped);
            for (const auto& s : skipped) spdlog::warn("goal: skipped {}", s);
            if (!g.ok()) {
                spdlog::error("goal: {} (the previous goal stays)", g.message());
                return;
            }
            spdlog::info("goal: '{}' loaded", g->name);
            if (!session.pipeline().post_goal(std::optional<Goal>(std::move(g).value())))
                spdlog::warn("goal: vision queue full, try again");
            return;
        }
        case K::kSnapshot:
            spdlog::info("panel: {}", r.message);
            if (DisplaySink* d = session.display()) d->request_snapshot();
            return;
    }
}

// Creates and starts the session, retrying with backoff (a camera or screen missing at start).
// Null when a stop signal came first.
std::unique_ptr<LiveSession> start_session(const Config& config, const LiveOptions& options, const sigset_t& signals,
                                           bool& stop) {
    Backoff backoff(config.source.reopen_min_ms, config.source.reopen_max_ms);
    bool reported = false;
    for (;;) {
        auto s = LiveSession::create(config, options);
        Result<void> started = s.ok() ? (*s)->start() : Result<void>(s.error());
        if (started.ok()) {
            if (reported) spdlog::info("started after retrying");
            return std::move(s).value();
        }
        if (!reported)
            spdlog::error("cannot start: {} (retrying every {}..{} ms)", started.message(), backoff.min_ms(),
                          backoff.max_ms());
        reported = true;
        const int sig = wait_signal(signals, backoff.next_wait_ms());
        if (sig == SIGTERM || sig == SIGINT) {
            stop = true;
            return nullptr;
        }
    }
}

}  // namespace

int cmd_run(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.flag("--help") || opt.flag("-h")) {
        std::fputs(kRunHelp, stdout);
        return 0;
    }
    const std::string config_path = opt.value("--config");
    const std::string log_path = opt.value("--log");
    const std::string snapshot = opt.value("--snapshot", "/tmp/teleaid-snapshot.png");
    const std::vector<std::string> telemetry = opt.values("--telemetry");
    if (config_path.empty() || !opt.rest().empty()) {
        std::fputs(kRunHelp, stderr);
        return 2;
    }
    auto loaded = load_config(config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid run: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    setup_logging(config.service.log_level);
    for (const std::string& w : config.warnings) spdlog::warn("{}", w);
    // A telemetry destination that does not parse, resolve or open is the config's error, not
    // a device to wait for: refused here rather than retried with the camera.
    if (Result<void> t = check_telemetry(telemetry_params(config, telemetry)); !t.ok()) {
        spdlog::error("{}", t.message());
        return 1;
    }
    spdlog::info("teleaid {} starting with {}", TELEAID_VERSION, config_path);

    // Signals are taken synchronously by the main thread; every thread started from here on
    // inherits the mask.
    sigset_t signals;
    sigemptyset(&signals);
    for (int s : {SIGTERM, SIGINT, SIGHUP, SIGUSR1}) sigaddset(&signals, s);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    if (config.pipeline.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        spdlog::warn("pipeline: mlockall failed: {} (running without locked memory)", std::strerror(errno));

    ServiceNotifier notifier;
    LiveOptions options;
    options.mode = Pipeline::Mode::kLive;
    options.display = true;
    options.log_path = log_path;
    options.telemetry_destinations = telemetry;
    bool stop = false;
    int exit_status = 0;
    while (!stop) {
        GoalStore store(config.goal, config.camera, config.target);
        const OperatorState initial = load_operator_state(config, store);
        std::unique_ptr<LiveSession> session = start_session(config, options, signals, stop);
        if (!session) break;
        // The goal and settings were read before the threads started; vision owns them from here.
        session->vision().set_state(initial);
        if (DisplaySink* d = session->display()) d->snapshot_path(snapshot);
        auto input = make_command_source(config.input);
        if (!input) spdlog::error("buttons: {} (running without the panel)", input.message());
        InputThread buttons(input.ok() ? std::move(input).value() : nullptr, session->pipeline());
        spdlog::info("running: {} → {}", session->source().describe(),
                     session->framebuffer() ? session->framebuffer()->name() : std::string("no display"));

        bool ready = false, reload = false;
        std::int64_t last_status_ns = 0;
        std::uint64_t last_shown = 0;
        double fps = 0.0;
        const std::int64_t watchdog_ns =
            notifier.watchdog_usec() ? static_cast<std::int64_t>(notifier.watchdog_usec()) * 1000 : 2'000'000'000;
        const int tick_ms = std::clamp(static_cast<int>(watchdog_ns / 4'000'000), 20, 250);
        while (!stop && !reload) {
            const int sig = wait_signal(signals, tick_ms);
            if (sig == SIGTERM || sig == SIGINT) {
                spdlog::info("stopping ({})", sig == SIGTERM ? "SIGTERM" : "SIGINT");
                stop = true;
                break;
            }
            if (sig == SIGHUP) {
                auto fresh = load_config(config_path);
                Result<void> fresh_telemetry =
                    fresh ? check_telemetry(telemetry_params(*fresh, telemetry)) : Result<void>();
                if (!fresh) {
                    spdlog::error("reload: keeping the running config: {}", fresh.message());
                } else if (!fresh_telemetry.ok()) {
                    spdlog::error("reload: keeping the running config: {}", fresh_telemetry.message());
                } else {
                    spdlog::info("reload: {} read, restarting the pipeline", config_path);
                    notifier.reloading();
                    config = std::move(fresh).value();
                    setup_logging(config.service.log_level);
                    reload = true;
                }
            }
            if (sig == SIGUSR1) {
                spdlog::warn("SIGUSR1: stalling the vision thread (watchdog test)");
                session->pipeline().set_vision_delay_us(60'000'000);
            }
            HousekeepingRequest request;
            while (session->pipeline().poll_housekeeping(request)) handle(request, store, *session);

            const PipelineStats st = session->pipeline().stats();
            if (st.finished) {
                // Only a file source ends (a live camera is reopened by its source): the
                // service stops with it, non-zero when the file was damaged.
                if (st.source_failed) {
                    spdlog::error("stopping: {}", session->pipeline().source_error());
                    exit_status = 1;
                } else {
                    spdlog::info("stopping: {} ended", session->source().describe());
                }
                stop = true;
                break;
            }
            const std::int64_t now = monotonic_ns();
            if (!ready && st.shown > 0) {
                ready = true;
                notifier.ready();
                spdlog::info("ready: frames reach the screen");
            }
            // Frames flow to the screen, or the camera is away and capture is alive looking for it
            // (the display then says so): a pipeline stuck anywhere stops the pings.
            const bool flowing = st.last_shown_ns > 0 && now - st.last_shown_ns < watchdog_ns / 2;
            const bool camera_away = now - st.last_captured_ns > watchdog_ns / 2 && now - st.capture_alive_ns < watchdog_ns / 4;
            if (ready && (flowing || camera_away)) notifier.watchdog();
            if (now - last_status_ns >= static_cast<std::int64_t>(config.service.status_interval_ms) * 1'000'000) {
                if (last_status_ns > 0)
                    fps = static_cast<double>(st.shown - last_shown) * 1e9 / static_cast<double>(now - last_status_ns);
                last_shown = st.shown;
                last_status_ns = now;
                notifier.status(status_text(st, fps));
            }
        }
        if (stop) notifier.stopping();
        session->stop();
        // The threads are joined: the vision stage's state can be read.
        const OperatorState saved = session->vision().state();
        if (!config.goal.state_file.empty())
            if (Result<void> w = save_state_file(store.params().state_file, saved); !w.ok())
                spdlog::error("state: {}", w.message());
        const PipelineStats st = session->pipeline().stats();
        spdlog::info("stopped: {} frames shown, {} dropped, {} camera errors", st.shown,
                     st.dropped_source + st.dropped_vision + st.dropped_display, st.source_errors);
        if (const TelemetrySink* t = session->telemetry()) spdlog::info("telemetry: {}", t->summary());
    }
    return exit_status;
}

}  // namespace teleaid::app
