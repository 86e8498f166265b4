// `teleaid run` as systemd sees it: the notify socket's READY, STATUS, WATCHDOG and STOPPING,
// pings that stop when the pipeline stalls, and a clean stop on SIGTERM that saves the state.
#include <gtest/gtest.h>

#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include "support/prometheus_text.hpp"

namespace {

using Clock = std::chrono::steady_clock;

struct Message {
    double t_s;
    std::string text;
};

class ServiceTest : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = std::filesystem::temp_directory_path() / ("teleaid-service-" + std::to_string(getpid()));
        std::filesystem::remove_all(dir_);
        std::filesystem::create_directories(dir_);
        state_file_ = (dir_ / "state.toml").string();
        config_ = (dir_ / "teleaid.toml").string();
        std::ofstream(config_) << "[source]\nkind = \"synthetic\"\ntrajectory = \"still\"\nfps = 30\nprerender = 8\n"
                                  "[display]\nkind = \"file\"\nfile = \""
                               << (dir_ / "fb.raw").string()
                               << "\"\nfile_width = 800\nfile_height = 600\n"
                                  "[goal]\nfile = \""
                               << (dir_ / "goal.toml").string() << "\"\nstate_file = \""
                               << (dir_ / "state.toml").string() << "\"\n[service]\nstatus_interval_ms = 200\n";
        socket_path_ = (dir_ / "notify.sock").string();
        fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
        ASSERT_GE(fd_, 0);
        sockaddr_un addr{};
        addr.sun_family = AF_UNIX;
        std::snprintf(addr.sun_path, sizeof addr.sun_path, "%s", socket_path_.c_str());
        ASSERT_EQ(bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
        start_ = Clock::now();
    }
    void TearDown() override {
        if (pid_ > 0) {
            kill(pid_, SIGKILL);
            waitpid(pid_, nullptr, 0);
        }
        if (fd_ >= 0) close(fd_);
        std::filesystem::remove_all(dir_);
    }
    void spawn() {
        pid_ = fork();
        ASSERT_GE(pid_, 0);
        if (pid_ == 0) {
            setenv("NOTIFY_SOCKET", socket_path_.c_str(), 1);
            setenv("WATCHDOG_USEC", "1000000", 1);
            setenv("WATCHDOG_PID", std::to_string(getpid()).c_str(), 1);
            for (const auto& [name, value] : env_) setenv(name.c_str(), value.c_str(), 1);
            const std::string log = (dir_ / "run.log").string();
            freopen(log.c_str(), "w", stderr);
            execl(TELEAID_BINARY, TELEAID_BINARY, "run", "--config", config_.c_str(), static_cast<char*>(nullptr));
            _exit(127);
        }
    }
    double now_s() const { return std::chrono::duration<double>(Clock::now() - start_).count(); }
    // Collects messages for `seconds`, or until one starts with `until`.
    bool collect(double seconds, const std::string& until = "") {
        const double end = now_s() + seconds;
        char buf[4096];
        while (now_s() < end) {
            pollfd p{fd_, POLLIN, 0};
            if (poll(&p, 1, 50) <= 0) continue;
            const ssize_t n = recv(fd_, buf, sizeof buf - 1, 0);
            if (n <= 0) continue;
            buf[n] = '\0';
            messages_.push_back({now_s(), buf});
            if (!until.empty() && std::string(buf).rfind(until, 0) == 0) return true;
        }
        return until.empty();
    }
    int count(const std::string& prefix, double from_s, double to_s) const {
        int n = 0;
        for (const auto& m : messages_)
            if (m.t_s >= from_s && m.t_s < to_s && m.text.rfind(prefix, 0) == 0) ++n;
        return n;
    }
    // The metrics file as it is now, parsed; no samples while it is missing or empty.
    static teleaid::test::PrometheusText read_metrics(const std::string& path) {
        std::ifstream in(path);
        const std::string text((std::istreambuf_iterator<char>(in)), {});
        if (text.empty()) return {};
        teleaid::test::PrometheusText p = teleaid::test::parse_prometheus_text(text);
        if (!p.error.empty()) p.error += " in:\n" + text;
        return p;
    }
    std::string log() const {
        std::ifstream in(dir_ / "run.log");
        return std::string(std::istreambuf_iterator<char>(in), {});
    }
    // The config of SetUp() with `extra` appended (more sections) and `service_keys` in [service].
    void write_config(const std::string& extra, const std::string& service_keys = "",
                      const std::string& display_keys = "") {
        std::ofstream(config_) << "[source]\nkind = \"synthetic\"\ntrajectory = \"still\"\nfps = 30\nprerender = 8\n"
                                  "[display]\nkind = \"file\"\nfile = \""
                               << (dir_ / "fb.raw").string() << "\"\nfile_width = 800\nfile_height = 600\n"
                               << display_keys << "[goal]\nfile = \"" << (dir_ / "goal.toml").string()
                               << "\"\nstate_file = \"" << state_file_ << "\"\n"
                               << extra << "[service]\nstatus_interval_ms = 200\nlog_level = \"debug\"\n"
                               << service_keys;
    }
    // Waits until the log holds `text` (true) or `seconds` pass.
    bool wait_log(const std::string& text, double seconds) {
        const double end = now_s() + seconds;
        while (now_s() < end) {
            if (log().find(text) != std::string::npos) return true;
            collect(0.05);
        }
        return false;
    }
    // Sends SIGTERM and waits for the exit; the exit status, or -1 on a signal or no exit in 20 s.
    int terminate() {
        kill(pid_, SIGTERM);
        int status = 0;
        const double t0 = now_s();
        pid_t done = 0;
        while ((done = waitpid(pid_, &status, WNOHANG)) == 0 && now_s() - t0 < 20.0) usleep(20'000);
        if (done != pid_) return -1;
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    }

    std::filesystem::path dir_;
    std::string config_, socket_path_;
    std::vector<std::pair<std::string, std::string>> env_;  // more environment for the service
    std::string state_file_;                                // [goal] state_file of write_config()
    int fd_ = -1;
    pid_t pid_ = -1;
    Clock::time_point start_;
    std::vector<Message> messages_;
};

TEST_F(ServiceTest, NotifiesReadyStatusAndWatchdogThenStopsThePingsWhenStalledAndStopsCleanly) {
    spawn();
    ASSERT_TRUE(collect(60.0, "READY=1")) << "no READY=1; log:\n" << log();
    const double ready_s = now_s();
    collect(2.0);
    EXPECT_GE(count("WATCHDOG=1", ready_s, now_s()), 3) << "pings while frames flow";
    bool status_with_fps = false;
    for (const auto& m : messages_)
        status_with_fps =
            status_with_fps || (m.text.rfind("STATUS=", 0) == 0 && m.text.find("fps") != std::string::npos);
    EXPECT_TRUE(status_with_fps);

    // A stalled pipeline: pings must stop (systemd would then restart the service).
    ASSERT_EQ(kill(pid_, SIGUSR1), 0);
    const double stalled_s = now_s();
    collect(3.0);
    EXPECT_EQ(count("WATCHDOG=1", stalled_s + 1.0, now_s()), 0) << "pings went on while nothing reached the screen";

    ASSERT_EQ(kill(pid_, SIGTERM), 0);
    EXPECT_TRUE(collect(10.0, "STOPPING=1"));
    int status = 0;
    const double t0 = now_s();
    while (waitpid(pid_, &status, WNOHANG) == 0 && now_s() - t0 < 20.0) usleep(20'000);
    ASSERT_TRUE(WIFEXITED(status)) << "did not exit on SIGTERM; log:\n" << log();
    EXPECT_EQ(WEXITSTATUS(status), 0);
    pid_ = -1;
    EXPECT_TRUE(std::filesystem::exists(dir_ / "state.toml")) << "the operator's settings are saved on the way out";
}

TEST_F(ServiceTest, ABadConfigIsRefusedWithFileLineAndKey) {
    std::ofstream(config_) << "[display]\nkind = \"file\"\nvideo_scale = 99\n";
    spawn();
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
    ASSERT_TRUE(WIFEXITED(status));
    EXPECT_EQ(WEXITSTATUS(status), 1);
    const std::string text = log();
    EXPECT_NE(text.find("teleaid.toml:3"), std::string::npos) << text;
    EXPECT_NE(text.find("display.video_scale"), std::string::npos) << text;
}

// Issue 16, item 2: a reload whose config cannot start is refused while the running session goes
// on (frames, pings), and a later reload with a good config is taken.
TEST_F(ServiceTest, AReloadThatCannotStartKeepsTheRunningSessionAndTheNextReloadIsTaken) {
    write_config("");
    spawn();
    ASSERT_TRUE(collect(60.0, "READY=1")) << "no READY=1; log:\n" << log();

    // Parses, but a Y4M source with no path cannot start: refused, the old session runs on.
    const std::string good = [&] {
        std::ifstream in(config_);
        return std::string(std::istreambuf_iterator<char>(in), {});
    }();
    std::ofstream(config_) << "[source]\nkind = \"y4m\"\n[display]\nkind = \"file\"\nfile = \""
                           << (dir_ / "fb.raw").string() << "\"\nfile_width = 800\nfile_height = 600\n";
    ASSERT_EQ(kill(pid_, SIGHUP), 0);
    ASSERT_TRUE(wait_log("reload: refused", 10.0)) << log();
    EXPECT_NE(log().find("source.path"), std::string::npos) << log();
    const double refused_s = now_s();
    collect(1.5);
    EXPECT_GE(count("WATCHDOG=1", refused_s, now_s()), 2) << "the running session stopped after a refused reload";
    EXPECT_EQ(count("RELOADING=1", 0, now_s()), 0);

    // A device that is not there passes the offline check but cannot start: the previous config runs again.
    std::ofstream(config_) << "[source]\nkind = \"synthetic\"\ntrajectory = \"still\"\nfps = 30\nprerender = 8\n"
                              "[display]\nkind = \"fbdev\"\ndevice = \""
                           << (dir_ / "no-fb").string() << "\"\n";
    ASSERT_EQ(kill(pid_, SIGHUP), 0);
    ASSERT_TRUE(wait_log("going back to the previous config", 20.0)) << log();
    ASSERT_TRUE(collect(30.0, "READY=1")) << "the previous config did not run again; log:\n" << log();

    // Good again (another status interval): taken.
    std::ofstream(config_) << good;
    const std::size_t reloading_before = static_cast<std::size_t>(count("RELOADING=1", 0, now_s()));
    ASSERT_EQ(kill(pid_, SIGHUP), 0);
    ASSERT_TRUE(collect(10.0, "RELOADING=1")) << log();
    EXPECT_EQ(static_cast<std::size_t>(count("RELOADING=1", 0, now_s())), reloading_before + 1);
    ASSERT_TRUE(collect(30.0, "READY=1")) << "no READY=1 after the good reload; log:\n" << log();
    // The restart is watched in two halves: a ping as it begins and one once the old session
    // has stopped, so a slow camera open does not share one interval with the stop.
    double reloading_s = 0.0, ready_s = 0.0;
    for (const auto& m : messages_) {
        if (m.text == "RELOADING=1") reloading_s = m.t_s;
        if (m.text == "READY=1") ready_s = m.t_s;
    }
    ASSERT_GT(ready_s, reloading_s);
    EXPECT_GE(count("WATCHDOG=1", reloading_s, ready_s), 2) << log();
    EXPECT_EQ(terminate(), 0) << log();
}

// Item 2: a service still retrying its start (the framebuffer device is missing) takes SIGHUP
// (a config that can start is then used) and SIGTERM.
TEST_F(ServiceTest, WhileRetryingTheStartSighupAndSigtermAreHandled) {
    std::ofstream(config_) << "[source]\nkind = \"synthetic\"\ntrajectory = \"still\"\nfps = 30\nprerender = 8\n"
                              "[display]\nkind = \"fbdev\"\ndevice = \""
                           << (dir_ / "no-fb").string() << "\"\n[service]\nretry_initial_ms = 50\nretry_max_ms = 200\n";
    spawn();
    ASSERT_TRUE(wait_log("cannot start", 30.0)) << log();
    write_config("");
    ASSERT_EQ(kill(pid_, SIGHUP), 0);
    ASSERT_TRUE(collect(60.0, "READY=1")) << "the reloaded config did not start; log:\n" << log();
    EXPECT_EQ(terminate(), 0) << log();

    std::ofstream(config_) << "[source]\nkind = \"synthetic\"\ntrajectory = \"still\"\nfps = 30\nprerender = 8\n"
                              "[display]\nkind = \"fbdev\"\ndevice = \""
                           << (dir_ / "no-fb").string() << "\"\n[service]\nretry_initial_ms = 50\nretry_max_ms = 200\n";
    messages_.clear();
    std::filesystem::remove(dir_ / "run.log");  // the next wait_log() must read the new run's
    spawn();
    ASSERT_TRUE(wait_log("cannot start", 30.0)) << log();
    EXPECT_EQ(terminate(), 0) << "SIGTERM while retrying; log:\n" << log();
}

// Item 4: a goal saved just before SIGTERM is written (the housekeeping queue is drained after
// the pipeline stops).
TEST_F(ServiceTest, AGoalSavedJustBeforeSigtermIsWritten) {
    const std::string script = (dir_ / "buttons.script").string();
    std::ofstream(script) << "0 command set_goal_to_object\n0 command save_goal\n";
    write_config("[buttons]\nkind = \"script\"\nscript = \"" + script + "\"\nscript_realtime = false\n");
    spawn();
    ASSERT_TRUE(wait_log("buttons: save_goal", 60.0)) << log();
    EXPECT_EQ(terminate(), 0) << log();
    std::ifstream goal(dir_ / "goal.toml");
    const std::string text((std::istreambuf_iterator<char>(goal)), {});
    EXPECT_NE(text.find("teleaid_goal = 1"), std::string::npos) << "no goal file written; log:\n" << log();
    EXPECT_NE(text.find("object-frame"), std::string::npos) << text;
}

// Item 4: the state cannot be written on the way out: the exit status says so.
TEST_F(ServiceTest, ExitsNonZeroWhenTheFinalStateSaveFails) {
    state_file_ = (dir_ / "no-such-dir" / "state.toml").string();
    write_config("");
    spawn();
    ASSERT_TRUE(collect(60.0, "READY=1")) << "no READY=1; log:\n" << log();
    EXPECT_EQ(terminate(), 1) << log();
    EXPECT_NE(log().find("no-such-dir"), std::string::npos) << log();
}

// Item 4: a burst of presses loses none of them. Disabled until the vision thread applies a
// command only while the housekeeping ring has room (src/pipeline/pipeline.cpp, vision_loop):
// today it drops what does not fit ("housekeeping queue full") after 16.
TEST_F(ServiceTest, ABurstOfPressesLosesNoSave) {
    const std::string script = (dir_ / "buttons.script").string();
    {
        std::ofstream out(script);
        for (int i = 0; i < 40; ++i) out << "0 command toggle_crosshairs\n";
        out << "0 command set_goal_to_object\n0 command save_goal\n";
    }
    write_config("[buttons]\nkind = \"script\"\nscript = \"" + script + "\"\nscript_realtime = false\n");
    spawn();
    ASSERT_TRUE(wait_log("saved to", 60.0)) << log();
    EXPECT_EQ(terminate(), 0) << log();
    const std::string text = log();
    int handled = 0;
    for (std::size_t at = text.find("panel: crosshairs"); at != std::string::npos;
         at = text.find("panel: crosshairs", at + 1))
        ++handled;
    EXPECT_EQ(handled, 40) << text;
    EXPECT_EQ(text.find("queue full"), std::string::npos) << text;
    // 40 toggles: back where they started.
    std::ifstream state(dir_ / "state.toml");
    const std::string saved((std::istreambuf_iterator<char>(state)), {});
    EXPECT_NE(saved.find("crosshairs = true"), std::string::npos) << saved;
}

// Issue 13: the running service writes its counters as a Prometheus text file, atomically, every
// [service] metrics_interval_ms, and the panel's snapshot lands in the unit's state directory.
TEST_F(ServiceTest, WritesAPrometheusTextFileAndSnapshotsIntoTheStateDirectory) {
    const std::string metrics = (dir_ / "teleaid.prom").string();
    const std::string script = (dir_ / "buttons.script").string();
    std::ofstream(script) << "500 command snapshot\n";
    std::filesystem::create_directories(dir_ / "state");
    env_ = {{"STATE_DIRECTORY", (dir_ / "state").string()}};
    write_config("[buttons]\nkind = \"script\"\nscript = \"" + script + "\"\nscript_realtime = true\n",
                 "metrics_file = \"" + metrics + "\"\nmetrics_interval_ms = 200\n");
    spawn();
    ASSERT_TRUE(collect(60.0, "READY=1")) << "no READY=1; log:\n" << log();
    // Two writes at least, the second after more frames were shown and with frames in its
    // interval (on a loaded machine an interval may pass without one: its fps is then 0 and its
    // quantiles NaN, which the loop checks too).
    const std::string shown = "teleaid_frames_total{stage=\"shown\"}";
    teleaid::test::PrometheusText first, later;
    const double end = now_s() + 30.0;
    while (now_s() < end && later.samples.empty()) {
        collect(0.25);
        const teleaid::test::PrometheusText p = read_metrics(metrics);
        ASSERT_EQ(p.error, "");
        if (p.samples.empty()) continue;
        const double fps = p.at("teleaid_fps");
        // The first write has no interval yet (NaN); after it, no frames means no quantile.
        if (!std::isnan(fps)) {
            EXPECT_EQ(fps == 0.0, std::isnan(p.at("teleaid_latency_window_seconds{quantile=\"0.5\"}")));
        }
        if (first.samples.empty())
            first = p;
        else if (p.at(shown) > first.at(shown) && fps > 0.0)
            later = p;
    }
    ASSERT_FALSE(later.samples.empty()) << "the metrics file was not rewritten with more frames; log:\n" << log();
    EXPECT_EQ(later.at("teleaid_up"), 1.0);
    EXPECT_GE(later.at("teleaid_frames_total{stage=\"captured\"}"), later.at(shown));
    EXPECT_GT(later.at("teleaid_frames_found_total"), 0.0) << "the still target is found";
    EXPECT_EQ(later.at("teleaid_tracker_state{state=\"track\"}"), 1.0);
    EXPECT_EQ(later.at("teleaid_target_found"), 1.0);
    const double p50 = later.at("teleaid_latency_window_seconds{quantile=\"0.5\"}");
    EXPECT_GT(p50, 0.0);
    EXPECT_LE(p50, later.at("teleaid_latency_window_seconds{quantile=\"0.99\"}"));
    EXPECT_EQ(later.at("teleaid_latency_seconds_bucket{le=\"+Inf\"}"), later.at("teleaid_latency_seconds_count"));
    EXPECT_GE(later.at("teleaid_latency_seconds_count"), first.at(shown));

    ASSERT_TRUE(wait_log("panel: snapshot", 30.0)) << log();
    const std::filesystem::path snapshot = dir_ / "state" / "snapshot.png";
    const double snap_end = now_s() + 10.0;
    while (now_s() < snap_end && !std::filesystem::exists(snapshot)) collect(0.1);
    EXPECT_TRUE(std::filesystem::exists(snapshot)) << log();
    EXPECT_NE(log().find("snapshots: " + snapshot.string()), std::string::npos) << log();
    EXPECT_EQ(terminate(), 0) << log();
    // The last write on the way out: the pipeline stopped, every frame counted.
    const teleaid::test::PrometheusText last = read_metrics(metrics);
    ASSERT_EQ(last.error, "");
    ASSERT_FALSE(last.samples.empty()) << "no metrics file after the stop";
    EXPECT_EQ(last.at("teleaid_up"), 0.0);
    EXPECT_GE(last.at(shown), later.at(shown));
    EXPECT_EQ(last.at("teleaid_latency_seconds_count"), last.at(shown));
    EXPECT_FALSE(std::filesystem::exists(dir_ / ".teleaid.prom.tmp")) << "no temporary left beside it";
}

// The scene camera's counters (issue 12): its pictures, its reopens and its sign, beside the
// wrist camera's, in the same file.
TEST_F(ServiceTest, TheMetricsFileCountsTheSceneCamerasPictures) {
    const std::string metrics = (dir_ / "teleaid.prom").string();
    write_config("[scene_source]\nkind = \"synthetic\"\nfps = 30\nwidth = 320\nheight = 240\n",
                 "metrics_file = \"" + metrics + "\"\nmetrics_interval_ms = 200\n", "layout = \"paper\"\n");
    spawn();
    ASSERT_TRUE(collect(60.0, "READY=1")) << "no READY=1; log:\n" << log();
    teleaid::test::PrometheusText first, later;
    const double end = now_s() + 30.0;
    while (now_s() < end && later.samples.empty()) {
        collect(0.25);
        const teleaid::test::PrometheusText p = read_metrics(metrics);
        ASSERT_EQ(p.error, "");
        if (p.samples.empty()) continue;
        ASSERT_FALSE(std::isnan(p.at("teleaid_scene_frames_total"))) << "no scene family";
        if (first.samples.empty())
            first = p;
        else if (p.at("teleaid_scene_frames_total") > first.at("teleaid_scene_frames_total"))
            later = p;
    }
    ASSERT_FALSE(later.samples.empty()) << "the scene camera's pictures were not counted; log:\n" << log();
    EXPECT_EQ(later.at("teleaid_scene_camera_lost"), 0.0);
    EXPECT_EQ(later.at("teleaid_scene_camera_reopens_total"), 0.0);
    EXPECT_EQ(later.types.at("teleaid_scene_frames_total"), "counter");
    EXPECT_EQ(terminate(), 0) << log();
}

}  // namespace
