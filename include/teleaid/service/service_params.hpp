// [service]: how `teleaid run` behaves under systemd.
#pragma once

#include <string>

namespace teleaid {

struct ServiceParams {
    std::string log_level = "info";  // trace, debug, info, warn, error
    int status_interval_ms = 1000;   // how often STATUS= is refreshed
    // A camera or screen missing at start is retried with [source] reopen_min_ms, reopen_max_ms
    // (capture/backoff.hpp); [service] retry_initial_ms, retry_max_ms are their deprecated names.
};

}  // namespace teleaid
