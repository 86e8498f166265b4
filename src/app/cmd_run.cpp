// teleaid run: the service on the wrist-camera box (docs/DESIGN.md "Threads"). The main thread does
// the housekeeping: signals, sd_notify (READY, STATUS, WATCHDOG, STOPPING), goal and state
// files; the input thread turns button presses into commands; the pipeline's three threads do
// the rest.
#include <signal.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <optional>
#include <vector>

#include <spdlog/spdlog.h>

#include "cmd_run_trials.hpp"
#include "commands.hpp"
#include "config_check.hpp"
#include "config_option.hpp"
#include "input_thread.hpp"
#include "live_session.hpp"
#include "options.hpp"
#include "service_metrics.hpp"
#include "teleaid/capture/backoff.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/devices/make_command_source.hpp"
#include "teleaid/pipeline/housekeeper.hpp"
#include "teleaid/service/logging.hpp"
#include "teleaid/service/notifier.hpp"
#include "teleaid/service/unit_directories.hpp"

namespace teleaid::app {
namespace {

const char* kRunHelp =
    "usage: teleaid run [--config FILE] [--log OUT.jsonl] [--snapshot FILE.png] [--telemetry HOST:PORT]...\n"
    "The service: the camera ([source]), the tracker, the operator's screen ([display]) and the\n"
    "button panel ([buttons]), with the goal and the operator's settings kept in [goal]'s files.\n"
    "Under systemd (Type=notify) it sends READY=1 once frames reach the screen, STATUS= with the\n"
    "tracker state and frame rate, WATCHDOG=1 only while frames flow, STOPPING=1 on the way out.\n"
    "Signals, in every state: SIGTERM/SIGINT stop cleanly (stream off, screen restored, the goal\n"
    "saves asked for and the state written; exit 1 if the state cannot be written); SIGHUP reloads\n"
    "the config: one that `check-config` refuses is refused and the running session stays; one that\n"
    "then cannot start on the devices gives way to the previous config again. SIGUSR1 stalls the\n"
    "vision thread (testing the watchdog). A camera or framebuffer missing at start is retried with\n"
    "backoff (SIGHUP then re-reads the config). With [service] metrics_file it rewrites that file\n"
    "every metrics_interval_ms with its counters in Prometheus' text format (README \"Metrics\").\n"
    "options: --config F   the config (default /etc/teleaid/teleaid.toml, which must then exist)\n"
    "         --log FILE   one JSON line per frame shown (as `teleaid replay`)\n"
    "         --snapshot F where the panel's snapshot command writes (default [service] snapshot_file, or\n"
    "                      snapshot.png in $STATE_DIRECTORY, else $RUNTIME_DIRECTORY, else /tmp/teleaid-snapshot.png)\n"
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

// Every problem check-config would report for `config`, as one line for the log.
std::string refusal(const Config& config) {
    std::string text;
    for (const auto& list : {check_startable(config), check_named_files(config)})
        for (const std::string& p : list) text += (text.empty() ? "" : "; ") + p;
    return text;
}

enum class Wake { kNone, kStop, kReload, kStall };

// Waits up to `ms` for a signal and says what it asks for.
Wake wait_wake(const sigset_t& signals, int ms) {
    const int sig = wait_signal(signals, ms);
    if (sig == SIGTERM || sig == SIGINT) {
        spdlog::info("stopping ({})", sig == SIGTERM ? "SIGTERM" : "SIGINT");
        return Wake::kStop;
    }
    if (sig == SIGHUP) return Wake::kReload;
    if (sig == SIGUSR1) return Wake::kStall;
    return Wake::kNone;
}

// Reads and checks the config again for a reload; nullopt (and the reason logged) when refused.
std::optional<Config> reread(const std::string& path, const std::vector<std::string>& telemetry) {
    auto fresh = load_config(path);
    if (!fresh) {
        spdlog::error("reload: refused, keeping the running config: {}", fresh.message());
        return std::nullopt;
    }
    if (const std::string why = refusal(*fresh); !why.empty()) {
        spdlog::error("reload: refused, keeping the running config: {}: {}", path, why);
        return std::nullopt;
    }
    if (Result<void> t = check_telemetry(telemetry_params(*fresh, telemetry)); !t.ok()) {
        spdlog::error("reload: refused, keeping the running config: {}", t.message());
        return std::nullopt;
    }
    return std::move(fresh).value();
}

// The command line of `teleaid run`.
struct RunArgs {
    std::string given_config, log_path, snapshot;
    std::vector<std::string> telemetry;
};

// The config the service starts with, read and checked (what cannot work whatever the devices
// do is refused now, not retried for ever); nullopt when refused, the reason printed or logged.
std::optional<Config> startup_config(const RunArgs& args, std::string& config_path) {
    const auto resolved = config_path_or_installed(args.given_config);
    if (!resolved) {
        std::fprintf(stderr, "teleaid run: %s\n", resolved.message().c_str());
        return std::nullopt;
    }
    config_path = *resolved;
    auto loaded = load_config(config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid run: %s\n", loaded.message().c_str());
        return std::nullopt;
    }
    Config config = std::move(loaded).value();
    setup_logging(config.service.log_level);
    for (const std::string& w : config.warnings) spdlog::warn("{}", w);
    // A telemetry destination that does not parse, resolve or open is the config's error, not
    // a device to wait for: refused here rather than retried with the camera.
    if (Result<void> t = check_telemetry(telemetry_params(config, args.telemetry)); !t.ok()) {
        spdlog::error("{}", t.message());
        return std::nullopt;
    }
    spdlog::info("teleaid {} starting with {}", TELEAID_VERSION, config_path);
    if (const auto problems = check_startable(config); !problems.empty()) {
        for (const std::string& p : problems) spdlog::error("{}: {}", config_path, p);
        return std::nullopt;
    }
    for (const std::string& p : check_named_files(config)) spdlog::warn("{}: {}", config_path, p);
    for (const std::string& p : check_scene_source(config)) spdlog::warn("{}: {}", config_path, p);
    return config;
}

// Signals are taken synchronously by the main thread; every thread started from here on
// inherits the mask. Every wait takes all four, so each is handled in every state.
sigset_t block_service_signals() {
    sigset_t signals;
    sigemptyset(&signals);
    for (int s : {SIGTERM, SIGINT, SIGHUP, SIGUSR1}) sigaddset(&signals, s);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);
    return signals;
}

// The running session's pulse to systemd and the metrics file: READY once frames reach the
// screen, WATCHDOG while they flow, STATUS every status_interval_ms.
class SessionPulse {
public:
    explicit SessionPulse(ServiceNotifier& notifier)
        : notifier_(notifier),
          watchdog_ns_(notifier.watchdog_usec() ? static_cast<std::int64_t>(notifier.watchdog_usec()) * 1000
                                                : 2'000'000'000),
          tick_ms_(std::clamp(static_cast<int>(watchdog_ns_ / 4'000'000), 20, 250)) {}
    int tick_ms() const { return tick_ms_; }

    void beat(const PipelineStats& st, std::int64_t now, int status_interval_ms) {
        if (!ready_ && st.shown > 0) {
            ready_ = true;
            notifier_.ready();
            spdlog::info("ready: frames reach the screen");
        }
        // Frames flow to the screen, or the camera is away and capture is alive looking for it
        // (the display then says so): a pipeline stuck anywhere stops the pings.
        const bool flowing = st.last_shown_ns > 0 && now - st.last_shown_ns < watchdog_ns_ / 2;
        const bool camera_away =
            now - st.last_captured_ns > watchdog_ns_ / 2 && now - st.capture_alive_ns < watchdog_ns_ / 4;
        if (ready_ && (flowing || camera_away)) notifier_.watchdog();
        if (now - last_status_ns_ >= static_cast<std::int64_t>(status_interval_ms) * 1'000'000) {
            if (last_status_ns_ > 0)
                fps_ = static_cast<double>(st.shown - last_shown_) * 1e9 / static_cast<double>(now - last_status_ns_);
            last_shown_ = st.shown;
            last_status_ns_ = now;
            notifier_.status(status_text(st, fps_));
        }
    }

private:
    ServiceNotifier& notifier_;
    std::int64_t watchdog_ns_;
    int tick_ms_;
    bool ready_ = false;
    std::int64_t last_status_ns_ = 0;
    std::uint64_t last_shown_ = 0;
    double fps_ = 0.0;
};

// The service across its sessions: one session per config, a reload stops it and starts the
// next; a session that cannot start is retried with backoff, or after a reload gives way to the
// config before.
class RunService {
public:
    RunService(Config config, std::string config_path, const RunArgs& args, const sigset_t& signals)
        : config_(std::move(config)),
          config_path_(std::move(config_path)),
          args_(args),
          signals_(signals),
          backoff_(config_.source.reopen_min_ms, config_.source.reopen_max_ms),
          metrics_sink_(meter_) {
        options_.mode = Pipeline::Mode::kLive;
        options_.display = true;
        options_.log_path = args.log_path;
        options_.telemetry_destinations = args.telemetry;
        metrics_.configure(config_.service);
    }

