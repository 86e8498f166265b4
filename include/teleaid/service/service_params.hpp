// [service]: how `teleaid run` behaves under systemd.
#pragma once

#include <string>

namespace teleaid {

struct ServiceParams {
    std::string log_level = "info";  // trace, debug, info, warn, error
    int status_interval_ms = 1000;   // how often STATUS= is refreshed
    // Where the panel's snapshot PNG goes; "": snapshot.png in the unit's StateDirectory=
    // ($STATE_DIRECTORY), else its RuntimeDirectory= ($RUNTIME_DIRECTORY), else
    // /tmp/teleaid-snapshot.png (service/unit_directories.hpp).
    std::string snapshot_file;
    // The Prometheus text file (service/metrics.hpp), rewritten every metrics_interval_ms; "": none.
    std::string metrics_file;
    int metrics_interval_ms = 5000;
    // A camera or screen missing at start is retried with [source] reopen_min_ms, reopen_max_ms
    // (capture/backoff.hpp); [service] retry_initial_ms, retry_max_ms are their deprecated names.
};

}  // namespace teleaid
