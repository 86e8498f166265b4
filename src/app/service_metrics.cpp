#include "service_metrics.hpp"

#include <cmath>

#include <spdlog/spdlog.h>

#include "teleaid/capture/reopening_source.hpp"

namespace teleaid::app {

Result<void> MetricsSink::consume(CapturedFrame& frame, const AidFrame& aid) {
    // The display sink, before this one, stamped when the frame reached the screen.
    const std::int64_t shown_ns = frame.times.shown_ns ? frame.times.shown_ns : monotonic_ns();
    const std::int64_t latency_ns = frame.times.capture_ns > 0 ? shown_ns - frame.times.capture_ns : -1;
    meter_.record(aid.track.found, aid.track.degraded, aid.track.state != TrackerState::kNotTracking, latency_ns);
    return {};
}

namespace {

std::uint64_t reopens_of(const Source& source) {
    const auto* reopening = dynamic_cast<const ReopeningSource*>(&source);
    return reopening ? static_cast<std::uint64_t>(reopening->reconnects()) : 0;
}

}  // namespace

void add_session(ServiceCounters& into, const PipelineStats& st, const Source& source, const SceneCapture* scene) {
    into.captured += st.captured;
    into.processed += st.processed;
    into.shown += st.shown;
    into.dropped_source += st.dropped_source;
    into.dropped_vision += st.dropped_vision;
    into.dropped_display += st.dropped_display;
    into.source_errors += st.source_errors;
    into.sink_errors += st.sink_errors;
    into.camera_reopens += reopens_of(source);
    into.state = st.state;
    into.found = st.found;
    if (scene) {
        into.scene_camera = true;
        into.scene_frames += scene->frames();
        into.scene_reopens += reopens_of(scene->source());
        into.scene_lost = scene->lost();
    }
}

void MetricsFile::configure(const ServiceParams& params) {
    if (params.metrics_file != path_ && !params.metrics_file.empty())
        spdlog::info("metrics: {} every {} ms", params.metrics_file, params.metrics_interval_ms);
    path_ = params.metrics_file;
    interval_ns_ = static_cast<std::int64_t>(params.metrics_interval_ms) * 1'000'000;
}

void MetricsFile::update(std::int64_t now_ns, ServiceCounters counters, const FrameMeter& meter, bool force) {
    if (path_.empty() || (!force && last_ns_ > 0 && now_ns - last_ns_ < interval_ns_)) return;
    counters.frames = meter.counts();
    // The interval's figures need a previous write: the first one has none (NaN).
    const bool have_interval = last_ns_ > 0 && now_ns > last_ns_ && counters.shown >= last_shown_;
    const FrameMeter::Counts& since = have_interval ? last_counts_ : counters.frames;
    counters.latency_p50_s = latency_quantile_s(since, counters.frames, 0.5);
    counters.latency_p99_s = latency_quantile_s(since, counters.frames, 0.99);
    counters.fps =
        have_interval ? static_cast<double>(counters.shown - last_shown_) * 1e9 / static_cast<double>(now_ns - last_ns_)
                      : std::nan("");
    if (Result<void> w = write_prometheus_file(path_, counters); !w.ok()) {
        if (!failing_) spdlog::error("metrics: {}", w.message());
        failing_ = true;
    } else {
        if (failing_) spdlog::info("metrics: {} written again", path_);
        failing_ = false;
    }
    last_ns_ = now_ns;
    last_counts_ = counters.frames;
    last_shown_ = counters.shown;
}

}  // namespace teleaid::app
