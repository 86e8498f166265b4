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
    r.only_keys(s, {"log_level", "status_interval_ms", "snapshot_file", "metrics_file", "metrics_interval_ms",
                    "retry_initial_ms", "retry_max_ms"});
    int level = 2;
    static constexpr std::string_view kLevels[] = {"trace", "debug", "info", "warn", "error"};
    for (int i = 0; i < 5; ++i)
        if (p.log_level == kLevels[i]) level = i;
    r.choice(s, "log_level", level, {"trace", "debug", "info", "warn", "error"});
    p.log_level = std::string(kLevels[level]);
    r.integer(s, "status_interval_ms", p.status_interval_ms, 50, 60000);
    r.string(s, "snapshot_file", p.snapshot_file);
    r.string(s, "metrics_file", p.metrics_file);
    r.integer(s, "metrics_interval_ms", p.metrics_interval_ms, 100, 600000);
}

void read_deprecated_retry_keys(Reader& r, const Section& source, const Section& service, Config& cfg) {
    // [service] retry_initial_ms / retry_max_ms were the start-up retry's own backoff; there is
    // one backoff now, [source] reopen_min_ms / reopen_max_ms. The old names still set it, where
    // the new ones are not given.
    struct Alias {
        const char* old_key;
        const char* new_key;
        int* value;
    };
    const Alias aliases[] = {{"retry_initial_ms", "reopen_min_ms", &cfg.source.reopen_min_ms},
                             {"retry_max_ms", "reopen_max_ms", &cfg.source.reopen_max_ms}};
    for (const Alias& a : aliases) {
        if (!service.get(a.old_key)) continue;
        int v = *a.value;
        r.integer(service, a.old_key, v, 1, 600000);
        const bool overridden = source.get(a.new_key) != nullptr;
        r.warn_key(r.line_of(service, a.old_key), service, a.old_key,
                   std::string("deprecated: use source.") + a.new_key + " (the one backoff for a camera or screen" +
                       " missing or vanished)" + (overridden ? "; source." + std::string(a.new_key) + " is used" : ""));
        if (!overridden) *a.value = v;
    }
    if (!r.failed() && cfg.source.reopen_max_ms < cfg.source.reopen_min_ms)
        r.fail_key(r.line_of(service, "retry_max_ms"), service, "retry_max_ms", "must be >= source.reopen_min_ms");
}

}  // namespace teleaid::config_detail
