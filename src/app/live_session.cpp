#include "live_session.hpp"

#include <cerrno>
#include <cstring>
#include <filesystem>

#include <spdlog/spdlog.h>

#include "teleaid/config/from_config.hpp"
#include "teleaid/devices/make_framebuffer.hpp"
#include "teleaid/devices/make_source.hpp"

namespace teleaid::app {

TelemetryParams telemetry_params(const Config& config, const std::vector<std::string>& cli_destinations) {
    TelemetryParams p = config.telemetry;
    for (const std::string& d : cli_destinations) {
        p.destinations.push_back({d, "--telemetry"});
        p.enabled = true;
    }
    return p;
}

Result<void> check_telemetry(const TelemetryParams& params) {
    if (!params.enabled) return {};
    auto sender = telemetry::UdpSender::open(params);
    if (!sender.ok()) return sender.error();
    return {};
}

Result<std::unique_ptr<LiveSession>> LiveSession::create(const Config& config, const LiveOptions& options) {
    std::unique_ptr<LiveSession> s(new LiveSession());
    s->config_ = config;
    auto source = make_source(config);
    if (!source.ok()) return source.error();
    s->source_ = std::move(source).value();
    s->vision_ = std::make_unique<VisionStage>(vision_stage_params(config));
    s->mode_ = options.mode;

    if (options.display || !options.record_y4m.empty() || !options.snapshot_dir.empty()) {
        if (config.display.kind == DisplayParams::Kind::file) {
            std::error_code ec;
            const auto parent = std::filesystem::path(config.display.file).parent_path();
            if (!parent.empty()) std::filesystem::create_directories(parent, ec);
        }
        auto fb = make_framebuffer(config.display);
        if (!fb.ok()) return fb.error();
        s->framebuffer_ = std::move(fb).value();
        DisplayParams display = config.display;
        if (!options.scene_y4m.empty()) display.layout = DisplayParams::Layout::paper;
        s->compositor_ = std::make_unique<Compositor>(display, config.camera, config.target);
        s->display_sink_ = std::make_unique<DisplaySink>(*s->compositor_, *s->framebuffer_);
        if (!options.scene_y4m.empty()) {
            auto scene = SceneFile::open(options.scene_y4m);
            if (!scene) return scene.error();
            s->display_sink_->scene_from(std::move(scene).value());
        }
        if (options.scene_y4m.empty() && config.scene_source.enabled &&
            display.layout == DisplayParams::Layout::paper) {
            if (auto scene = make_scene_source(config); scene.ok()) {
                const SourceParams& sp = config.scene_source.source;
                SceneCaptureOptions so;
                so.stall_ms = sp.stall_ms;
                so.backoff_min_ms = sp.reopen_min_ms;
                so.backoff_max_ms = sp.reopen_max_ms;
                s->scene_camera_ = std::make_unique<SceneCapture>(std::move(scene).value(), so);
                s->display_sink_->scene_camera(s->scene_camera_.get());
            } else {
                spdlog::warn("scene camera: {} (the scene area says so; the wrist view and the aid go on)",
                             scene.message());
            }
        }
        if (!options.record_y4m.empty()) {
            const PixelView screen = s->framebuffer_->back_buffer();
            const int fps = config.source.fps > 0 ? config.source.fps : 30;
            auto rec = ScreenRecorder::create_y4m(options.record_y4m, screen.width, screen.height, fps, 1);
            if (!rec.ok()) return rec.error();
            s->display_sink_->record_to(std::move(rec).value());
        }
        if (!options.snapshot_dir.empty()) {
            std::error_code ec;
            std::filesystem::create_directories(options.snapshot_dir, ec);
            if (ec) return make_error(options.snapshot_dir + ": cannot create: " + ec.message());
            s->display_sink_->snapshots(options.snapshot_dir, std::max(1, options.snapshot_every));
        }
        s->sinks_.push_back(s->display_sink_.get());
    }
    if (!options.log_path.empty()) {
        if (options.log_path == "-") {
            s->log_file_ = stdout;
        } else {
            s->log_file_ = std::fopen(options.log_path.c_str(), "w");
            if (!s->log_file_) return make_error(options.log_path + ": cannot write: " + std::strerror(errno));
        }
        s->log_sink_ = std::make_unique<LogSink>(s->log_file_, *s->source_);
        s->sinks_.push_back(s->log_sink_.get());
    }
    if (const TelemetryParams tp = telemetry_params(config, options.telemetry_destinations); tp.enabled) {
        auto sender = telemetry::UdpSender::open(tp);
        if (!sender.ok()) return sender.error();
        s->telemetry_sender_ = std::move(sender).value();
        s->telemetry_sink_ = std::make_unique<TelemetrySink>(*s->telemetry_sender_);
        // Not a display sink: the pipeline tells it of each frame on the vision thread.
    }
    return s;
}

LiveSession::~LiveSession() {
    stop();
    if (log_file_ && log_file_ != stdout) std::fclose(log_file_);
}

Result<void> LiveSession::start() {
    for (FrameSink* extra : extra_sinks_) sinks_.push_back(extra);
    extra_sinks_.clear();
    if (!pipeline_)
        pipeline_ =
            std::make_unique<Pipeline>(*source_, *vision_, sinks_, config_.pipeline, mode_, telemetry_sink_.get());
    if (Result<void> r = source_->start(); !r.ok()) return r;
    if (scene_camera_) scene_camera_->start();
    if (Result<void> r = pipeline_->start(); !r.ok()) {
        if (scene_camera_) scene_camera_->stop();
        source_->stop();
        return r;
    }
    started_ = true;
    return {};
}

void LiveSession::stop() {
    if (!started_) return;
    pipeline_->stop();
    // The display thread is done: its scene picture is let go before the scene camera stops.
    if (display_sink_) display_sink_->detach_scene();
    if (scene_camera_) scene_camera_->stop();
    source_->stop();
    if (display_sink_) (void)display_sink_->finish();
    if (log_file_) std::fflush(log_file_);
    started_ = false;
}

}  // namespace teleaid::app
