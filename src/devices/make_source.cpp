// make_source() (make_source.hpp). In the device library because it can make a V4L2 source;
// the other sources are in teleaid_core.
#include "teleaid/devices/make_source.hpp"

#include <cstdlib>

#include <spdlog/spdlog.h>

#include "teleaid/capture/pgm_directory_source.hpp"
#include "teleaid/capture/reopening_source.hpp"
#include "teleaid/capture/synthetic_scene_source.hpp"
#include "teleaid/capture/synthetic_source.hpp"
#include "teleaid/capture/v4l2_source.hpp"
#include "teleaid/capture/y4m_source.hpp"

namespace teleaid {

namespace {

// A live camera, reopened with the section's backoff when it vanishes or stalls.
std::unique_ptr<Source> make_v4l2_source(const SourceParams& p, int width, int height, bool prefer_colour) {
    V4l2SourceOptions o;
    o.device = p.device;
    o.width = width;
    o.height = height;
    o.fps = p.fps;
    o.buffers = p.buffers;
    o.pixel_format = p.pixel_format;
    o.prefer_colour = prefer_colour;
    o.exposure_ms = p.exposure_ms;
    o.gain = p.gain;
    o.use_libv4l2 = resolve_libv4l2(p.libv4l2, std::getenv("LD_PRELOAD"));
    if (!o.use_libv4l2 && p.libv4l2 == "auto")
        spdlog::info("camera {}: libcamera's V4L2 layer is preloaded (libcamerify): capturing without libv4l2",
                     p.device);
    ReopenOptions r;
    r.backoff_min_ms = p.reopen_min_ms;
    r.backoff_max_ms = p.reopen_max_ms;
    r.stall_ms = p.stall_ms;
    return std::make_unique<ReopeningSource>(std::make_unique<V4l2Source>(o), r);
}

// A recording: a file's error ends its stream, it is not reopened.
Result<std::unique_ptr<Source>> make_file_source(const SourceParams& p, const std::string& section, int width,
                                                 int height, double default_fps, bool colour) {
    const bool y4m = p.kind == SourceParams::Kind::y4m;
    if (p.path.empty())
        return make_error("[" + section + "] kind = \"" + (y4m ? "y4m" : "pgm_dir") + "\" needs " + section +
                          ".path (the " + (y4m ? "file" : "directory") + ")");
    FileSourceOptions o;
    o.path = p.path;
    o.buffers = p.buffers;
    // A Y4M file paces at its own rate, fps only when it has none.
    o.paced = p.paced && (y4m || p.fps > 0);
    o.fps = p.fps > 0 ? p.fps : default_fps;
    o.expected_width = width;
    o.expected_height = height;
    o.colour = colour;
    if (y4m) return std::unique_ptr<Source>(std::make_unique<Y4mSource>(o));
    return std::unique_ptr<Source>(std::make_unique<PgmDirectorySource>(o));
}

}  // namespace

Result<std::unique_ptr<Source>> make_source(const Config& config) {
    const SourceParams& p = config.source;
    switch (p.kind) {
        case SourceParams::Kind::synthetic: {
            const auto kind = trajectory_from_name(p.trajectory);
            if (!kind) return make_error("[source] trajectory: unknown trajectory \"" + p.trajectory + "\"");
            SyntheticSourceOptions o;
            o.trajectory = *kind;
            o.scene.exposure_ms = p.exposure_ms;
            o.scene.noise_sigma = p.noise_sigma;
            o.scene.seed = p.seed;
            o.fps = p.fps > 0 ? p.fps : 60.0;
            o.buffers = p.buffers;
            o.paced = p.paced && p.fps > 0;
            o.live = p.live;
            o.frames = p.frames;
            auto source = std::make_unique<SyntheticSource>(config.camera, config.target, o);
            if (p.prerender > 0) {
                Result<void> r = source->prerender(p.prerender);
                if (!r) return r.error();
            }
            return std::unique_ptr<Source>(std::move(source));
        }
        case SourceParams::Kind::v4l2:
            return make_v4l2_source(p, config.camera.width, config.camera.height, /*prefer_colour=*/false);
        case SourceParams::Kind::y4m:
        case SourceParams::Kind::pgm_dir:
            return make_file_source(p, "source", config.camera.width, config.camera.height, 60.0, /*colour=*/false);
    }
    return make_error("[source] kind: unknown");
}

Result<std::unique_ptr<Source>> make_scene_source(const Config& config) {
    const SceneSourceParams& scene = config.scene_source;
    const SourceParams& p = scene.source;
    if (!scene.enabled) return make_error("[scene_source]: not configured");
    switch (p.kind) {
        case SourceParams::Kind::synthetic: {
            const auto kind = trajectory_from_name(p.trajectory);
            if (!kind) return make_error("[scene_source] trajectory: unknown trajectory \"" + p.trajectory + "\"");
            SyntheticSceneSourceOptions o;
            o.view.width = scene.width;
            o.view.height = scene.height;
            o.view.focal_px = scene.focal_px;
            o.view.behind_mm = scene.behind_mm;
            o.view.right_mm = scene.right_mm;
            o.view.above_mm = scene.above_mm;
            o.trajectory = *kind;
            o.fps = p.fps > 0 ? p.fps : 30.0;
            o.trajectory_fps = config.source.fps > 0 ? config.source.fps : 60.0;
            o.buffers = p.buffers;
            o.paced = p.paced && p.fps > 0;
            o.frames = p.frames;
            return std::unique_ptr<Source>(std::make_unique<SyntheticSceneSource>(config.camera, config.target, o));
        }
        case SourceParams::Kind::v4l2: return make_v4l2_source(p, scene.width, scene.height, /*prefer_colour=*/true);
        case SourceParams::Kind::y4m:
        case SourceParams::Kind::pgm_dir:
            return make_file_source(p, "scene_source", scene.width, scene.height, 30.0, /*colour=*/true);
    }
    return make_error("[scene_source] kind: unknown");
}

}  // namespace teleaid
