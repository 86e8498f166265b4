// The latency harness's per-frame record and its summaries: percentiles by nearest rank, and
// the stage times of one frame derived from its timestamps. Header-only, for `teleaid bench`
// (cmd_bench.cpp).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include "teleaid/image/frame.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid::bench {

// What the harness keeps of one frame shown (written on the display thread into a
// preallocated array, read after the run).
struct FrameRecord {
    FrameTimestamps times;
    StageTimes stages;                 // the tracker's vision stages, µs
    double process_us = 0.0;           // the whole tracker step
    std::uint64_t sequence = 0;        // the source's frame counter
    std::uint32_t dropped_before = 0;  // frames the source lost just before this one
    std::uint8_t state = 0;            // TrackerState
    bool found = false;
    float ring_radius_px = 0.0f;  // mean apparent outer radius of the CCCs measured (0: none)
};

inline double us_between(std::int64_t from_ns, std::int64_t to_ns) {
    if (from_ns <= 0 || to_ns <= 0) return NAN;
    return static_cast<double>(to_ns - from_ns) * 1e-3;
}

// The quantities the harness summarises, one column of the summary each.
enum class Quantity {
    e2e,  // capture timestamp → framebuffer shown
    threshold,
    components,
    ccc,
    target,
    pose,     // the tracker's own stage times
    vision,   // vision_start → vision_end (the tracker, the pose error, the AidFrame)
    queue,    // dequeue → vision start: waiting in the ring for the vision thread
    capture,  // capture timestamp → dequeue: the source (driver, pacer) to the pipeline
    handoff,  // vision end → compose start: the ring to the display thread
    compose,  // compose start → compose end: drawing the screen
    present,  // compose end → shown: pan / flip / vsync
};
inline constexpr Quantity kQuantities[] = {Quantity::e2e,     Quantity::threshold, Quantity::components,
                                           Quantity::ccc,     Quantity::target,    Quantity::pose,
                                           Quantity::vision,  Quantity::queue,     Quantity::capture,
                                           Quantity::handoff, Quantity::compose,   Quantity::present};

inline const char* quantity_name(Quantity q) {
    switch (q) {
        case Quantity::e2e: return "e2e";
        case Quantity::threshold: return "threshold";
        case Quantity::components: return "components";
        case Quantity::ccc: return "ccc";
        case Quantity::target: return "target";
        case Quantity::pose: return "pose";
        case Quantity::vision: return "vision";
        case Quantity::queue: return "queue";
        case Quantity::capture: return "capture";
        case Quantity::handoff: return "handoff";
        case Quantity::compose: return "compose";
        case Quantity::present: return "present";
    }
    return "?";
}

// One quantity of one frame in µs; NaN where the frame never reached that point.
inline double quantity_us(const FrameRecord& r, Quantity q) {
    const FrameTimestamps& t = r.times;
    switch (q) {
        case Quantity::e2e: return us_between(t.capture_ns, t.shown_ns);
        case Quantity::threshold: return r.stages.threshold_us;
        case Quantity::components: return r.stages.components_us;
        case Quantity::ccc: return r.stages.ccc_us;
        case Quantity::target: return r.stages.target_us;
        case Quantity::pose: return r.stages.pose_us;
        case Quantity::vision: return us_between(t.vision_start_ns, t.vision_end_ns);
        case Quantity::queue: return us_between(t.dequeue_ns, t.vision_start_ns);
        case Quantity::capture: return us_between(t.capture_ns, t.dequeue_ns);
        case Quantity::handoff: return us_between(t.vision_end_ns, t.compose_start_ns);
        case Quantity::compose: return us_between(t.compose_start_ns, t.compose_end_ns);
        case Quantity::present: return us_between(t.compose_end_ns, t.shown_ns);
    }
    return NAN;
}

struct Summary {
    std::size_t count = 0;
    double p50 = NAN, p90 = NAN, p99 = NAN, p999 = NAN, max = NAN, mean = NAN;
};

// Nearest-rank percentile of sorted values: the smallest value with at least p of them at or
// below it (so p99 of 100 values is the 99th, and the max is never interpolated away).
inline double percentile_sorted(const std::vector<double>& sorted, double p) {
    if (sorted.empty()) return NAN;
    const double rank = std::ceil(p * static_cast<double>(sorted.size()));
    const std::size_t i = static_cast<std::size_t>(std::clamp(rank, 1.0, static_cast<double>(sorted.size()))) - 1;
    return sorted[i];
}

// Summary of the finite values (NaN ones are frames that did not reach the stage).
inline Summary summarise(std::vector<double> values) {
    values.erase(std::remove_if(values.begin(), values.end(), [](double v) { return !std::isfinite(v); }),
                 values.end());
    Summary s;
    s.count = values.size();
    if (values.empty()) return s;
    std::sort(values.begin(), values.end());
    s.p50 = percentile_sorted(values, 0.50);
    s.p90 = percentile_sorted(values, 0.90);
    s.p99 = percentile_sorted(values, 0.99);
    s.p999 = percentile_sorted(values, 0.999);
    s.max = values.back();
    double sum = 0.0;
    for (double v : values) sum += v;
    s.mean = sum / static_cast<double>(values.size());
    return s;
}

inline std::string json_number(double v, int decimals = 1) {
    if (!std::isfinite(v)) return "null";
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

inline std::string summary_json(const Summary& s) {
    return "{\"p50\": " + json_number(s.p50) + ", \"p90\": " + json_number(s.p90) + ", \"p99\": " + json_number(s.p99) +
           ", \"p999\": " + json_number(s.p999) + ", \"max\": " + json_number(s.max) +
           ", \"mean\": " + json_number(s.mean) + ", \"n\": " + std::to_string(s.count) + "}";
}

}  // namespace teleaid::bench
