// The service's counters as a Prometheus text file ([service] metrics_file): node-exporter's
// textfile collector reads it (text exposition format 0.0.4). Written whole and atomically
// (image/atomic_file.hpp) every [service] metrics_interval_ms by the main thread of `teleaid
// run`; no listening socket. The names and labels are an interface (README "Metrics").
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
#include <string>

#include "teleaid/result.hpp"
#include "teleaid/vision/track_result.hpp"

namespace teleaid {

// Counts of frames as the operator sees them, fed by one thread (the display's, per frame shown)
// and read by another; relaxed atomics, no allocation. Latency is capture timestamp to screen.
class FrameMeter {
public:
    // Upper bounds of the latency buckets, seconds (a last bucket, +Inf, takes the rest).
    static constexpr std::array<double, 16> kBucketUpperS = {0.0005, 0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.015,
                                                             0.02,   0.03,  0.05,  0.075, 0.1,   0.25,   0.5,  1.0};
    static constexpr std::size_t kBuckets = kBucketUpperS.size() + 1;

    struct Counts {
        std::uint64_t found = 0;                                // frames with a pose
        std::uint64_t degraded = 0;                             // … on four CCCs
        std::uint64_t losses = 0;                               // a frame tracking without a pose right after one with
        std::array<std::uint64_t, kBuckets> latency_buckets{};  // per bucket, not cumulative
        std::uint64_t latency_count = 0;
        std::uint64_t latency_sum_ns = 0;
    };

    // `tracking`: the tracker was on (switched off from the panel, a frame without a pose is no loss).
    void record(bool found, bool degraded, bool tracking, std::int64_t latency_ns) noexcept;
    Counts counts() const noexcept;

private:
    std::atomic<std::uint64_t> found_{0}, degraded_{0}, losses_{0}, latency_count_{0}, latency_sum_ns_{0};
    std::array<std::atomic<std::uint64_t>, kBuckets> buckets_{};
    bool last_found_ = false;  // the recording thread's own
};

// The latency quantile q (0..1) of the frames counted between `before` and `now`, seconds,
// interpolated inside its bucket as Prometheus' histogram_quantile() does; NaN without frames.
double latency_quantile_s(const FrameMeter::Counts& before, const FrameMeter::Counts& now, double q);

// Everything the file reports. Frame counters are the process's totals (across reloads).
struct ServiceCounters {
    std::uint64_t captured = 0, processed = 0, shown = 0;
    std::uint64_t dropped_source = 0, dropped_vision = 0, dropped_display = 0;
    std::uint64_t source_errors = 0, sink_errors = 0;
    std::uint64_t camera_reopens = 0;  // a vanished live camera opened again (ReopeningSource)
    std::uint64_t reloads = 0;         // configs taken by SIGHUP
    FrameMeter::Counts frames;         // found, degraded, losses, latency histogram
    // Over the last interval (since the previous write): NaN on the first write, and the
    // quantiles NaN where no frame was shown in it.
    double latency_p50_s = 0.0, latency_p99_s = 0.0;
    double fps = 0.0;  // frames shown per second
    TrackerState state = TrackerState::kNotTracking;
    bool found = false;    // a pose on the last frame shown
    bool running = false;  // a pipeline runs (false while a start is retried)
    // The scene camera ([scene_source] with layout "paper"): its families are written only when
    // one ran. Frames and reopens are totals; `scene_lost` is its sign's state now.
    bool scene_camera = false;
    std::uint64_t scene_frames = 0, scene_reopens = 0;
    bool scene_lost = false;
};

// A sample's value as the file writes it: the shortest text that reads back as `v`, NaN, +Inf.
std::string prometheus_number(double v);

// The text file: # HELP and # TYPE for each family, then its samples.
std::string prometheus_text(const ServiceCounters& counters);
// Atomically, readable by node-exporter's user (0644, whatever the unit's UMask).
Result<void> write_prometheus_file(const std::string& path, const ServiceCounters& counters);

}  // namespace teleaid
