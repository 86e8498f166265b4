#include "teleaid/service/metrics.hpp"

#include <charconv>
#include <cmath>
#include <limits>

#include "teleaid/image/atomic_file.hpp"

namespace teleaid {
namespace {

// In whole nanoseconds, so that a latency of exactly a bound falls in its bucket (le = "<=").
std::size_t bucket_of(std::int64_t latency_ns) {
    for (std::size_t i = 0; i < FrameMeter::kBucketUpperS.size(); ++i)
        if (latency_ns <= std::llround(FrameMeter::kBucketUpperS[i] * 1e9)) return i;
    return FrameMeter::kBuckets - 1;
}

}  // namespace

std::string prometheus_number(double v) {
    if (std::isnan(v)) return "NaN";
    if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
    char buf[40];
    // Plain decimals where they stay short (bucket bounds read "0.0005", not "5e-04").
    const double a = std::abs(v);
    const bool plain = a == 0.0 || (a >= 1e-4 && a < 1e15);
    const auto r = plain ? std::to_chars(buf, buf + sizeof buf, v, std::chars_format::fixed)
                         : std::to_chars(buf, buf + sizeof buf, v);
    return std::string(buf, r.ptr);
}

namespace {

std::string number(double v) { return prometheus_number(v); }

std::string number(std::uint64_t v) { return std::to_string(v); }

class Text {
public:
    void family(const char* name, const char* type, const char* help) {
        out_ += std::string("# HELP ") + name + " " + help + "\n# TYPE " + name + " " + type + "\n";
    }
    void sample(const std::string& name, const std::string& labels, const std::string& value) {
        out_ += name + (labels.empty() ? "" : "{" + labels + "}") + " " + value + "\n";
    }
    std::string take() { return std::move(out_); }

private:
    std::string out_;
};

}  // namespace

void FrameMeter::record(bool found, bool degraded, bool tracking, std::int64_t latency_ns) noexcept {
    if (found) found_.fetch_add(1, std::memory_order_relaxed);
    if (found && degraded) degraded_.fetch_add(1, std::memory_order_relaxed);
    if (last_found_ && !found && tracking) losses_.fetch_add(1, std::memory_order_relaxed);
    last_found_ = found;
    if (latency_ns < 0) return;
    buckets_[bucket_of(latency_ns)].fetch_add(1, std::memory_order_relaxed);
    latency_sum_ns_.fetch_add(static_cast<std::uint64_t>(latency_ns), std::memory_order_relaxed);
    latency_count_.fetch_add(1, std::memory_order_relaxed);
}

FrameMeter::Counts FrameMeter::counts() const noexcept {
    Counts c;
    c.found = found_.load(std::memory_order_relaxed);
    c.degraded = degraded_.load(std::memory_order_relaxed);
    c.losses = losses_.load(std::memory_order_relaxed);
    c.latency_sum_ns = latency_sum_ns_.load(std::memory_order_relaxed);
    c.latency_count = 0;
    // The count is the buckets' sum, so the histogram stays consistent with itself however the
    // reads interleave with the display thread's updates.
    for (std::size_t i = 0; i < kBuckets; ++i) {
        c.latency_buckets[i] = buckets_[i].load(std::memory_order_relaxed);
        c.latency_count += c.latency_buckets[i];
    }
    return c;
}

double latency_quantile_s(const FrameMeter::Counts& before, const FrameMeter::Counts& now, double q) {
    std::array<double, FrameMeter::kBuckets> n{};
    double total = 0.0;
    for (std::size_t i = 0; i < FrameMeter::kBuckets; ++i) {
        n[i] = static_cast<double>(now.latency_buckets[i] - before.latency_buckets[i]);
        total += n[i];
    }
    if (total <= 0.0) return std::numeric_limits<double>::quiet_NaN();
    const double rank = q * total;
    double below = 0.0;
    for (std::size_t i = 0; i < FrameMeter::kBuckets; ++i) {
        if (n[i] > 0.0 && below + n[i] >= rank) {
            // The +Inf bucket has no upper edge: its lower one is the answer, as in Prometheus.
            if (i == FrameMeter::kBuckets - 1) return FrameMeter::kBucketUpperS.back();
            const double lo = i == 0 ? 0.0 : FrameMeter::kBucketUpperS[i - 1];
            return lo + (FrameMeter::kBucketUpperS[i] - lo) * (rank - below) / n[i];
        }
        below += n[i];
    }
    return FrameMeter::kBucketUpperS.back();
}

std::string prometheus_text(const ServiceCounters& c) {
    Text t;
    t.family("teleaid_up", "gauge", "1 while a pipeline runs, 0 while a start is retried.");
    t.sample("teleaid_up", "", c.running ? "1" : "0");
    t.family("teleaid_frames_total", "counter", "Frames by stage: grabbed from the camera, through vision, shown.");
    t.sample("teleaid_frames_total", "stage=\"captured\"", number(c.captured));
    t.sample("teleaid_frames_total", "stage=\"processed\"", number(c.processed));
    t.sample("teleaid_frames_total", "stage=\"shown\"", number(c.shown));
    t.family("teleaid_frames_dropped_total", "counter",
             "Frames dropped, by cause: lost before capture, vision busy, a newer one to show.");
    t.sample("teleaid_frames_dropped_total", "cause=\"source\"", number(c.dropped_source));
    t.sample("teleaid_frames_dropped_total", "cause=\"vision\"", number(c.dropped_vision));
    t.sample("teleaid_frames_dropped_total", "cause=\"display\"", number(c.dropped_display));
    t.family("teleaid_frames_found_total", "counter", "Frames shown with the target's pose.");
    t.sample("teleaid_frames_found_total", "", number(c.frames.found));
    t.family("teleaid_frames_degraded_total", "counter", "Frames shown with a pose from four of the five CCCs.");
    t.sample("teleaid_frames_degraded_total", "", number(c.frames.degraded));
    t.family("teleaid_target_losses_total", "counter",
             "Times the target was lost: a frame tracking without a pose after one with.");
    t.sample("teleaid_target_losses_total", "", number(c.frames.losses));
    t.family("teleaid_camera_errors_total", "counter", "Grab errors of the camera (a vanished device, a stall).");
    t.sample("teleaid_camera_errors_total", "", number(c.source_errors));
    t.family("teleaid_camera_reopens_total", "counter", "Times a vanished camera was opened again.");
    t.sample("teleaid_camera_reopens_total", "", number(c.camera_reopens));
    t.family("teleaid_display_errors_total", "counter", "Frames a sink (screen, log, recording) failed on.");
    t.sample("teleaid_display_errors_total", "", number(c.sink_errors));
    t.family("teleaid_reloads_total", "counter", "Configs taken by a reload (SIGHUP).");
    t.sample("teleaid_reloads_total", "", number(c.reloads));
    if (c.scene_camera) {
        t.family("teleaid_scene_frames_total", "counter", "Pictures grabbed from the scene camera.");
        t.sample("teleaid_scene_frames_total", "", number(c.scene_frames));
        t.family("teleaid_scene_camera_reopens_total", "counter", "Times a vanished scene camera was opened again.");
        t.sample("teleaid_scene_camera_reopens_total", "", number(c.scene_reopens));
        t.family("teleaid_scene_camera_lost", "gauge", "1 while the scene's area shows the camera lost.");
        t.sample("teleaid_scene_camera_lost", "", c.scene_lost ? "1" : "0");
    }
    t.family("teleaid_tracker_state", "gauge", "The tracker's state on the last frame shown (1 for the current one).");
    for (TrackerState s : {TrackerState::kNotTracking, TrackerState::kAcquire, TrackerState::kTrack})
        t.sample("teleaid_tracker_state", std::string("state=\"") + to_string(s) + "\"", c.state == s ? "1" : "0");
    t.family("teleaid_target_found", "gauge", "1 when the last frame shown had a pose.");
    t.sample("teleaid_target_found", "", c.found ? "1" : "0");
    t.family("teleaid_fps", "gauge", "Frames shown per second since the previous write (NaN on the first).");
    t.sample("teleaid_fps", "", number(c.fps));
    t.family("teleaid_latency_seconds", "histogram", "Capture timestamp to screen, per frame shown.");
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i < FrameMeter::kBuckets; ++i) {
        cumulative += c.frames.latency_buckets[i];
        const std::string le = i + 1 < FrameMeter::kBuckets ? number(FrameMeter::kBucketUpperS[i]) : "+Inf";
        t.sample("teleaid_latency_seconds_bucket", "le=\"" + le + "\"", number(cumulative));
    }
    t.sample("teleaid_latency_seconds_sum", "", number(static_cast<double>(c.frames.latency_sum_ns) * 1e-9));
    t.sample("teleaid_latency_seconds_count", "", number(cumulative));
    t.family("teleaid_latency_window_seconds", "gauge",
             "Capture-to-screen latency quantiles over the last interval (NaN without frames).");
    t.sample("teleaid_latency_window_seconds", "quantile=\"0.5\"", number(c.latency_p50_s));
    t.sample("teleaid_latency_window_seconds", "quantile=\"0.99\"", number(c.latency_p99_s));
    return t.take();
}

Result<void> write_prometheus_file(const std::string& path, const ServiceCounters& counters) {
    return write_file_atomically(path, prometheus_text(counters), 0644);
}

}  // namespace teleaid