    int run() {
        while (!stop_) {
            Housekeeper housekeeper(goal_store(config_));
            // Trial mode ([trials]); declared before the session, which borrows its recorder.
            auto trials = TrialSession::create(config_, TrialRecorderParams::Clock::kCapture);
            if (!trials) spdlog::error("trials: {} (running without trial mode)", trials.message());
            const std::unique_ptr<TrialSession> trial_session = trials.ok() ? std::move(trials).value() : nullptr;
            if (trial_session && !retrying_) spdlog::info("trials: {}", trial_session->describe());
            auto created = LiveSession::create(config_, options_);
            // The goal and settings go to the vision stage before its thread starts; it owns them from then on.
            if (created.ok()) {
                (*created)->vision().set_state(housekeeper.load_at_start(initial_operator_state(config_)));
                LiveSession::add_sink(**created, &metrics_sink_);
                if (trial_session) (*created)->vision().set_trial_recorder(&trial_session->recorder());
            }
            Result<void> started = created.ok() ? (*created)->start() : Result<void>(created.error());
            if (!started.ok()) {
                after_failed_start(started);
                continue;
            }
            if (retrying_) spdlog::info("started after retrying");
            retrying_ = false;
            previous_.reset();
            backoff_.reset();
            std::unique_ptr<LiveSession> session = std::move(created).value();
            if (DisplaySink* d = session->display()) {
                const std::string snapshot_path =
                    args_.snapshot.empty() ? snapshot_file(config_.service) : args_.snapshot;
                spdlog::info("snapshots: {}", snapshot_path);
                d->snapshot_path(snapshot_path);
                housekeeper.on_snapshot([d] { d->request_snapshot(); });
            }
            auto input = make_command_source(config_.input);
            if (!input) spdlog::error("buttons: {} (running without the panel)", input.message());
            auto buttons =
                std::make_unique<InputThread>(input.ok() ? std::move(input).value() : nullptr, session->pipeline());
            spdlog::info("running: {} → {}", session->source().describe(),
                         session->framebuffer() ? session->framebuffer()->name() : std::string("no display"));
            serve(*session, housekeeper, trial_session.get());
            if (stop_) notifier_.stopping();
            // The panel first (nothing new comes in), then the pipeline.
            buttons.reset();
            finish(*session, housekeeper, trial_session.get());
            if (!stop_) notifier_.watchdog();  // a reload: stopped cleanly, the next session starts
        }
        return exit_status_;
    }

private:
    // Logging and metrics follow the config now in force.
    void adopt(Config config) {
        config_ = std::move(config);
        setup_logging(config_.service.log_level);
        metrics_.configure(config_.service);
    }

