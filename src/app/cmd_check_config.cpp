// teleaid check-config FILE: validates a config and the files it names, touching no device.
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "config_check.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/config/from_config.hpp"
#include "teleaid/devices/make_command_source.hpp"
#include "teleaid/goal/goal_store.hpp"
#include "teleaid/pipeline/state_file.hpp"
#include "teleaid/telemetry/udp_sender.hpp"

namespace teleaid::app {
namespace {

const char* kCheckHelp =
    "usage: teleaid check-config FILE\n"
    "Reads FILE as teleaid's config and checks it without opening any device: every key and value,\n"
    "the source (a recording's path and frame size), the framebuffer file, the button map, the\n"
    "goal file, goal directory and state file it names (parsed and matched against the config's\n"
    "camera and target), and that every [telemetry] destination resolves. `teleaid run` refuses a reload (SIGHUP) that "
    "this refuses. Prints\n"
    "'FILE: ok' and exits 0, or prints each problem (FILE:LINE: key ...) and exits 1.\n";

}  // namespace

int cmd_check_config(int argc, char** argv) {
    if (argc == 1 && (std::string(argv[0]) == "--help" || std::string(argv[0]) == "-h")) {
        std::fputs(kCheckHelp, stdout);
        return 0;
    }
    if (argc != 1) {
        std::fputs(kCheckHelp, stderr);
        return 2;
    }
    const std::string path = argv[0];
    auto config = load_config(path);
    if (!config) {
        std::fprintf(stderr, "%s\n", config.message().c_str());
        return 1;
    }
    int problems = 0;
    for (const std::string& w : config->warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    for (const std::string& p : check_startable(*config)) {
        std::fprintf(stderr, "%s: %s\n", path.c_str(), p.c_str());
        ++problems;
    }
    for (const std::string& p : check_scene_source(*config)) {
        std::fprintf(stderr, "%s: %s\n", path.c_str(), p.c_str());
        ++problems;
    }
    for (const std::string& p : check_named_files(*config)) {
        std::fprintf(stderr, "%s: %s\n", path.c_str(), p.c_str());
        ++problems;
    }
    if (config->telemetry.enabled) {
        if (auto resolved = telemetry::resolve_destinations(config->telemetry); !resolved.ok()) {
            std::fprintf(stderr, "%s\n", resolved.message().c_str());
            ++problems;
        }
    }
    if (problems) return 1;
    std::printf("%s: ok\n", path.c_str());
    return 0;
}

}  // namespace teleaid::app
