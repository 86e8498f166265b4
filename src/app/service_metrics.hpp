// `teleaid run`'s side of [service] metrics_file (service/metrics.hpp): the sink that counts the
// frames shown, and the file rewritten every metrics_interval_ms with the process's totals.
#pragma once

#include <cstdint>
#include <string>

#include "teleaid/capture/source.hpp"
#include "teleaid/pipeline/frame_sink.hpp"
#include "teleaid/pipeline/pipeline.hpp"
#include "teleaid/pipeline/scene_capture.hpp"
#include "teleaid/service/metrics.hpp"
#include "teleaid/service/service_params.hpp"

namespace teleaid::app {

// Every frame shown into a FrameMeter (display thread; allocates nothing).
class MetricsSink : public FrameSink {
public:
    explicit MetricsSink(FrameMeter& meter) : meter_(meter) {}
    Result<void> consume(CapturedFrame& frame, const AidFrame& aid) override;

private:
    FrameMeter& meter_;
};

// The frame counters of one pipeline's stats and its source (a ReopeningSource's reopens), and
// of its scene camera where it has one, added to `into`; the tracker state, `found` and the
// scene's sign taken from them.
void add_session(ServiceCounters& into, const PipelineStats& stats, const Source& source, const SceneCapture* scene);

class MetricsFile {
public:
    // [service] metrics_file and metrics_interval_ms (a reload may change them).
    void configure(const ServiceParams& params);
    // Writes `counters` (with the last interval's fps and latency quantiles from `meter`) when
    // the interval has passed since the last write, or always with `force`. A failed write is
    // logged once until one succeeds again.
    void update(std::int64_t now_ns, ServiceCounters counters, const FrameMeter& meter, bool force = false);

private:
    std::string path_;
    std::int64_t interval_ns_ = 0;
    std::int64_t last_ns_ = 0;
    FrameMeter::Counts last_counts_;
    std::uint64_t last_shown_ = 0;
    bool failing_ = false;
};

}  // namespace teleaid::app