    // A session that did not start: back to the previous config after a reload, else (a camera
    // or screen missing) a wait with backoff, every signal still handled.
    void after_failed_start(const Result<void>& started) {
        if (previous_) {
            spdlog::error("reload: the new config cannot start: {}; going back to the previous config",
                          started.message());
            Config before = std::move(*previous_);
            previous_.reset();
            adopt(std::move(before));
            return;
        }
        if (!retrying_)
            spdlog::error("cannot start: {} (retrying every {}..{} ms)", started.message(), backoff_.min_ms(),
                          backoff_.max_ms());
        retrying_ = true;
        metrics_.update(monotonic_ns(), ended_, meter_);
        switch (wait_wake(signals_, backoff_.next_wait_ms())) {
            case Wake::kStop: stop_ = true; break;
            case Wake::kReload:
                if (auto fresh = reread(config_path_, args_.telemetry)) {
                    spdlog::info("reload: {} read, starting with it", config_path_);
                    adopt(std::move(*fresh));
                    ++ended_.reloads;
                    backoff_ = Backoff(config_.source.reopen_min_ms, config_.source.reopen_max_ms);
                    retrying_ = false;
                }
                break;
            case Wake::kStall: spdlog::warn("SIGUSR1: no pipeline running to stall"); break;
            case Wake::kNone: break;
        }
    }

