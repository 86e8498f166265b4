// make_source() (make_source.hpp). In the device library because it can make a V4L2 source;
// the other sources are in teleaid_core.
#include "teleaid/devices/make_source.hpp"

#include "teleaid/capture/pgm_directory_source.hpp"
#include "teleaid/capture/reopening_source.hpp"
#include "teleaid/capture/synthetic_scene_source.hpp"
#include "teleaid/capture/synthetic_source.hpp"
#include "teleaid/capture/v4l2_source.hpp"
#include "teleaid/capture/y4m_source.hpp"

namespace teleaid {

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
        case SourceParams::Kind::v4l2: {
            V4l2SourceOptions o;
            o.device = p.device;
            o.width = config.camera.width;
            o.height = config.camera.height;
            o.fps = p.fps;
            o.buffers = p.buffers;
            o.pixel_format = p.pixel_format;
            o.exposure_ms = p.exposure_ms;
            o.gain = p.gain;
            ReopenOptions r;
            r.backoff_min_ms = p.reopen_min_ms;
            r.backoff_max_ms = p.reopen_max_ms;
            r.stall_ms = p.stall_ms;
            return std::unique_ptr<Source>(std::make_unique<ReopeningSource>(std::make_unique<V4l2Source>(o), r));
        }
        case SourceParams::Kind::y4m:
        case SourceParams::Kind::pgm_dir: {
            const bool y4m = p.kind == SourceParams::Kind::y4m;
            if (p.path.empty())
                return make_error(std::string("[source] kind = \"") + (y4m ? "y4m" : "pgm_dir") +
                                  "\" needs source.path (the " + (y4m ? "file" : "directory") + ")");
            FileSourceOptions o;
            o.path = p.path;
            o.buffers = p.buffers;
            // A Y4M file paces at its own rate, fps only when it has none.
            o.paced = p.paced && (y4m || p.fps > 0);
            o.fps = p.fps > 0 ? p.fps : 60.0;
            o.expected_width = config.camera.width;
            o.expected_height = config.camera.height;
            if (y4m) return std::unique_ptr<Source>(std::make_unique<Y4mSource>(o));
            return std::unique_ptr<Source>(std::make_unique<PgmDirectorySource>(o));
        }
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
        case SourceParams::Kind::v4l2: {
            V4l2SourceOptions o;
            o.device = p.device;
            o.width = scene.width;
            o.height = scene.height;
            o.fps = p.fps;
            o.buffers = p.buffers;
            o.pixel_format = p.pixel_format;
            o.prefer_colour = true;
            o.exposure_ms = p.exposure_ms;
            o.gain = p.gain;
            ReopenOptions r;
            r.backoff_min_ms = p.reopen_min_ms;
            r.backoff_max_ms = p.reopen_max_ms;
            r.stall_ms = p.stall_ms;
            return std::unique_ptr<Source>(std::make_unique<ReopeningSource>(std::make_unique<V4l2Source>(o), r));
        }
        case SourceParams::Kind::y4m:
        case SourceParams::Kind::pgm_dir: {
            const bool y4m = p.kind == SourceParams::Kind::y4m;
            if (p.path.empty())
                return make_error(std::string("[scene_source] kind = \"") + (y4m ? "y4m" : "pgm_dir") +
                                  "\" needs scene_source.path (the " + (y4m ? "file" : "directory") + ")");
            FileSourceOptions o;
            o.path = p.path;
            o.buffers = p.buffers;
            o.paced = p.paced && (y4m || p.fps > 0);
            o.fps = p.fps > 0 ? p.fps : 30.0;
            o.expected_width = scene.width;
            o.expected_height = scene.height;
            o.colour = true;
            if (y4m) return std::unique_ptr<Source>(std::make_unique<Y4mSource>(o));
            return std::unique_ptr<Source>(std::make_unique<PgmDirectorySource>(o));
        }
    }
    return make_error("[scene_source] kind: unknown");
}

}  // namespace teleaid
