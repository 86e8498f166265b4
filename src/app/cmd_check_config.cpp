// teleaid check-config FILE: validates a config and the files it names, touching no device.
#include <sys/stat.h>

#include <cstdio>
#include <string>

#include "commands.hpp"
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
    "the button map, the goal file and the state file it names (parsed and matched against the\n"
    "config's camera and target), and that every [telemetry] destination resolves. Prints 'FILE: ok' and exits 0, or prints each problem\n"
    "(FILE:LINE: key ...) and exits 1.\n";

bool exists(const std::string& path) {
    struct stat st {};
    return stat(path.c_str(), &st) == 0;
}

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
    const Config& c = *config;
    for (const std::string& w : c.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());
    if (c.input.kind == InputParams::Kind::script && !c.input.script.empty()) {
        // A script is parsed by the source itself; making it reads the file, opens no device.
        if (auto s = make_command_source(c.input); !s.ok()) {
            std::fprintf(stderr, "%s: [buttons]: %s\n", path.c_str(), s.message().c_str());
            ++problems;
        }
    }
    const GoalStore store(c.goal, c.camera, c.target);
    if (!c.goal.file.empty() && exists(c.goal.file)) {
        if (auto g = store.load_goal(); !g.ok()) {
            std::fprintf(stderr, "%s\n", g.message().c_str());
            ++problems;
        }
    }
    if (!c.goal.state_file.empty() && exists(c.goal.state_file)) {
        OperatorState st = initial_operator_state(c);
        if (Result<void> r = load_state_file(c.goal.state_file, st); !r.ok()) {
            std::fprintf(stderr, "%s\n", r.message().c_str());
            ++problems;
        }
    }
    if (c.telemetry.enabled) {
        if (auto resolved = telemetry::resolve_destinations(c.telemetry); !resolved.ok()) {
            std::fprintf(stderr, "%s\n", resolved.message().c_str());
            ++problems;
        }
    }
    if (problems) return 1;
    std::printf("%s: ok\n", path.c_str());
    return 0;
}

}  // namespace teleaid::app
