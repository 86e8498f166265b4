#include <cstdlib>
#include <memory>

#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/sinks/systemd_sink.h>
#include <spdlog/spdlog.h>

#include "teleaid/service/logging.hpp"

namespace teleaid {

void setup_logging(const std::string& level) {
    std::shared_ptr<spdlog::logger> logger;
    if (std::getenv("JOURNAL_STREAM")) {
        // The journal keeps its own time and priority fields: no timestamp in the text.
        auto sink = std::make_shared<spdlog::sinks::systemd_sink_mt>("teleaid");
        sink->set_pattern("%v");
        logger = std::make_shared<spdlog::logger>("teleaid", sink);
    } else {
        auto sink = std::make_shared<spdlog::sinks::stderr_color_sink_mt>();
        sink->set_pattern("%H:%M:%S.%e %^%l%$ %v");
        logger = std::make_shared<spdlog::logger>("teleaid", sink);
    }
    logger->set_level(spdlog::level::from_str(level));
    spdlog::set_default_logger(logger);
}

}  // namespace teleaid