    // Runs the session until a stop, a reload or the end of its source: signals, the
    // housekeeping, the trials, the pulse.
    void serve(LiveSession& session, Housekeeper& housekeeper, TrialSession* trial_session) {
        SessionPulse pulse(notifier_);
        bool reload = false;
        while (!stop_ && !reload) {
            switch (wait_wake(signals_, pulse.tick_ms())) {
                case Wake::kStop: stop_ = true; continue;
                case Wake::kReload:
                    if (auto fresh = reread(config_path_, args_.telemetry)) {
                        spdlog::info("reload: {} read, restarting the pipeline", config_path_);
                        notifier_.reloading();
                        // Frames flowed up to now; the restart's stop and its start (a camera
                        // opening) then each get a whole watchdog interval, not one for both.
                        notifier_.watchdog();
                        previous_ = std::move(config_);
                        adopt(std::move(*fresh));
                        ++ended_.reloads;
                        reload = true;
                    }
                    break;
                case Wake::kStall:
                    spdlog::warn("SIGUSR1: stalling the vision thread (watchdog test)");
                    session.pipeline().set_vision_delay_us(60'000'000);
                    break;
                case Wake::kNone: break;
            }
            (void)housekeeper.drain(session.pipeline(), true);
            if (trial_session) (void)trial_session->drain();

            const PipelineStats st = session.pipeline().stats();
            if (st.finished) {
                // Only a file source ends (a live camera is reopened by its source): the
                // service stops with it, non-zero when the file was damaged.
                if (st.source_failed) {
                    spdlog::error("stopping: {}", session.pipeline().source_error());
                    exit_status_ = 1;
                } else {
                    spdlog::info("stopping: {} ended", session.source().describe());
                }
                stop_ = true;
                break;
            }
            const std::int64_t now = monotonic_ns();
            ServiceCounters counters = ended_;
            add_session(counters, st, session.source(), session.scene_camera());
            counters.running = true;
            metrics_.update(now, counters, meter_);
            pulse.beat(st, now, config_.service.status_interval_ms);
        }
    }

    // Stops the session (its buttons already gone) and saves what it leaves: what the vision
    // thread handed over before it stopped is done after it, so a save asked for just before
    // the stop is written.
    void finish(LiveSession& session, Housekeeper& housekeeper, TrialSession* trial_session) {
        session.stop();
        bool saved_all = housekeeper.drain(session.pipeline(), false);
        if (trial_session) {
            // A "done" pressed just before the stop is recorded with the frames that came before it.
            trial_session->recorder().finish();
            saved_all = trial_session->drain() && saved_all;
        }
        // The threads are joined: the vision stage's state can be read. The running session's
        // housekeeper: after a reload `config_` is already the new one.
        saved_all = housekeeper.save_final(session.vision().state()) && saved_all;
        const PipelineStats st = session.pipeline().stats();
        add_session(ended_, st, session.source(), session.scene_camera());
        if (stop_) metrics_.update(monotonic_ns(), ended_, meter_, true);
        spdlog::info("stopped: {} frames shown, {} dropped, {} camera errors", st.shown,
                     st.dropped_source + st.dropped_vision + st.dropped_display, st.source_errors);
        if (const TelemetrySink* t = session.telemetry()) spdlog::info("telemetry: {}", t->summary());
        if (stop_ && !saved_all) {
            spdlog::error("stopped with the operator's state or a goal not saved");
            exit_status_ = 1;
        }
    }

    Config config_;
    const std::string config_path_;
    const RunArgs& args_;
    const sigset_t signals_;
    ServiceNotifier notifier_;
    LiveOptions options_;
    // The config that ran before a reload: if the reloaded one cannot start, it runs again.
    std::optional<Config> previous_;
    bool stop_ = false;
    int exit_status_ = 0;
    Backoff backoff_;
    bool retrying_ = false;
    // [service] metrics_file: the process's totals, across reloads (service/metrics.hpp).
    FrameMeter meter_;
    MetricsSink metrics_sink_;
    MetricsFile metrics_;
    ServiceCounters ended_;  // the frame counters of the sessions that have stopped
};

}  // namespace

int cmd_run(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.printed_help(kRunHelp)) return 0;
    RunArgs args;
    args.given_config = opt.value("--config");
    args.log_path = opt.value("--log");
    args.snapshot = opt.value("--snapshot");
    args.telemetry = opt.values("--telemetry");
    if (!opt.rest().empty()) {
        std::fputs(kRunHelp, stderr);
        return 2;
    }
    std::string config_path;
    std::optional<Config> config = startup_config(args, config_path);
    if (!config) return 1;
    const sigset_t signals = block_service_signals();
    if (config->pipeline.lock_memory && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
        spdlog::warn("pipeline: mlockall failed: {} (running without locked memory)", std::strerror(errno));
    RunService service(std::move(*config), config_path, args, signals);
    return service.run();
}

}  // namespace teleaid::app
