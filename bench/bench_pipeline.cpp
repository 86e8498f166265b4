// teleaid bench: the latency harness (issue 6). Runs the service's own threaded pipeline
// (LiveSession: capture, vision, display threads over SPSC rings, newest frame wins) from a
// source paced at a camera rate into the framebuffer, records every frame's timestamps and
// stage times in a sink on the display thread, and prints a JSON summary as the last line of
// stdout; optionally a CSV of every frame, a PNG plot and a side-by-side run against AprilTag.
#include <dirent.h>
#include <sched.h>
#include <signal.h>
#include <pthread.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/utsname.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bench_compare.hpp"
#include "bench_plot.hpp"
#include "bench_stats.hpp"
#include "commands.hpp"
#include "json.hpp"
#include "live_session.hpp"
#include "options.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/goal/goal_file.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid::app {
namespace {

using bench::FrameRecord;
using bench::Quantity;
using bench::Summary;

const char* kBenchHelp =
    "usage: teleaid bench [--config FILE] [--source synthetic|FILE.y4m|/dev/videoN] [--fps N] [--frames N]\n"
    "                     [--mode track|acquire] [--size WxH] [--ring-size-px R | --depth-mm Z]\n"
    "                     [--trajectory NAME] [--prerender N] [--warmup N] [--hog] [--hog-cpu C]\n"
    "                     [--pin C,V,D] [--fifo PRIO] [--display WxH | --no-display] [--fb FILE]\n"
    "                     [--csv FILE] [--plot FILE.png] [--label TEXT] [--target-us T] [--no-compare]\n"
    "                     [--compare-image FILE.png] [--no-probe] [--telemetry HOST:PORT]...\n"
    "Runs the live pipeline (the service's threads and rings) on a source paced at --fps (0: flat out)\n"
    "and measures every frame: capture timestamp -> framebuffer shown (e2e) and each stage between.\n"
    "  --source      synthetic (default: the synthetic camera, frames rendered before the clock starts),\n"
    "                a .y4m recording (paced at its own rate), or a V4L2 device\n"
    "  --mode        track: steady tracking; acquire: a full-image search on every frame (worst case)\n"
    "  --size        the camera's size; fx, fy, cx, cy are scaled with it (one scale, the field of view\n"
    "                of the config's camera kept whole)\n"
    "  --ring-size-px  the CCCs' apparent outer radius at the home pose (the ring diameter is changed)\n"
    "  --depth-mm    the whole target as seen from this distance instead of 450 mm (scaled card)\n"
    "  --trajectory  synthetic motion (default still: the home pose, sensor noise only)\n"
    "  --prerender   frames rendered before the run and looped (default min(frames, 60))\n"
    "  --warmup      frames shown first that the summary leaves out (default 10; the CSV has them)\n"
    "  --hog         a busy-loop process pinned to --hog-cpu (default: the last CPU) during the run;\n"
    "                the pipeline threads are then pinned to CPU 0 unless --pin or the config pins them\n"
    "  --pin         CPUs of the capture, vision and display threads (-1: the kernel chooses)\n"
    "  --fifo        SCHED_FIFO priority of the pipeline threads (needs CAP_SYS_NICE)\n"
    "  --display     size of the file-backed framebuffer; --no-display: no compositor at all\n"
    "  --fb          the file-backed framebuffer's file (default: the config's)\n"
    "  --csv, --plot every frame's timestamps (CSV); latency CDF per stage and per-frame series (PNG)\n"
    "  --no-compare  skip the side-by-side run against AprilTag 3 (when built with libapriltag);\n"
    "                --compare-image writes its first frame (both markers in one scene)\n"
    "  --no-probe    no stall probe (a thread waking every 1 ms at the pipeline's priority that\n"
    "                reports how late the machine let it wake: \"machine_stalls\" in the summary)\n"
    "  --telemetry   a datagram per frame to HOST:PORT (repeatable; or the config's [telemetry]): the\n"
    "                summary's \"telemetry\" has capture -> datagram sent and the datagrams dropped\n"
    "The last line of stdout is the JSON summary; times are in microseconds.\n";

constexpr double kHomeDepthMm = 450.0;  // Trajectory::home_pose()'s distance (0, 0, 450)

// Every frame the display thread shows, into a preallocated array (no allocation in consume).
class RecordingSink : public FrameSink {
public:
    explicit RecordingSink(std::size_t capacity) { records_.reserve(capacity); }
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override {
        if (records_.size() < records_.capacity()) {
            FrameRecord r;
            r.times = frame.times;
            // Without a display nothing stamps "shown": the display thread's having the result
            // stands for it.
            if (r.times.shown_ns == 0) r.times.shown_ns = monotonic_ns();
            r.stages = aid.track.times;
            r.process_us = aid.track.process_us;
            r.sequence = frame.sequence;
            r.dropped_before = frame.dropped_before;
            r.state = static_cast<std::uint8_t>(aid.track.state);
            r.found = aid.track.found;
            double sum = 0.0;
            int n = 0;
            for (int i = 0; i < kTargetPoints; ++i)
                if (aid.track.points_valid & (1u << i)) {
                    sum += aid.track.ring_radius_px[static_cast<std::size_t>(i)];
                    ++n;
                }
            r.ring_radius_px = n > 0 ? static_cast<float>(sum / n) : 0.0f;
            records_.push_back(r);
        } else {
            overflow_.fetch_add(1, std::memory_order_relaxed);
        }
        shown_.fetch_add(1, std::memory_order_release);
        return {};
    }
    std::uint64_t shown() const { return shown_.load(std::memory_order_acquire); }
    const std::vector<FrameRecord>& records() const { return records_; }  // after the run

private:
    std::vector<FrameRecord> records_;
    std::atomic<std::uint64_t> shown_{0};
    std::atomic<std::uint64_t> overflow_{0};
};

// What /proc says about each pipeline thread, sampled from a thread of the harness (the
// pipeline's threads are gone when it finishes, so the last sample is kept).
struct ThreadSample {
    std::uint64_t cpu_ns = 0;             // schedstat: time on a CPU
    std::uint64_t involuntary_switches = 0;
    std::uint64_t voluntary_switches = 0;
    int policy = SCHED_OTHER;
    std::uint64_t shown_at_sample = 0;    // frames shown when sampled
};

std::string read_small_file(const std::string& path) {
    std::ifstream f(path);
    std::string s((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return s;
}

class ThreadMonitor {
public:
    explicit ThreadMonitor(const RecordingSink& sink) : sink_(sink) {}
    ~ThreadMonitor() { stop(); }
    void start() {
        running_ = true;
        thread_ = std::thread([this] {
            while (running_.load()) {
                sample();
                std::this_thread::sleep_for(std::chrono::milliseconds(100));
            }
        });
    }
    void stop() {
        if (!thread_.joinable()) return;
        running_ = false;
        thread_.join();
    }
    std::map<std::string, ThreadSample> samples() const {
        std::lock_guard<std::mutex> lock(mutex_);
        return samples_;
    }

private:
    void sample() {
        const std::uint64_t shown = sink_.shown();
        DIR* dir = opendir("/proc/self/task");
        if (!dir) return;
        while (dirent* e = readdir(dir)) {
            if (e->d_name[0] == '.') continue;
            const std::string base = std::string("/proc/self/task/") + e->d_name;
            std::string comm = read_small_file(base + "/comm");
            while (!comm.empty() && (comm.back() == '\n' || comm.back() == ' ')) comm.pop_back();
            if (comm.rfind("teleaid-", 0) != 0) continue;
            ThreadSample s;
            s.cpu_ns = std::strtoull(read_small_file(base + "/schedstat").c_str(), nullptr, 10);
            const std::string status = read_small_file(base + "/status");
            const auto field = [&](const char* key) -> std::uint64_t {
                const std::size_t at = status.find(key);
                return at == std::string::npos ? 0 : std::strtoull(status.c_str() + at + std::strlen(key), nullptr, 10);
            };
            s.voluntary_switches = field("\nvoluntary_ctxt_switches:");
            s.involuntary_switches = field("\nnonvoluntary_ctxt_switches:");
            s.policy = sched_getscheduler(static_cast<pid_t>(std::atoi(e->d_name))) & ~SCHED_RESET_ON_FORK;
            s.shown_at_sample = shown;
            std::lock_guard<std::mutex> lock(mutex_);
            samples_[comm] = s;
        }
        closedir(dir);
    }

    const RecordingSink& sink_;
    std::atomic<bool> running_{false};
    std::thread thread_;
    mutable std::mutex mutex_;
    std::map<std::string, ThreadSample> samples_;
};

// A cyclictest-like probe: a thread that sleeps 1 ms at a time (at the pipeline's priority)
// and records how late it wakes. Its worst lateness is the machine's (the scheduler, the
// hypervisor), measured beside teleaid in the same run: a frame the source dropped at the
// moment the probe saw a 80 ms gap was lost to the machine, not to the pipeline.
class StallProbe {
public:
    ~StallProbe() { stop(); }
    void start(int fifo_priority) {
        running_ = true;
        thread_ = std::thread([this, fifo_priority] {
            if (fifo_priority > 0) {
                sched_param sp{};
                sp.sched_priority = fifo_priority;
                (void)pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
            }
            pthread_setname_np(pthread_self(), "bench-probe");
            timespec next{};
            clock_gettime(CLOCK_MONOTONIC, &next);
            while (running_.load(std::memory_order_relaxed)) {
                next.tv_nsec += 1'000'000;
                if (next.tv_nsec >= 1'000'000'000) {
                    next.tv_nsec -= 1'000'000'000;
                    ++next.tv_sec;
                }
                clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
                const std::int64_t due = static_cast<std::int64_t>(next.tv_sec) * 1'000'000'000 + next.tv_nsec;
                const std::int64_t late = monotonic_ns() - due;
                max_late_ns_ = std::max(max_late_ns_, late);
                over_1ms_ += late > 1'000'000;
                over_10ms_ += late > 10'000'000;
                ++wakeups_;
                if (late > 1'000'000) clock_gettime(CLOCK_MONOTONIC, &next);  // no burst to catch up
            }
        });
    }
    void stop() {
        if (!thread_.joinable()) return;
        running_ = false;
        thread_.join();
    }
    std::string json() const {  // after stop()
        return "{\"wakeups\": " + std::to_string(wakeups_) + ", \"max_late_us\": " +
               bench::json_number(max_late_ns_ * 1e-3) + ", \"late_over_1ms\": " + std::to_string(over_1ms_) +
               ", \"late_over_10ms\": " + std::to_string(over_10ms_) + "}";
    }

private:
    std::atomic<bool> running_{false};
    std::thread thread_;
    std::int64_t max_late_ns_ = 0;
    std::uint64_t over_1ms_ = 0, over_10ms_ = 0, wakeups_ = 0;
};

// A busy loop in a child process pinned to one CPU: the "other core" competing for time.
class CpuHog {
public:
    ~CpuHog() { stop(); }
    Result<void> start(int cpu) {
        const pid_t pid = fork();
        if (pid < 0) return make_error(std::string("hog: fork: ") + std::strerror(errno));
        if (pid == 0) {
            prctl(PR_SET_PDEATHSIG, SIGKILL);
            cpu_set_t set;
            CPU_ZERO(&set);
            CPU_SET(cpu, &set);
            (void)sched_setaffinity(0, sizeof set, &set);
            volatile std::uint64_t spin = 0;
            for (;;) spin = spin + 1;
        }
        pid_ = pid;
        return {};
    }
    void stop() {
        if (pid_ <= 0) return;
        kill(pid_, SIGKILL);
        int status = 0;
        waitpid(pid_, &status, 0);
        pid_ = -1;
    }

private:
    pid_t pid_ = -1;
};

// The machine's CPU time so far from /proc/stat: busy (everything but idle and iowait) and
// total, in ticks. How busy the whole machine was during a run says how much of a tail is
// other people's work.
struct MachineTicks {
    unsigned long long busy = 0, total = 0;
};
MachineTicks machine_ticks() {
    MachineTicks t;
    std::FILE* f = std::fopen("/proc/stat", "r");
    if (!f) return t;
    unsigned long long v[10] = {};
    if (std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4], &v[5],
                    &v[6], &v[7], &v[8], &v[9]) >= 8) {
        for (int i = 0; i < 8; ++i) t.total += v[i];  // guest time is already inside user
        t.busy = t.total - v[3] - v[4];
    }
    std::fclose(f);
    return t;
}

std::int64_t process_cpu_ns() {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

bool parse_size(const std::string& s, int& w, int& h) {
    return std::sscanf(s.c_str(), "%dx%d", &w, &h) == 2 && w >= 16 && h >= 16 && w <= 8192 && h <= 8192;
}

bool parse_pins(const std::string& s, int pins[3]) {
    return std::sscanf(s.c_str(), "%d,%d,%d", &pins[0], &pins[1], &pins[2]) == 3;
}

// The camera at another size: one scale for fx and fy (square pixels stay square), the
// principal point at the same relative place; the distortion is on normalized coordinates
// and stays as it is.
void resize_camera(CameraModel& cam, int width, int height) {
    const double sx = static_cast<double>(width) / cam.width, sy = static_cast<double>(height) / cam.height;
    const double s = std::min(sx, sy);
    cam.fx *= s;
    cam.fy *= s;
    cam.cx = (cam.cx + 0.5) * sx - 0.5;
    cam.cy = (cam.cy + 0.5) * sy - 0.5;
    cam.width = width;
    cam.height = height;
}

std::string cpu_model() {
    const std::string info = read_small_file("/proc/cpuinfo");
    const std::size_t at = info.find("model name");
    if (at == std::string::npos) return "unknown";
    const std::size_t colon = info.find(':', at), end = info.find('\n', at);
    std::string s = info.substr(colon + 2, end - colon - 2);
    for (char& c : s)
        if (c == '"' || c == '\\') c = ' ';
    return s;
}

const char* policy_name(int policy) {
    switch (policy) {
        case SCHED_FIFO: return "fifo";
        case SCHED_RR: return "rr";
        case SCHED_OTHER: return "other";
        default: return "?";
    }
}

Result<void> write_csv(const std::string& path, const std::vector<FrameRecord>& records, int warmup) {
    std::FILE* f = std::fopen(path.c_str(), "w");
    if (!f) return make_error(path + ": cannot write: " + std::strerror(errno));
    std::fputs("index,sequence,dropped_before,warmup,state,found,ring_radius_px,capture_ns,dequeue_ns,vision_start_ns,"
               "vision_end_ns,compose_start_ns,compose_end_ns,shown_ns,e2e_us,capture_us,queue_us,vision_us,"
               "threshold_us,components_us,ccc_us,target_us,pose_us,process_us,handoff_us,compose_us,present_us\n",
               f);
    for (std::size_t i = 0; i < records.size(); ++i) {
        const FrameRecord& r = records[i];
        const FrameTimestamps& t = r.times;
        std::fprintf(f, "%zu,%llu,%u,%d,%s,%d,%.2f,%lld,%lld,%lld,%lld,%lld,%lld,%lld", i,
                     static_cast<unsigned long long>(r.sequence), r.dropped_before,
                     static_cast<int>(i) < warmup ? 1 : 0, to_string(static_cast<TrackerState>(r.state)),
                     r.found ? 1 : 0, r.ring_radius_px, static_cast<long long>(t.capture_ns),
                     static_cast<long long>(t.dequeue_ns), static_cast<long long>(t.vision_start_ns),
                     static_cast<long long>(t.vision_end_ns), static_cast<long long>(t.compose_start_ns),
                     static_cast<long long>(t.compose_end_ns), static_cast<long long>(t.shown_ns));
        for (Quantity q : {Quantity::e2e, Quantity::capture, Quantity::queue, Quantity::vision, Quantity::threshold,
                           Quantity::components, Quantity::ccc, Quantity::target, Quantity::pose}) {
            std::fprintf(f, ",%.2f", bench::quantity_us(r, q));
        }
        std::fprintf(f, ",%.2f", r.process_us);
        for (Quantity q : {Quantity::handoff, Quantity::compose, Quantity::present})
            std::fprintf(f, ",%.2f", bench::quantity_us(r, q));
        std::fputc('\n', f);
    }
    const bool ok = std::ferror(f) == 0;
    if (std::fclose(f) != 0 || !ok) return make_error(path + ": write failed: " + std::strerror(errno));
    return {};
}

}  // namespace

int cmd_bench(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.flag("--help") || opt.flag("-h")) {
        std::fputs(kBenchHelp, stdout);
        return 0;
    }
    const auto usage_error = [](const std::string& what) {
        std::fprintf(stderr, "teleaid bench: %s\n%s", what.c_str(), kBenchHelp);
        return 2;
    };
    const std::string config_path = opt.value("--config");
    const std::string source_arg = opt.value("--source", "synthetic");
    const std::string mode_arg = opt.value("--mode", "track");
    const std::string size_arg = opt.value("--size");
    const std::string trajectory = opt.value("--trajectory", "still");
    const std::string pin_arg = opt.value("--pin");
    const std::string display_arg = opt.value("--display");
    const std::string fb_arg = opt.value("--fb");
    const std::string csv_path = opt.value("--csv");
    const std::string plot_path = opt.value("--plot");
    const std::string label = opt.value("--label");
    const std::string compare_image = opt.value("--compare-image");
    const bool hog = opt.flag("--hog");
    const bool no_display = opt.flag("--no-display");
    const bool no_compare = opt.flag("--no-compare");
    const bool no_probe = opt.flag("--no-probe");
    const std::vector<std::string> telemetry_args = opt.values("--telemetry");
    auto fps = opt.number("--fps", 60), frames = opt.number("--frames", 600), ring_px = opt.number("--ring-size-px", 0),
         depth_mm = opt.number("--depth-mm", 0), prerender = opt.number("--prerender", 0),
         warmup = opt.number("--warmup", 10), fifo = opt.number("--fifo", 0),
         hog_cpu = opt.number("--hog-cpu", static_cast<double>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)) - 1)),
         target_arg = opt.number("--target-us", -1);
    for (const auto* r : {&fps, &frames, &ring_px, &depth_mm, &prerender, &warmup, &fifo, &hog_cpu, &target_arg})
        if (!r->ok()) return usage_error(r->message());
    if (const auto rest = opt.rest(); !rest.empty()) return usage_error("unexpected argument '" + rest[0] + "'");
    if (*fps < 0 || *frames < 1 || *warmup < 0 || *prerender < 0 || *ring_px < 0 || *depth_mm < 0 || *fifo < 0 ||
        *fifo > 99)
        return usage_error("a number is out of range");
    if (mode_arg != "track" && mode_arg != "acquire") return usage_error("--mode must be track or acquire");
    if (*ring_px > 0 && *depth_mm > 0) return usage_error("give --ring-size-px or --depth-mm, not both");

    Config config;
    if (config_path.empty()) {
        config = default_config();
    } else {
        auto loaded = load_config(config_path);
        if (!loaded) {
            std::fprintf(stderr, "teleaid bench: %s\n", loaded.message().c_str());
            return 1;
        }
        config = std::move(loaded).value();
    }

    // The source.
    const bool synthetic = source_arg == "synthetic";
    if (synthetic) {
        config.source.kind = SourceParams::Kind::synthetic;
        config.source.trajectory = trajectory;
        config.source.live = true;
        config.source.frames = static_cast<int>(*frames);
        config.source.prerender =
            static_cast<int>(*prerender > 0 ? std::min(*prerender, *frames) : std::min(*frames, 60.0));
    } else if (source_arg.rfind("/dev/", 0) == 0) {
        config.source.kind = SourceParams::Kind::v4l2;
        config.source.device = source_arg;
    } else {
        config.source.kind = SourceParams::Kind::y4m;
        config.source.path = source_arg;
    }
    config.source.fps = static_cast<int>(*fps);
    config.source.paced = *fps > 0;
    if (!size_arg.empty()) {
        int w = 0, h = 0;
        if (!parse_size(size_arg, w, h)) return usage_error("--size: expected WxH, got '" + size_arg + "'");
        resize_camera(config.camera, w, h);
    }
    // Apparent CCC size (synthetic only: it changes the card the synthetic camera films).
    if ((*ring_px > 0 || *depth_mm > 0) && !synthetic) return usage_error("--ring-size-px/--depth-mm need --source synthetic");
    // The synthetic card reaches card_margin_mm beyond the CCC centres (SceneParams); a ring
    // wider than that would hang off the card and never be found.
    const double card_margin_mm = SceneParams{}.card_margin_mm;
    const double max_ring_outer_mm = 2.0 * (card_margin_mm - 2.0);
    if (*depth_mm > 0 && config.target.ring_outer_diameter_mm * kHomeDepthMm / *depth_mm > max_ring_outer_mm)
        return usage_error("--depth-mm " + std::to_string(*depth_mm) + ": nearer than " +
                           std::to_string(config.target.ring_outer_diameter_mm * kHomeDepthMm / max_ring_outer_mm) +
                           " mm the synthetic card (scaled about the home pose) is too small for its rings; "
                           "use a larger --size for larger rings");
    if (*depth_mm > 0) {
        // A card s times larger at 450 mm looks exactly like the real card at 450/s mm (the home
        // pose lies on the optical axis), and the trajectories all stay about that pose.
        const double s = kHomeDepthMm / *depth_mm;
        for (auto& p : config.target.points_mm) p *= s;
        config.target.ring_outer_diameter_mm *= s;
        config.target.ring_inner_diameter_mm *= s;
    }
    if (*ring_px > 0) {
        const double ratio = config.target.ring_inner_diameter_mm / config.target.ring_outer_diameter_mm;
        const double outer = 2.0 * *ring_px * kHomeDepthMm / config.camera.fx;
        const double spacing = std::abs(config.target.points_mm[3].y() - config.target.points_mm[0].y());
        const double limit_mm = std::min(0.8 * spacing, max_ring_outer_mm * (*depth_mm > 0 ? kHomeDepthMm / *depth_mm : 1.0));
        if (outer > limit_mm)
            return usage_error("--ring-size-px " + std::to_string(*ring_px) + ": rings that large would touch or hang "
                               "off the card (at most " + std::to_string(0.5 * limit_mm * config.camera.fx / kHomeDepthMm) +
                               " px here; a larger --size gives larger rings)");
        config.target.ring_outer_diameter_mm = outer;
        config.target.ring_inner_diameter_mm = outer * ratio;
    }
    // Threads.
    int pins[3] = {config.pipeline.capture_cpu, config.pipeline.vision_cpu, config.pipeline.display_cpu};
    if (!pin_arg.empty() && !parse_pins(pin_arg, pins)) return usage_error("--pin: expected C,V,D");
    if (hog && pin_arg.empty() && pins[0] < 0 && pins[1] < 0 && pins[2] < 0) pins[0] = pins[1] = pins[2] = 0;
    config.pipeline.capture_cpu = pins[0];
    config.pipeline.vision_cpu = pins[1];
    config.pipeline.display_cpu = pins[2];
    if (*fifo > 0) config.pipeline.realtime_priority = static_cast<int>(*fifo);
    // Display.
    if (!display_arg.empty()) {
        int w = 0, h = 0;
        if (!parse_size(display_arg, w, h)) return usage_error("--display: expected WxH, got '" + display_arg + "'");
        config.display.kind = DisplayParams::Kind::file;
        config.display.file_width = w;
        config.display.file_height = h;
    }
    if (!fb_arg.empty()) {
        config.display.kind = DisplayParams::Kind::file;
        config.display.file = fb_arg;
    }
    const bool acquire = mode_arg == "acquire";
    const int W = config.camera.width, H = config.camera.height;
    // The targets: 640×480 p99 ≤ 3 ms (track) / 4 ms (acquire), 1920×1080 ≤ 8 ms.
    double target_us = *target_arg;
    if (target_us < 0) {
        target_us = 0;
        if (W * H <= 640 * 480) target_us = acquire ? 4000 : 3000;
        else if (W == 1920 && H == 1080) target_us = 8000;
    }

    std::fprintf(stderr, "teleaid bench: %dx%d %s, %s at %g fps, %d frames%s\n", W, H, mode_arg.c_str(),
                 source_arg.c_str(), *fps, static_cast<int>(*frames),
                 synthetic ? (" (rendering " + std::to_string(config.source.prerender) + " first)").c_str() : "");
    LiveOptions options;
    options.mode = Pipeline::Mode::kLive;
    options.display = !no_display;
    options.telemetry_destinations = telemetry_args;
    auto created = LiveSession::create(config, options);
    if (!created) {
        std::fprintf(stderr, "teleaid bench: %s\n", created.message().c_str());
        return 1;
    }
    LiveSession& session = **created;
    session.vision().set_force_acquire(acquire);
    // A goal, so the aid draws the pose error as in service.
    Goal goal = make_goal(Trajectory::goal_pose(), config.camera, config.target, std::time(nullptr));
    goal.name = "bench-goal";
    session.vision().set_goal(goal);
    const std::size_t capacity = static_cast<std::size_t>(*frames) + 16;
    RecordingSink recorder(capacity);
    LiveSession::add_sink(session, &recorder);
    if (TelemetrySink* t = session.telemetry()) t->record_latencies(capacity);
    ThreadMonitor monitor(recorder);

    CpuHog cpu_hog;
    if (hog) {
        if (Result<void> r = cpu_hog.start(static_cast<int>(*hog_cpu)); !r.ok()) {
            std::fprintf(stderr, "teleaid bench: %s\n", r.message().c_str());
            return 1;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the hog is spinning before the clock starts
    }
    double load_before[3] = {0, 0, 0}, load_after[3] = {0, 0, 0};
    (void)getloadavg(load_before, 3);
    rusage ru_before{}, ru_after{};
    getrusage(RUSAGE_SELF, &ru_before);
    const MachineTicks ticks_before = machine_ticks();
    const std::int64_t cpu_before = process_cpu_ns();
    const std::int64_t wall_before = monotonic_ns();
    if (Result<void> r = session.start(); !r.ok()) {
        std::fprintf(stderr, "teleaid bench: %s\n", r.message().c_str());
        return 1;
    }
    monitor.start();
    StallProbe probe;
    if (!no_probe) probe.start(config.pipeline.realtime_priority);
    // File and synthetic sources end by themselves; a camera runs until enough frames are shown.
    const double period_s = *fps > 0 ? 1.0 / *fps : 0.01;
    const std::int64_t deadline = wall_before + static_cast<std::int64_t>((*frames * period_s * 3.0 + 20.0) * 1e9);
    bool timed_out = false;
    for (;;) {
        const PipelineStats st = session.pipeline().stats();
        if (st.finished || recorder.shown() >= static_cast<std::uint64_t>(*frames)) break;
        if (monotonic_ns() > deadline) {
            timed_out = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    const PipelineStats stats = session.pipeline().stats();
    monitor.stop();
    probe.stop();
    session.stop();
    const std::int64_t wall_after = monotonic_ns();
    const std::int64_t cpu_after = process_cpu_ns();
    getrusage(RUSAGE_SELF, &ru_after);
    const MachineTicks ticks_after = machine_ticks();
    (void)getloadavg(load_after, 3);
    cpu_hog.stop();
    const std::map<std::string, ThreadSample> threads = monitor.samples();
    if (timed_out) std::fprintf(stderr, "teleaid bench: timed out waiting for %g frames\n", *frames);

    const std::vector<FrameRecord>& records = recorder.records();
    const std::size_t skip = std::min(records.size(), static_cast<std::size_t>(*warmup));
    std::map<Quantity, Summary> summaries;
    std::map<Quantity, std::vector<double>> columns;
    for (Quantity q : bench::kQuantities) {
        std::vector<double>& col = columns[q];
        col.reserve(records.size());
        for (const FrameRecord& r : records) col.push_back(bench::quantity_us(r, q));
        summaries[q] = bench::summarise(std::vector<double>(col.begin() + static_cast<std::ptrdiff_t>(skip), col.end()));
    }
    std::uint64_t in_track = 0, in_acquire = 0, found = 0, gaps = 0, gaps_after_warmup = 0;
    std::vector<double> radii;
    std::vector<int> dropped_at;
    for (std::size_t i = 0; i < records.size(); ++i) {
        const FrameRecord& r = records[i];
        in_track += r.state == static_cast<std::uint8_t>(TrackerState::kTrack);
        in_acquire += r.state == static_cast<std::uint8_t>(TrackerState::kAcquire);
        found += r.found;
        if (r.ring_radius_px > 0) radii.push_back(r.ring_radius_px);
        if (i > 0 && r.sequence > records[i - 1].sequence + 1) {
            gaps += r.sequence - records[i - 1].sequence - 1;
            if (i >= skip) gaps_after_warmup += r.sequence - records[i - 1].sequence - 1;
            dropped_at.push_back(static_cast<int>(i));
        }
    }
    const double shown_fps = records.size() > 1
                                 ? (records.size() - 1) * 1e9 /
                                       static_cast<double>(records.back().times.shown_ns - records.front().times.shown_ns)
                                 : 0.0;
    const std::uint64_t dropped = stats.dropped_source + stats.dropped_vision + stats.dropped_display;
    const double shown_n = std::max<double>(1.0, static_cast<double>(records.size()));

    // Outputs for people.
    if (!csv_path.empty()) {
        if (Result<void> r = write_csv(csv_path, records, static_cast<int>(skip)); !r.ok())
            std::fprintf(stderr, "teleaid bench: %s\n", r.message().c_str());
    }
    char title[256];
    std::snprintf(title, sizeof title, "%s%s%dx%d %s %g fps: %zu shown, %llu dropped, e2e p99 %.2f ms",
                  label.c_str(), label.empty() ? "" : " | ", W, H, mode_arg.c_str(), *fps, records.size(), static_cast<unsigned long long>(dropped),
                  summaries[Quantity::e2e].p99 * 1e-3);
    if (!plot_path.empty()) {
        bench::PlotInput plot;
        plot.title = title;
        plot.target_us = target_us;
        const struct {
            Quantity q;
            Rgb colour;
        } cdf_series[] = {{Quantity::e2e, {0, 0, 0}},          {Quantity::vision, {30, 90, 220}},
                          {Quantity::threshold, {120, 180, 255}}, {Quantity::components, {0, 170, 170}},
                          {Quantity::ccc, {150, 100, 30}},      {Quantity::target, {170, 170, 0}},
                          {Quantity::pose, {200, 0, 200}},      {Quantity::queue, {0, 150, 0}},
                          {Quantity::capture, {140, 140, 140}}, {Quantity::compose, {240, 130, 0}},
                          {Quantity::present, {120, 0, 160}}};
        for (const auto& s : cdf_series) {
            const std::vector<double>& col = columns[s.q];
            plot.cdf.push_back({bench::quantity_name(s.q), s.colour,
                                std::vector<double>(col.begin() + static_cast<std::ptrdiff_t>(skip), col.end())});
        }
        for (const auto& s : {cdf_series[0], cdf_series[1], cdf_series[9], cdf_series[7]})
            plot.timeline.push_back({bench::quantity_name(s.q), s.colour, columns[s.q]});
        plot.dropped_at = dropped_at;
        plot.warmup = static_cast<int>(skip);
        if (Result<void> r = bench::write_plot(plot_path, plot); !r.ok())
            std::fprintf(stderr, "teleaid bench: %s\n", r.message().c_str());
    }
    std::string compare = "null";
    if (!no_compare && synthetic) {
        std::fprintf(stderr, "teleaid bench: side by side%s...\n", bench::compare_available() ? " with AprilTag 3" : "");
        compare = bench::compare_json(config, 20, compare_image);
    }

    // The summary: the last line of stdout.
    std::string stages = "{";
    bool first = true;
    for (Quantity q : bench::kQuantities) {
        if (q == Quantity::e2e) continue;
        stages += std::string(first ? "" : ", ") + "\"" + bench::quantity_name(q) + "\": " + bench::summary_json(summaries[q]);
        first = false;
    }
    stages += "}";
    std::string thread_json = "{";
    first = true;
    int fifo_threads = 0;
    for (const auto& [name, s] : threads) {
        fifo_threads += s.policy == SCHED_FIFO;
        thread_json += std::string(first ? "" : ", ") + "\"" + name + "\": {\"cpu_us_per_frame\": " +
                       bench::json_number(s.shown_at_sample ? s.cpu_ns * 1e-3 / s.shown_at_sample : NAN) +
                       ", \"involuntary_switches\": " + std::to_string(s.involuntary_switches) +
                       ", \"voluntary_switches\": " + std::to_string(s.voluntary_switches) + ", \"policy\": \"" +
                       policy_name(s.policy) + "\"}";
        first = false;
    }
    thread_json += "}";
    const double e2e_p99 = summaries[Quantity::e2e].p99;
    utsname un{};
    uname(&un);
    char head[2048];
    std::snprintf(
        head, sizeof head,
        "{\"label\": %s, \"source\": %s, \"size\": \"%dx%d\", \"mode\": \"%s\", \"trajectory\": \"%s\", "
        "\"fps_requested\": %g, \"frames\": %zu, \"warmup\": %zu, \"captured\": %llu, \"processed\": %llu, "
        "\"dropped\": %llu, \"dropped_by\": {\"source\": %llu, \"vision\": %llu, \"display\": %llu, "
        "\"sequence_gaps\": %llu, \"after_warmup\": %llu}, \"fps\": %s, \"timed_out\": %s, \"states\": {\"track\": %llu, \"acquire\": %llu}, "
        "\"found\": %llu, \"ring_radius_px\": %s, \"display\": %s, \"hog\": %s, \"pins\": [%d, %d, %d], "
        "\"fifo_priority\": %d, \"fifo_threads\": %d, ",
        json::quote(label).c_str(), json::quote(source_arg).c_str(), W, H, mode_arg.c_str(), synthetic ? trajectory.c_str() : "", *fps,
        records.size(), skip, static_cast<unsigned long long>(stats.captured),
        static_cast<unsigned long long>(stats.processed), static_cast<unsigned long long>(dropped),
        static_cast<unsigned long long>(stats.dropped_source), static_cast<unsigned long long>(stats.dropped_vision),
        static_cast<unsigned long long>(stats.dropped_display), static_cast<unsigned long long>(gaps), static_cast<unsigned long long>(gaps_after_warmup),
        bench::json_number(shown_fps, 2).c_str(),
        timed_out ? "true" : "false", static_cast<unsigned long long>(in_track),
        static_cast<unsigned long long>(in_acquire), static_cast<unsigned long long>(found),
        bench::json_number(bench::summarise(radii).p50, 2).c_str(),
        no_display ? "null"
                   : ("\"" + std::to_string(config.display.file_width) + "x" + std::to_string(config.display.file_height) +
                      (config.display.kind == DisplayParams::Kind::file ? " file" : " fbdev") + "\"")
                         .c_str(),
        hog ? "true" : "false", pins[0], pins[1], pins[2], config.pipeline.realtime_priority, fifo_threads);
    const double wall_s = static_cast<double>(wall_after - wall_before) * 1e-9;
    char tail[1024];
    std::snprintf(tail, sizeof tail,
                  "\"cpu_us_per_frame\": %s, \"cpu_percent\": %s, \"minor_faults_per_frame\": %s, "
                  "\"target_p99_us\": %s, \"p99_met\": %s, \"machine\": {\"cpu\": \"%s\", \"cpus\": %ld, "
                  "\"kernel\": \"%s\", \"load_before\": [%.2f, %.2f, %.2f], \"load_after\": [%.2f, %.2f, %.2f], "
                  "\"busy_percent\": %s}",
                  bench::json_number(static_cast<double>(cpu_after - cpu_before) * 1e-3 / shown_n).c_str(),
                  bench::json_number(static_cast<double>(cpu_after - cpu_before) * 1e-7 / std::max(wall_s, 1e-9)).c_str(),
                  bench::json_number(static_cast<double>(ru_after.ru_minflt - ru_before.ru_minflt) / shown_n, 2).c_str(),
                  target_us > 0 ? bench::json_number(target_us, 0).c_str() : "null",
                  target_us > 0 ? (e2e_p99 <= target_us ? "true" : "false") : "null", cpu_model().c_str(),
                  sysconf(_SC_NPROCESSORS_ONLN), un.release, load_before[0], load_before[1], load_before[2],
                  load_after[0], load_after[1], load_after[2],
                  bench::json_number(ticks_after.total > ticks_before.total
                                         ? 100.0 * static_cast<double>(ticks_after.busy - ticks_before.busy) /
                                               static_cast<double>(ticks_after.total - ticks_before.total)
                                         : NAN)
                      .c_str());
    // Capture -> datagram sent (the telemetry sink runs first on the display thread).
    std::string telemetry_json = "null";
    if (const TelemetrySink* t = session.telemetry()) {
        std::vector<double> sent_us;
        for (std::size_t i = skip; i < t->latencies_ns().size(); ++i) sent_us.push_back(t->latencies_ns()[i] * 1e-3);
        const bench::Summary sent = bench::summarise(sent_us);
        telemetry_json = "{\"capture_to_sent_us\": " + bench::summary_json(sent) + ", \"datagrams\": " +
                         std::to_string(t->datagrams()) + ", \"sent\": " + std::to_string(t->sender().sent()) +
                         ", \"dropped\": " + std::to_string(t->sender().dropped()) +
                         ", \"errors\": " + std::to_string(t->sender().errors()) + "}";
        std::fprintf(stderr, "teleaid bench: telemetry capture->sent p50 %.0f us, p99 %.0f us; %s\n", sent.p50, sent.p99,
                     t->summary().c_str());
    }
    std::string summary = head;
    summary += "\"e2e_us\": " + bench::summary_json(summaries[Quantity::e2e]) + ", \"stages\": " + stages +
               ", \"threads\": " + thread_json + ", \"machine_stalls\": " + (no_probe ? "null" : probe.json()) + ", " +
               tail + ", \"telemetry\": " + telemetry_json + ", \"compare\": " + compare + "}";
    std::fprintf(stderr, "teleaid bench: e2e p50 %.0f us, p99 %.0f us, max %.0f us; vision p99 %.0f us, compose p99 %.0f us; "
                 "%zu shown, %llu dropped\n",
                 summaries[Quantity::e2e].p50, e2e_p99, summaries[Quantity::e2e].max, summaries[Quantity::vision].p99,
                 summaries[Quantity::compose].p99, records.size(), static_cast<unsigned long long>(dropped));
    std::fflush(stderr);
    std::printf("%s\n", summary.c_str());
    std::fflush(stdout);
    return records.empty() || timed_out ? 1 : 0;
}

}  // namespace teleaid::app
