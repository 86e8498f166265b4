// The directories systemd makes for the unit (teleaid.service: StateDirectory=teleaid,
// RuntimeDirectory=teleaid) and hands over as $STATE_DIRECTORY and $RUNTIME_DIRECTORY: where
// the files an admin fetches go by default, rather than the working directory or the unit's
// private /tmp.
#pragma once

#include <string>

#include "teleaid/service/service_params.hpp"

namespace teleaid {

// The first path of the colon-separated list in `variable` ("STATE_DIRECTORY",
// "RUNTIME_DIRECTORY"); "" outside such a unit.
std::string unit_directory(const char* variable);

// [service] snapshot_file, or by default snapshot.png in the state directory, else in the runtime
// directory, else /tmp/teleaid-snapshot.png.
std::string snapshot_file(const ServiceParams& params);

}  // namespace teleaid
