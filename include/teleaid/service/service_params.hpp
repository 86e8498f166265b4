// [service]: how `teleaid run` behaves under systemd.
#pragma once

#include <string>

namespace teleaid {

struct ServiceParams {
    std::string log_level = "info";  // trace, debug, info, warn, error
    int status_interval_ms = 1000;   // how often STATUS= is refreshed
    int retry_initial_ms = 200;      // backoff for a camera or framebuffer missing at start
    int retry_max_ms = 5000;
};

}  // namespace teleaid
