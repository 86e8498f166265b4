#include "sections.hpp"

namespace teleaid::config_detail {

void read_pipeline_section(Reader& r, const Section& s, Config& cfg) {
    PipelineParams& p = cfg.pipeline;
    r.only_keys(s, {"ring_capacity", "capture_cpu", "vision_cpu", "display_cpu", "realtime_priority", "lock_memory"});
    r.integer(s, "ring_capacity", p.ring_capacity, 2, 64);
    r.integer(s, "capture_cpu", p.capture_cpu, -1, 1023);
    r.integer(s, "vision_cpu", p.vision_cpu, -1, 1023);
    r.integer(s, "display_cpu", p.display_cpu, -1, 1023);
    r.integer(s, "realtime_priority", p.realtime_priority, 0, 99);
    r.boolean(s, "lock_memory", p.lock_memory);
}

void read_service_section(Reader& r, const Section& s, Config& cfg) {
    ServiceParams& p = cfg.service;
    r.only_keys(s, {"log_level", "status_interval_ms", "retry_initial_ms", "retry_max_ms"});
    int level = 2;
    static constexpr std::string_view kLevels[] = {"trace", "debug", "info", "warn", "error"};
    for (int i = 0; i < 5; ++i)
        if (p.log_level == kLevels[i]) level = i;
    r.choice(s, "log_level", level, {"trace", "debug", "info", "warn", "error"});
    p.log_level = std::string(kLevels[level]);
    r.integer(s, "status_interval_ms", p.status_interval_ms, 50, 60000);
    r.integer(s, "retry_initial_ms", p.retry_initial_ms, 10, 60000);
    r.integer(s, "retry_max_ms", p.retry_max_ms, 10, 600000);
}

}  // namespace teleaid::config_detail
