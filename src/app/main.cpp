// teleaid: the command line. The only place that picks concrete sources and outputs.
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>
#include <vector>

#include "commands.hpp"
#include "teleaid/service/logging.hpp"

namespace {

void usage(std::FILE* out) {
    std::fputs(
        "usage: teleaid COMMAND [options]\n"
        "\n"
        "commands:\n"
        "  detect    --config FILE [--repeat N] IMAGE.pgm...   detect the target, one JSON line per image\n"
        "  render    --config FILE --pose x,y,z,pitch,yaw,roll --out F.pgm [scene options]\n"
        "                                                       render a synthetic frame and its truth\n"
        "  evaluate  --config FILE [--count N] [--seed S]     accuracy on random synthetic scenes\n"
        "  demo      [--config FILE] [--out-dir DIR]          the pipeline on the synthetic camera: PNG screens\n"
        "  replay    --config FILE --log OUT.jsonl SOURCE     the live pipeline on a recording, a log line per frame\n"
        "  run       --config FILE                            the service: camera, tracker, display, buttons\n"
        "  bench     --config FILE [--source S] [--fps N]     latency of the threaded pipeline, JSON summary\n"
        "  calibrate --target T.toml --out camera.toml IMAGES  camera calibration from views of a circle grid\n"
        "  screenshots --out-dir DIR                          PNGs of each aid element and the zero-error view\n"
        "  check-config FILE                                  validate a config and the goal file it names\n"
        "  record    [--config FILE] --out CAMERA.y4m --frames N  the camera's raw frames, for replay and calibrate\n"
        "  trials    schedule --subjects N | report --in T.csv --out-dir DIR\n"
        "                                                       the paper's trial protocol and statistics (§6)\n"
        "\n"
        "`teleaid COMMAND --help` describes each command's options; `teleaid --version` the version.\n",
        out);
}

// "--name=value" (as GNU tools take it) becomes "--name" "value", for every subcommand.
std::vector<std::string> split_equals(int argc, char** argv) {
    std::vector<std::string> out;
    for (int i = 0; i < argc; ++i) {
        const std::string a = argv[i];
        const std::size_t eq = a.find('=');
        if (a.size() > 2 && a.compare(0, 2, "--") == 0 && eq != std::string::npos && eq > 2) {
            out.push_back(a.substr(0, eq));
            out.push_back(a.substr(eq + 1));
        } else {
            out.push_back(a);
        }
    }
    return out;
}

}  // namespace

int main(int argc, char** argv_in) {
    std::vector<std::string> args = split_equals(argc, argv_in);
    std::vector<char*> arg_pointers;
    for (std::string& a : args) arg_pointers.push_back(a.data());
    arg_pointers.push_back(nullptr);
    argc = static_cast<int>(args.size());
    char** argv = arg_pointers.data();
    if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
        usage(argc < 2 ? stderr : stdout);
        return argc < 2 ? 2 : 0;
    }
    if (!std::strcmp(argv[1], "--version") || !std::strcmp(argv[1], "-V")) {
        std::printf("teleaid %s\n", TELEAID_VERSION);
        return 0;
    }
    // Logs and warnings go to stderr (or the journal) in every command: stdout carries only data
    // (the JSON of detect, replay --log -, bench …). `run` sets its configured level later.
    teleaid::setup_logging("info");
    const std::string command = argv[1];
    try {
        if (command == "detect") return teleaid::app::cmd_detect(argc - 2, argv + 2);
        if (command == "render") return teleaid::app::cmd_render(argc - 2, argv + 2);
        if (command == "evaluate") return teleaid::app::cmd_evaluate(argc - 2, argv + 2);
        if (command == "demo") return teleaid::app::cmd_demo(argc - 2, argv + 2);
        if (command == "replay") return teleaid::app::cmd_replay(argc - 2, argv + 2);
        if (command == "run") return teleaid::app::cmd_run(argc - 2, argv + 2);
        if (command == "bench") return teleaid::app::cmd_bench(argc - 2, argv + 2);
        if (command == "calibrate") return teleaid::app::cmd_calibrate(argc - 2, argv + 2);
        if (command == "screenshots") return teleaid::app::cmd_screenshots(argc - 2, argv + 2);
        if (command == "check-config") return teleaid::app::cmd_check_config(argc - 2, argv + 2);
        if (command == "trials") return teleaid::app::cmd_trials(argc - 2, argv + 2);
        if (command == "record") return teleaid::app::cmd_record(argc - 2, argv + 2);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "teleaid %s: %s\n", command.c_str(), e.what());
        return 1;
    }
    std::fprintf(stderr, "teleaid: unknown command '%s'\n\n", command.c_str());
    usage(stderr);
    return 2;
}
