// --config FILE of the subcommands that can run without one: the file, or the embedded default
// (firmware-config/teleaid.toml, compiled in) when no file is given.
#pragma once

#include <filesystem>
#include <string>

#include <spdlog/spdlog.h>

#include "teleaid/config/config.hpp"
#include "teleaid/result.hpp"

namespace teleaid::app {

inline Result<Config> config_or_default(const std::string& path) {
    if (path.empty()) return default_config();
    return load_config(path);
}

// The box's installed config (the package's conffile).
inline constexpr const char* kInstalledConfig = "/etc/teleaid/teleaid.toml";

// --config FILE of the commands that use the box's devices (run, record): the file; without
// one, the installed config where it exists, else the embedded default. The log says which.
inline Result<Config> config_or_installed(const std::string& path) {
    if (!path.empty()) return load_config(path);
    std::error_code ec;
    if (std::filesystem::is_regular_file(kInstalledConfig, ec)) {
        spdlog::info("config: {} (no --config given)", kInstalledConfig);
        return load_config(kInstalledConfig);
    }
    spdlog::info("config: the embedded default (no --config given, no {})", kInstalledConfig);
    return default_config();
}

// --config FILE of `run`: the file; without one the installed config, which must exist (the
// service does not start the embedded default's synthetic camera by accident). The log says which.
inline Result<std::string> config_path_or_installed(const std::string& path) {
    if (!path.empty()) return path;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(kInstalledConfig, ec))
        return make_error(std::string("no --config given and no ") + kInstalledConfig +
                          " installed: give the config with --config FILE (teleaid check-config FILE checks it)");
    spdlog::info("config: {} (no --config given)", kInstalledConfig);
    return std::string(kInstalledConfig);
}

}  // namespace teleaid::app
