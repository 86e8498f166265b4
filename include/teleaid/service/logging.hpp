// Logging for the CLI and the service: to the journal (with levels) when stderr is connected to
// it ($JOURNAL_STREAM), to the terminal otherwise. Nothing is logged per frame at "info".
#pragma once

#include <string>

namespace teleaid {

// `level`: trace, debug, info, warn, error.
void setup_logging(const std::string& level);

}  // namespace teleaid
