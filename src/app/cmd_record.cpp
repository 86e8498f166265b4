// teleaid record: the configured camera's raw frames into a Y4M file, the input `replay` and
// `calibrate` take. The source is the one the config names (V4L2 on the box), opened through
// the same factory as the service; frames are written as they come, luma only (what the
// vision system sees), at the camera's rate.
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <string>

#include "commands.hpp"
#include "config_option.hpp"
#include "options.hpp"
#include "teleaid/devices/make_source.hpp"
#include "teleaid/image/y4m.hpp"

namespace teleaid::app {
namespace {

const char* kRecordHelp =
    "usage: teleaid record [--config FILE] --out CAMERA.y4m (--frames N | --seconds S)\n"
    "Records the raw frames of the camera the config's [source] names as 8-bit mono Y4M at the\n"
    "camera's rate: the input of `teleaid replay` and `teleaid calibrate`. Without --config:\n"
    "/etc/teleaid/teleaid.toml where it exists, else the embedded default's synthetic camera.\n"
    "Stops after N frames or S seconds, or on SIGINT/SIGTERM (the file then holds every whole\n"
    "frame so far). A file source's end stops it too.\n";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

}  // namespace

int cmd_record(int argc, char** argv) {
    Options opt(argc, argv);
    if (opt.printed_help(kRecordHelp)) return 0;
    const std::string config_path = opt.value("--config"), out = opt.value("--out");
    const Result<double> frames = opt.number("--frames", 0), seconds = opt.number("--seconds", 0);
    if (out.empty() || !frames.ok() || !seconds.ok() || !opt.rest().empty() || (*frames > 0) == (*seconds > 0) ||
        *frames < 0 || *seconds < 0 || *frames != std::floor(*frames) || *frames > 1e9 || *seconds > 1e7) {
        std::fputs(kRecordHelp, stderr);
        return 2;
    }
    auto loaded = config_or_installed(config_path);
    if (!loaded.ok()) {
        std::fprintf(stderr, "teleaid record: %s\n", loaded.message().c_str());
        return 1;
    }
    Config config = std::move(loaded).value();
    config.source.live = true;  // a recording takes what the camera gives, at its rate
    auto made = make_source(config);
    if (!made.ok()) {
        std::fprintf(stderr, "teleaid record: %s\n", made.message().c_str());
        return 1;
    }
    Source& source = **made;
    if (Result<void> r = source.start(); !r.ok()) {
        std::fprintf(stderr, "teleaid record: %s\n", r.message().c_str());
        return 1;
    }
    std::fprintf(stderr, "teleaid record: from %s\n", source.describe().c_str());
    const int fps = config.source.fps > 0 ? config.source.fps : 30;
    auto writer = Y4mWriter::create(out, source.width(), source.height(), fps, 1);
    if (!writer.ok()) {
        source.stop();
        std::fprintf(stderr, "teleaid record: %s\n", writer.message().c_str());
        return 1;
    }
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(*seconds);
    const auto wanted = static_cast<long long>(*frames);
    long long written = 0, lost = 0;
    int status = 0;
    while (!g_stop && (wanted == 0 || written < wanted) &&
           (*seconds == 0 || std::chrono::steady_clock::now() < deadline)) {
        CapturedFrame frame;
        const Result<GrabStatus> got = source.grab(frame, 100);
        if (!got.ok()) {
            std::fprintf(stderr, "teleaid record: %s\n", got.message().c_str());
            status = 1;
            break;
        }
        if (*got == GrabStatus::kEnd) break;
        if (*got != GrabStatus::kFrame) continue;
        lost += frame.dropped_before;
        const Result<void> w = writer.value()->write_frame(frame.luma);
        source.release(frame);
        if (!w.ok()) {
            std::fprintf(stderr, "teleaid record: %s\n", w.message().c_str());
            status = 1;
            break;
        }
        ++written;
    }
    source.stop();
    if (Result<void> c = writer.value()->close(); !c.ok()) {
        std::fprintf(stderr, "teleaid record: %s\n", c.message().c_str());
        status = 1;
    }
    std::fprintf(stderr, "teleaid record: %lld frames of %dx%d to %s (%lld lost by the camera)\n", written,
                 source.width(), source.height(), out.c_str(), lost);
    return status;
}

}  // namespace teleaid::app
