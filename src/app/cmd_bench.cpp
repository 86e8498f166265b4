// teleaid bench: the latency harness (issue 6). Runs the service's own threaded pipeline
// (LiveSession: capture, vision, display threads over SPSC rings, newest frame wins) from a
// source paced at a camera rate into the framebuffer, records every frame's timestamps and
// stage times in a sink on the display thread, and prints a JSON summary as the last line of
// stdout; optionally a CSV of every frame, a PNG plot and a side-by-side run against AprilTag.
#include <dirent.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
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
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "bench_compare.hpp"
#include "bench_plot.hpp"
#include "bench_stats.hpp"
#include "commands.hpp"
#include "config_option.hpp"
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
    std::uint64_t cpu_ns = 0;  // schedstat: time on a CPU
    std::uint64_t involuntary_switches = 0;
    std::uint64_t voluntary_switches = 0;
    int policy = SCHED_OTHER;
    std::uint64_t shown_at_sample = 0;  // frames shown when sampled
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
        return "{\"wakeups\": " + std::to_string(wakeups_) +
               ", \"max_late_us\": " + bench::json_number(max_late_ns_ * 1e-3) +
               ", \"late_over_1ms\": " + std::to_string(over_1ms_) +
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
    if (std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4],
                    &v[5], &v[6], &v[7], &v[8], &v[9]) >= 8) {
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
    std::fputs(
        "index,sequence,dropped_before,warmup,state,found,ring_radius_px,capture_ns,dequeue_ns,vision_start_ns,"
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

// The command line of `teleaid bench` (kBenchHelp).
struct BenchArgs {
    std::string config_path, source, mode, size, trajectory, pin, display, fb, csv_path, plot_path, label,
        compare_image;
    std::vector<std::string> telemetry;  // --telemetry HOST:PORT
    bool hog = false, no_display = false, no_compare = false, no_probe = false;
    double fps = 60, frames = 600, ring_px = 0, depth_mm = 0, prerender = 0, warmup = 10, fifo = 0, hog_cpu = 0,
           target_arg = -1;
    bool synthetic() const { return source == "synthetic"; }
    bool acquire() const { return mode == "acquire"; }
};

// The command line into `a`; a usage error's message, or nothing.
std::optional<std::string> parse_bench_args(Options& opt, BenchArgs& a) {
    a.config_path = opt.value("--config");
    a.source = opt.value("--source", "synthetic");
    a.mode = opt.value("--mode", "track");
    a.size = opt.value("--size");
    a.trajectory = opt.value("--trajectory", "still");
    a.pin = opt.value("--pin");
    a.display = opt.value("--display");
    a.fb = opt.value("--fb");
    a.csv_path = opt.value("--csv");
    a.plot_path = opt.value("--plot");
    a.label = opt.value("--label");
    a.compare_image = opt.value("--compare-image");
    a.hog = opt.flag("--hog");
    a.no_display = opt.flag("--no-display");
    a.no_compare = opt.flag("--no-compare");
    a.no_probe = opt.flag("--no-probe");
    a.telemetry = opt.values("--telemetry");
    auto fps = opt.number("--fps", 60), frames = opt.number("--frames", 600), ring_px = opt.number("--ring-size-px", 0),
         depth_mm = opt.number("--depth-mm", 0), prerender = opt.number("--prerender", 0),
         warmup = opt.number("--warmup", 10), fifo = opt.number("--fifo", 0),
         hog_cpu = opt.number("--hog-cpu", static_cast<double>(std::max(1L, sysconf(_SC_NPROCESSORS_ONLN)) - 1)),
         target_arg = opt.number("--target-us", -1);
    for (const auto* r : {&fps, &frames, &ring_px, &depth_mm, &prerender, &warmup, &fifo, &hog_cpu, &target_arg})
        if (!r->ok()) return r->message();
    a.fps = *fps, a.frames = *frames, a.ring_px = *ring_px, a.depth_mm = *depth_mm, a.prerender = *prerender;
    a.warmup = *warmup, a.fifo = *fifo, a.hog_cpu = *hog_cpu, a.target_arg = *target_arg;
    if (const auto rest = opt.rest(); !rest.empty()) return std::string("unexpected argument '" + rest[0] + "'");
    if (a.fps < 0 || a.frames < 1 || a.warmup < 0 || a.prerender < 0 || a.ring_px < 0 || a.depth_mm < 0 || a.fifo < 0 ||
        a.fifo > 99)
        return std::string("a number is out of range");
    if (a.mode != "track" && a.mode != "acquire") return std::string("--mode must be track or acquire");
    if (a.ring_px > 0 && a.depth_mm > 0) return std::string("give --ring-size-px or --depth-mm, not both");
    return std::nullopt;
}

// The bench's options over the config: the source, the camera size, the card scaled to the
// asked ring size or depth, the threads' pins and priority, the display; `pins` as used.
std::optional<std::string> apply_bench_args(const BenchArgs& a, Config& config, int pins[3]) {
    // The source.
    const bool synthetic = a.synthetic();
    if (synthetic) {
        config.source.kind = SourceParams::Kind::synthetic;
        config.source.trajectory = a.trajectory;
        config.source.live = true;
        config.source.frames = static_cast<int>(a.frames);
        config.source.prerender =
            static_cast<int>(a.prerender > 0 ? std::min(a.prerender, a.frames) : std::min(a.frames, 60.0));
    } else if (a.source.rfind("/dev/", 0) == 0) {
        config.source.kind = SourceParams::Kind::v4l2;
        config.source.device = a.source;
    } else {
        config.source.kind = SourceParams::Kind::y4m;
        config.source.path = a.source;
    }
    config.source.fps = static_cast<int>(a.fps);
    config.source.paced = a.fps > 0;
    if (!a.size.empty()) {
        int w = 0, h = 0;
        if (!parse_size(a.size, w, h)) return std::string("--size: expected WxH, got '" + a.size + "'");
        resize_camera(config.camera, w, h);
    }
    // Apparent CCC size (synthetic only: it changes the card the synthetic camera films).
    if ((a.ring_px > 0 || a.depth_mm > 0) && !synthetic)
        return std::string("--ring-size-px/--depth-mm need --source synthetic");
    // The synthetic card reaches card_margin_mm beyond the CCC centres (SceneParams); a ring
    // wider than that would hang off the card and never be found.
    const double card_margin_mm = SceneParams{}.card_margin_mm;
    const double max_ring_outer_mm = 2.0 * (card_margin_mm - 2.0);
    if (a.depth_mm > 0 && config.target.ring_outer_diameter_mm * kHomeDepthMm / a.depth_mm > max_ring_outer_mm)
        return std::string("--depth-mm " + std::to_string(a.depth_mm) + ": nearer than " +
                           std::to_string(config.target.ring_outer_diameter_mm * kHomeDepthMm / max_ring_outer_mm) +
                           " mm the synthetic card (scaled about the home pose) is too small for its rings; "
                           "use a larger --size for larger rings");
    if (a.depth_mm > 0) {
        // A card s times larger at 450 mm looks exactly like the real card at 450/s mm (the home
        // pose lies on the optical axis), and the trajectories all stay about that pose.
        const double s = kHomeDepthMm / a.depth_mm;
        for (auto& p : config.target.points_mm) p *= s;
        config.target.ring_outer_diameter_mm *= s;
        config.target.ring_inner_diameter_mm *= s;
    }
    if (a.ring_px > 0) {
        const double ratio = config.target.ring_inner_diameter_mm / config.target.ring_outer_diameter_mm;
        const double outer = 2.0 * a.ring_px * kHomeDepthMm / config.camera.fx;
        const double spacing = std::abs(config.target.points_mm[3].y() - config.target.points_mm[0].y());
        const double limit_mm =
            std::min(0.8 * spacing, max_ring_outer_mm * (a.depth_mm > 0 ? kHomeDepthMm / a.depth_mm : 1.0));
        if (outer > limit_mm)
            return std::string("--ring-size-px " + std::to_string(a.ring_px) +
                               ": rings that large would touch or hang "
                               "off the card (at most " +
                               std::to_string(0.5 * limit_mm * config.camera.fx / kHomeDepthMm) +
                               " px here; a larger --size gives larger rings)");
        config.target.ring_outer_diameter_mm = outer;
        config.target.ring_inner_diameter_mm = outer * ratio;
    }
    // Threads.
    pins[0] = config.pipeline.capture_cpu, pins[1] = config.pipeline.vision_cpu, pins[2] = config.pipeline.display_cpu;
    if (!a.pin.empty() && !parse_pins(a.pin, pins)) return std::string("--pin: expected C,V,D");
    if (a.hog && a.pin.empty() && pins[0] < 0 && pins[1] < 0 && pins[2] < 0) pins[0] = pins[1] = pins[2] = 0;
    config.pipeline.capture_cpu = pins[0];
    config.pipeline.vision_cpu = pins[1];
    config.pipeline.display_cpu = pins[2];
    if (a.fifo > 0) config.pipeline.realtime_priority = static_cast<int>(a.fifo);
    // Display.
    if (!a.display.empty()) {
        int w = 0, h = 0;
        if (!parse_size(a.display, w, h)) return std::string("--display: expected WxH, got '" + a.display + "'");
        config.display.kind = DisplayParams::Kind::file;
        config.display.file_width = w;
        config.display.file_height = h;
    }
    if (!a.fb.empty()) {
        config.display.kind = DisplayParams::Kind::file;
        config.display.file = a.fb;
    }
    return std::nullopt;
}

// What one run measured, besides every frame's record.
struct BenchRun {
    std::vector<FrameRecord> records;
    PipelineStats stats;
    std::map<std::string, ThreadSample> threads;
    std::string machine_stalls = "null";  // the stall probe's JSON
    std::string telemetry = "null";       // capture -> datagram sent, datagrams dropped
    bool timed_out = false;
    double load_before[3] = {0, 0, 0}, load_after[3] = {0, 0, 0};
    rusage ru_before{}, ru_after{};
    MachineTicks ticks_before, ticks_after;
    std::int64_t cpu_before = 0, cpu_after = 0, wall_before = 0, wall_after = 0;
};

// Runs the service's pipeline on `config` until the frames are shown (or the source ends, or
// the time is up), recording every frame, the threads and the machine around it.
Result<BenchRun> run_bench(const BenchArgs& a, const Config& config) {
    BenchRun run;
    LiveOptions options;
    options.mode = Pipeline::Mode::kLive;
    options.display = !a.no_display;
    options.telemetry_destinations = a.telemetry;
    auto created = LiveSession::create(config, options);
    if (!created) return created.error();
    LiveSession& session = **created;
    session.vision().set_force_acquire(a.acquire());
    // A goal, so the aid draws the pose error as in service.
    Goal goal = make_goal(Trajectory::goal_pose(), config.camera, config.target, std::time(nullptr));
    goal.name = "bench-goal";
    session.vision().set_goal(goal);
    const std::size_t capacity = static_cast<std::size_t>(a.frames) + 16;
    RecordingSink recorder(capacity);
    LiveSession::add_sink(session, &recorder);
    if (TelemetrySink* t = session.telemetry()) t->record_latencies(capacity);
    ThreadMonitor monitor(recorder);

    CpuHog cpu_hog;
    if (a.hog) {
        if (Result<void> r = cpu_hog.start(static_cast<int>(a.hog_cpu)); !r.ok()) return r.error();
        std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the hog is spinning before the clock starts
    }
    (void)getloadavg(run.load_before, 3);
    getrusage(RUSAGE_SELF, &run.ru_before);
    run.ticks_before = machine_ticks();
    run.cpu_before = process_cpu_ns();
    run.wall_before = monotonic_ns();
    if (Result<void> r = session.start(); !r.ok()) return r.error();
    monitor.start();
    StallProbe probe;
    if (!a.no_probe) probe.start(config.pipeline.realtime_priority);
    // File and synthetic sources end by themselves; a camera runs until enough frames are shown.
    const double period_s = a.fps > 0 ? 1.0 / a.fps : 0.01;
    const std::int64_t deadline = run.wall_before + static_cast<std::int64_t>((a.frames * period_s * 3.0 + 20.0) * 1e9);
    for (;;) {
        const PipelineStats st = session.pipeline().stats();
        if (st.finished || recorder.shown() >= static_cast<std::uint64_t>(a.frames)) break;
        if (monotonic_ns() > deadline) {
            run.timed_out = true;
            break;
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    run.stats = session.pipeline().stats();
    monitor.stop();
    probe.stop();
    session.stop();
    run.wall_after = monotonic_ns();
    run.cpu_after = process_cpu_ns();
    getrusage(RUSAGE_SELF, &run.ru_after);
    run.ticks_after = machine_ticks();
    (void)getloadavg(run.load_after, 3);
    cpu_hog.stop();
    run.threads = monitor.samples();
    if (!a.no_probe) run.machine_stalls = probe.json();
    if (run.timed_out) std::fprintf(stderr, "teleaid bench: timed out waiting for %g frames\n", a.frames);
    run.records = recorder.records();
    if (const TelemetrySink* t = session.telemetry()) {
        // The telemetry sink runs first on the display thread, for the frames the recorder has.
        std::vector<double> sent_us;
        for (std::size_t i = static_cast<std::size_t>(a.warmup); i < t->latencies_ns().size(); ++i)
            sent_us.push_back(static_cast<double>(t->latencies_ns()[i]) * 1e-3);
        const Summary sent = bench::summarise(sent_us);
        run.telemetry = "{\"capture_to_sent_us\": " + bench::summary_json(sent) +
                        ", \"datagrams\": " + std::to_string(t->datagrams()) +
                        ", \"sent\": " + std::to_string(t->sender().sent()) +
                        ", \"dropped\": " + std::to_string(t->sender().dropped()) +
                        ", \"errors\": " + std::to_string(t->sender().errors()) + "}";
        std::fprintf(stderr, "teleaid bench: telemetry capture->sent p50 %.0f us, p99 %.0f us; %s\n", sent.p50,
                     sent.p99, t->summary().c_str());
    }
    return run;
}

// The run's frames after the warm-up, summed up.
struct BenchTotals {
    std::size_t skip = 0;  // warm-up frames left out of the summaries
    std::map<Quantity, Summary> summaries;
    std::map<Quantity, std::vector<double>> columns;  // every frame, warm-up included
    std::uint64_t in_track = 0, in_acquire = 0, found = 0, gaps = 0, gaps_after_warmup = 0;
    std::vector<double> radii;
    std::vector<int> dropped_at;
    double shown_fps = 0.0;
    std::uint64_t dropped = 0;
    double shown_n = 1.0;
};

BenchTotals total_up(const BenchArgs& a, const BenchRun& run) {
    BenchTotals t;
    const std::vector<FrameRecord>& records = run.records;
    t.skip = std::min(records.size(), static_cast<std::size_t>(a.warmup));
    for (Quantity q : bench::kQuantities) {
        std::vector<double>& col = t.columns[q];
        col.reserve(records.size());
        for (const FrameRecord& r : records) col.push_back(bench::quantity_us(r, q));
        t.summaries[q] =
            bench::summarise(std::vector<double>(col.begin() + static_cast<std::ptrdiff_t>(t.skip), col.end()));
    }
    for (std::size_t i = 0; i < records.size(); ++i) {
        const FrameRecord& r = records[i];
        t.in_track += r.state == static_cast<std::uint8_t>(TrackerState::kTrack);
        t.in_acquire += r.state == static_cast<std::uint8_t>(TrackerState::kAcquire);
        t.found += r.found;
        if (r.ring_radius_px > 0) t.radii.push_back(r.ring_radius_px);
        if (i > 0 && r.sequence > records[i - 1].sequence + 1) {
            t.gaps += r.sequence - records[i - 1].sequence - 1;
            if (i >= t.skip) t.gaps_after_warmup += r.sequence - records[i - 1].sequence - 1;
            t.dropped_at.push_back(static_cast<int>(i));
        }
    }
    t.shown_fps = records.size() > 1
                      ? (records.size() - 1) * 1e9 /
                            static_cast<double>(records.back().times.shown_ns - records.front().times.shown_ns)
                      : 0.0;
    t.dropped = run.stats.dropped_source + run.stats.dropped_vision + run.stats.dropped_display;
    t.shown_n = std::max<double>(1.0, static_cast<double>(records.size()));
    return t;
}

// --csv and --plot, for people; failures are reported, not fatal.
void write_pictures(const BenchArgs& a, const BenchRun& run, const BenchTotals& t, int W, int H, double target_us) {
    if (!a.csv_path.empty()) {
        if (Result<void> r = write_csv(a.csv_path, run.records, static_cast<int>(t.skip)); !r.ok())
            std::fprintf(stderr, "teleaid bench: %s\n", r.message().c_str());
    }
    if (a.plot_path.empty()) return;
    char title[256];
    std::snprintf(title, sizeof title, "%s%s%dx%d %s %g fps: %zu shown, %llu dropped, e2e p99 %.2f ms", a.label.c_str(),
                  a.label.empty() ? "" : " | ", W, H, a.mode.c_str(), a.fps, run.records.size(),
                  static_cast<unsigned long long>(t.dropped), t.summaries.at(Quantity::e2e).p99 * 1e-3);
    bench::PlotInput plot;
    plot.title = title;
    plot.target_us = target_us;
    const struct {
        Quantity q;
        Rgb colour;
    } cdf_series[] = {{Quantity::e2e, {0, 0, 0}},
                      {Quantity::vision, {30, 90, 220}},
                      {Quantity::threshold, {120, 180, 255}},
                      {Quantity::components, {0, 170, 170}},
                      {Quantity::ccc, {150, 100, 30}},
                      {Quantity::target, {170, 170, 0}},
                      {Quantity::pose, {200, 0, 200}},
                      {Quantity::queue, {0, 150, 0}},
                      {Quantity::capture, {140, 140, 140}},
                      {Quantity::compose, {240, 130, 0}},
                      {Quantity::present, {120, 0, 160}}};
    for (const auto& s : cdf_series) {
        const std::vector<double>& col = t.columns.at(s.q);
        plot.cdf.push_back({bench::quantity_name(s.q), s.colour,
                            std::vector<double>(col.begin() + static_cast<std::ptrdiff_t>(t.skip), col.end())});
    }
    for (const auto& s : {cdf_series[0], cdf_series[1], cdf_series[9], cdf_series[7]})
        plot.timeline.push_back({bench::quantity_name(s.q), s.colour, t.columns.at(s.q)});
    plot.dropped_at = t.dropped_at;
    plot.warmup = static_cast<int>(t.skip);
    if (Result<void> r = bench::write_plot(a.plot_path, plot); !r.ok())
        std::fprintf(stderr, "teleaid bench: %s\n", r.message().c_str());
}

// The summary, the last line of stdout (bench/RESULTS.md and scripts/bench.sh read it).
std::string summary_json(const BenchArgs& a, const Config& config, const BenchRun& run, const BenchTotals& t,
                         const int pins[3], double target_us, const std::string& compare) {
    const int W = config.camera.width, H = config.camera.height;
    const bool synthetic = a.synthetic();
    const std::vector<FrameRecord>& records = run.records;
    const PipelineStats& stats = run.stats;
    std::string stages = "{";
    bool first = true;
    for (Quantity q : bench::kQuantities) {
        if (q == Quantity::e2e) continue;
        stages += std::string(first ? "" : ", ") + "\"" + bench::quantity_name(q) +
                  "\": " + bench::summary_json(t.summaries.at(q));
        first = false;
    }
    stages += "}";
    std::string thread_json = "{";
    first = true;
    int fifo_threads = 0;
    for (const auto& [name, s] : run.threads) {
        fifo_threads += s.policy == SCHED_FIFO;
        thread_json += std::string(first ? "" : ", ") + "\"" + name + "\": {\"cpu_us_per_frame\": " +
                       bench::json_number(s.shown_at_sample ? s.cpu_ns * 1e-3 / s.shown_at_sample : NAN) +
                       ", \"involuntary_switches\": " + std::to_string(s.involuntary_switches) +
                       ", \"voluntary_switches\": " + std::to_string(s.voluntary_switches) + ", \"policy\": \"" +
                       policy_name(s.policy) + "\"}";
        first = false;
    }
    thread_json += "}";
    const double e2e_p99 = t.summaries.at(Quantity::e2e).p99;
    utsname un{};
    uname(&un);
    char head[2048];
    std::snprintf(
        head, sizeof head,
        "{\"label\": %s, \"source\": %s, \"size\": \"%dx%d\", \"mode\": \"%s\", \"trajectory\": \"%s\", "
        "\"fps_requested\": %g, \"frames\": %zu, \"warmup\": %zu, \"captured\": %llu, \"processed\": %llu, "
        "\"dropped\": %llu, \"dropped_by\": {\"source\": %llu, \"vision\": %llu, \"display\": %llu, "
        "\"sequence_gaps\": %llu, \"after_warmup\": %llu}, \"fps\": %s, \"timed_out\": %s, "
        "\"states\": {\"track\": %llu, \"acquire\": %llu}, "
        "\"found\": %llu, \"ring_radius_px\": %s, \"display\": %s, \"hog\": %s, \"pins\": [%d, %d, %d], "
        "\"fifo_priority\": %d, \"fifo_threads\": %d, ",
        json::quote(a.label).c_str(), json::quote(a.source).c_str(), W, H, a.mode.c_str(),
        synthetic ? a.trajectory.c_str() : "", a.fps, records.size(), t.skip,
        static_cast<unsigned long long>(stats.captured), static_cast<unsigned long long>(stats.processed),
        static_cast<unsigned long long>(t.dropped), static_cast<unsigned long long>(stats.dropped_source),
        static_cast<unsigned long long>(stats.dropped_vision), static_cast<unsigned long long>(stats.dropped_display),
        static_cast<unsigned long long>(t.gaps), static_cast<unsigned long long>(t.gaps_after_warmup),
        bench::json_number(t.shown_fps, 2).c_str(), run.timed_out ? "true" : "false",
        static_cast<unsigned long long>(t.in_track), static_cast<unsigned long long>(t.in_acquire),
        static_cast<unsigned long long>(t.found), bench::json_number(bench::summarise(t.radii).p50, 2).c_str(),
        a.no_display
            ? "null"
            : ("\"" + std::to_string(config.display.file_width) + "x" + std::to_string(config.display.file_height) +
               (config.display.kind == DisplayParams::Kind::file ? " file" : " fbdev") + "\"")
                  .c_str(),
        a.hog ? "true" : "false", pins[0], pins[1], pins[2], config.pipeline.realtime_priority, fifo_threads);
    const double wall_s = static_cast<double>(run.wall_after - run.wall_before) * 1e-9;
    const double cpu_ns = static_cast<double>(run.cpu_after - run.cpu_before);
    char tail[1024];
    std::snprintf(
        tail, sizeof tail,
        "\"cpu_us_per_frame\": %s, \"cpu_percent\": %s, \"minor_faults_per_frame\": %s, "
        "\"target_p99_us\": %s, \"p99_met\": %s, \"machine\": {\"cpu\": \"%s\", \"cpus\": %ld, "
        "\"kernel\": \"%s\", \"load_before\": [%.2f, %.2f, %.2f], \"load_after\": [%.2f, %.2f, %.2f], "
        "\"busy_percent\": %s}",
        bench::json_number(cpu_ns * 1e-3 / t.shown_n).c_str(),
        bench::json_number(cpu_ns * 1e-7 / std::max(wall_s, 1e-9)).c_str(),
        bench::json_number(static_cast<double>(run.ru_after.ru_minflt - run.ru_before.ru_minflt) / t.shown_n, 2)
            .c_str(),
        target_us > 0 ? bench::json_number(target_us, 0).c_str() : "null",
        target_us > 0 ? (e2e_p99 <= target_us ? "true" : "false") : "null", cpu_model().c_str(),
        sysconf(_SC_NPROCESSORS_ONLN), un.release, run.load_before[0], run.load_before[1], run.load_before[2],
        run.load_after[0], run.load_after[1], run.load_after[2],
        bench::json_number(run.ticks_after.total > run.ticks_before.total
                               ? 100.0 * static_cast<double>(run.ticks_after.busy - run.ticks_before.busy) /
                                     static_cast<double>(run.ticks_after.total - run.ticks_before.total)
                               : NAN)
            .c_str());
    std::string summary = head;
    summary += "\"e2e_us\": " + bench::summary_json(t.summaries.at(Quantity::e2e)) + ", \"stages\": " + stages +
               ", \"threads\": " + thread_json + ", \"machine_stalls\": " + run.machine_stalls + ", " + tail +
               ", \"telemetry\": " + run.telemetry + ", \"compare\": " + compare + "}";
    return summary;
}

}  // namespace

int cmd_bench(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.printed_help(kBenchHelp)) return 0;
    const auto usage_error = [](const std::string& what) {
        std::fprintf(stderr, "teleaid bench: %s\n%s", what.c_str(), kBenchHelp);
        return 2;
    };
    BenchArgs a;
    if (const auto bad = parse_bench_args(opt, a)) return usage_error(*bad);
    auto loaded = config_or_default(a.config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid bench: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    int pins[3] = {-1, -1, -1};
    if (const auto bad = apply_bench_args(a, config, pins)) return usage_error(*bad);
    const int W = config.camera.width, H = config.camera.height;
    // The targets: 640×480 p99 ≤ 3 ms (track) / 4 ms (acquire), 1920×1080 ≤ 8 ms.
    double target_us = a.target_arg;
    if (target_us < 0) {
        target_us = 0;
        if (W * H <= 640 * 480)
            target_us = a.acquire() ? 4000 : 3000;
        else if (W == 1920 && H == 1080)
            target_us = 8000;
    }

    std::fprintf(stderr, "teleaid bench: %dx%d %s, %s at %g fps, %d frames%s\n", W, H, a.mode.c_str(), a.source.c_str(),
                 a.fps, static_cast<int>(a.frames),
                 a.synthetic() ? (" (rendering " + std::to_string(config.source.prerender) + " first)").c_str() : "");
    auto measured = run_bench(a, config);
    if (!measured) {
        std::fprintf(stderr, "teleaid bench: %s\n", measured.message().c_str());
        return 1;
    }
    const BenchRun& run = *measured;
    const BenchTotals t = total_up(a, run);
    write_pictures(a, run, t, W, H, target_us);
    std::string compare = "null";
    if (!a.no_compare && a.synthetic()) {
        const char* with = bench::compare_available() ? " with AprilTag 3" : "";
        std::fprintf(stderr, "teleaid bench: side by side%s...\n", with);
        compare = bench::compare_json(config, 20, a.compare_image);
    }
    const std::string summary = summary_json(a, config, run, t, pins, target_us, compare);
    const Summary& e2e = t.summaries.at(Quantity::e2e);
    std::fprintf(stderr,
                 "teleaid bench: e2e p50 %.0f us, p99 %.0f us, max %.0f us; vision p99 %.0f us, compose p99 %.0f us; "
                 "%zu shown, %llu dropped\n",
                 e2e.p50, e2e.p99, e2e.max, t.summaries.at(Quantity::vision).p99, t.summaries.at(Quantity::compose).p99,
                 run.records.size(), static_cast<unsigned long long>(t.dropped));
    std::fflush(stderr);
    std::printf("%s\n", summary.c_str());
    std::fflush(stdout);
    return run.records.empty() || run.timed_out ? 1 : 0;
}

}  // namespace teleaid::app
