// --config FILE of the subcommands that can run without one: the file, or the embedded default
// (firmware-config/teleaid.toml, compiled in) when no file is given.
#pragma once

#include <string>

#include "teleaid/config/config.hpp"
#include "teleaid/result.hpp"

namespace teleaid::app {

inline Result<Config> config_or_default(const std::string& path) {
    if (path.empty()) return default_config();
    return load_config(path);
}

}  // namespace teleaid::app
