// The live pipeline assembled from a Config: source, vision stage, compositor on a framebuffer,
// and the optional log, recording and snapshots. `replay`, `demo`, `run` and `bench` all use it,
// so they run the same code as the service.
#pragma once

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "sinks.hpp"
#include "teleaid/capture/source.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/display/framebuffer.hpp"
#include "teleaid/pipeline/pipeline.hpp"
#include "teleaid/pipeline/vision_stage.hpp"

namespace teleaid::app {

struct LiveOptions {
    Pipeline::Mode mode = Pipeline::Mode::kLive;
    bool display = true;       // compose into the config's framebuffer
    std::string log_path;      // per-frame JSON Lines ("-" for stdout, "" for none)
    std::string record_y4m;    // the composed screen as 4:2:0 video ("" for none)
    std::string snapshot_dir;  // PNG of the screen every snapshot_every frames ("" for none)
    int snapshot_every = 0;
    std::string scene_y4m;  // replay --scene: the scene camera's recording, frame for frame (layout paper)
    std::vector<std::string> telemetry_destinations;  // --telemetry HOST:PORT, beside [telemetry]'s (and turning it on)
};

// [telemetry] with the command line's destinations added.
TelemetryParams telemetry_params(const Config& config, const std::vector<std::string>& cli_destinations);
// When on: every destination resolves and its socket opens (then closes again). The service
// checks this before it starts and before it accepts a reloaded config.
Result<void> check_telemetry(const TelemetryParams& params);

class LiveSession {
public:
    // Opens nothing but files; start() starts the source and the threads. A [scene_source] that
    // cannot be made is logged and left out: the scene camera never stops the wrist view.
    static Result<std::unique_ptr<LiveSession>> create(const Config& config, const LiveOptions& options);
    ~LiveSession();

    Result<void> start();
    void stop();
    void wait_finished() { pipeline_->wait_finished(); }

    Pipeline& pipeline() { return *pipeline_; }  // after start()
    VisionStage& vision() { return *vision_; }
    Source& source() { return *source_; }
    Framebuffer* framebuffer() { return framebuffer_.get(); }
    DisplaySink* display() { return display_sink_.get(); }
    TelemetrySink* telemetry() { return telemetry_sink_.get(); }  // null when telemetry is off
    SceneCapture* scene_camera() { return scene_camera_.get(); }  // null without [scene_source] (or layout not paper)
    const Config& config() const { return config_; }
    // Adds a sink before start() (borrowed; it must outlive the session).
    static void add_sink(LiveSession& s, FrameSink* sink) { s.extra_sinks_.push_back(sink); }

private:
    LiveSession() = default;
    Config config_;
    std::unique_ptr<Source> source_;
    std::unique_ptr<VisionStage> vision_;
    std::unique_ptr<Framebuffer> framebuffer_;
    std::unique_ptr<Compositor> compositor_;
    std::unique_ptr<DisplaySink> display_sink_;
    std::unique_ptr<SceneCapture> scene_camera_;
    std::unique_ptr<LogSink> log_sink_;
    std::unique_ptr<telemetry::UdpSender> telemetry_sender_;
    std::unique_ptr<TelemetrySink> telemetry_sink_;
    std::FILE* log_file_ = nullptr;
    std::vector<FrameSink*> sinks_;
    std::vector<FrameSink*> extra_sinks_;
    std::unique_ptr<Pipeline> pipeline_;
    Pipeline::Mode mode_ = Pipeline::Mode::kLive;
    bool started_ = false;
};

}  // namespace teleaid::app
