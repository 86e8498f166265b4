#include "sections.hpp"

namespace teleaid::config_detail {

namespace {

// A key whose value is one of `names`, kept as the name (a typo is refused at FILE:LINE).
void name_choice(Reader& r, const Section& s, std::string_view key, std::string& value,
                 std::initializer_list<std::string_view> names) {
    int index = -1, i = 0;
    for (const std::string_view n : names) {
        if (value == n) index = i;
        ++i;
    }
    r.choice(s, key, index, names);
    if (index >= 0) value = std::string(*(names.begin() + index));
}

// The keys [source] and [scene_source] share (the caller checks for unknown ones).
void read_source_keys(Reader& r, const Section& s, SourceParams& p) {
    int kind = static_cast<int>(p.kind);
    r.choice(s, "kind", kind, {"synthetic", "v4l2", "y4m", "pgm_dir"});
    p.kind = static_cast<SourceParams::Kind>(kind);
    r.string(s, "device", p.device);
    r.string(s, "path", p.path);
    r.integer(s, "fps", p.fps, 0, 1000);
    r.integer(s, "buffers", p.buffers, 2, 32);
    r.boolean(s, "paced", p.paced);

    // Names as in trajectory.hpp (kept here as a list so a typo is refused at FILE:LINE).
    name_choice(r, s, "trajectory", p.trajectory,
                {"approach", "sweep", "exit", "occluder", "tour", "still", "fast", "hard"});
    name_choice(r, s, "pixel_format", p.pixel_format, {"auto", "GREY", "YUYV", "NV12", "YU12"});
    name_choice(r, s, "libv4l2", p.libv4l2, {"auto", "yes", "no"});

    r.integer(s, "reopen_min_ms", p.reopen_min_ms, 1, 600000);
    r.integer(s, "reopen_max_ms", p.reopen_max_ms, 1, 600000);
    if (!r.failed() && p.reopen_max_ms < p.reopen_min_ms)
        r.fail_key(r.line_of(s, "reopen_max_ms"), s, "reopen_max_ms", "must be >= " + s.name + ".reopen_min_ms");
    r.integer(s, "stall_ms", p.stall_ms, 0, 600000);
    r.boolean(s, "live", p.live);
    r.integer(s, "frames", p.frames, 0, 100000000);
    r.integer(s, "prerender", p.prerender, 0, 1200);
    r.number(s, "exposure_ms", p.exposure_ms, Range{0.0, 1000.0});
    r.number(s, "gain", p.gain, Range{0.0, 1e6});
    r.number(s, "noise_sigma", p.noise_sigma, Range{0.0, 64.0});
    int seed = static_cast<int>(p.seed);
    r.integer(s, "seed", seed, 0, 2147483647);
    p.seed = static_cast<std::uint64_t>(seed);
}

}  // namespace

void read_source_section(Reader& r, const Section& s, Config& cfg) {
    r.only_keys(s, {"kind", "device", "path", "fps", "buffers", "paced", "trajectory", "pixel_format", "libv4l2",
                    "reopen_min_ms", "reopen_max_ms", "stall_ms", "live", "frames", "prerender", "exposure_ms", "gain",
                    "noise_sigma", "seed"});
    read_source_keys(r, s, cfg.source);
}

void read_scene_source_section(Reader& r, const Section& s, Config& cfg) {
    SceneSourceParams& p = cfg.scene_source;
    p.enabled = s.table != nullptr;
    r.only_keys(s, {"kind",       "device",       "path",        "fps",           "buffers",       "paced",
                    "trajectory", "pixel_format", "libv4l2",     "reopen_min_ms", "reopen_max_ms", "stall_ms",
                    "live",       "frames",       "exposure_ms", "gain",          "noise_sigma",   "seed",
                    "width",      "height",       "behind_mm",   "right_mm",      "above_mm",      "focal_px"});
    // The synthetic scene camera renders every frame (no prerender key), with no sensor noise by
    // default, and shows the tool on [source]'s trajectory unless told otherwise.
    p.source.noise_sigma = 0.0;
    p.source.trajectory = cfg.source.trajectory;
    read_source_keys(r, s, p.source);
    // The display thread holds one frame and the ring a few more: fewer than 3 would starve it.
    if (!r.failed() && p.source.buffers < 3)
        r.fail_key(r.line_of(s, "buffers"), s, "buffers",
                   "must be >= 3 for the scene camera (one shown, one arriving, one spare)");
    // A vanished camera is reopened only once every frame is back, and the display gives its
    // picture back when no new one has come for stall_ms: with 0 it would hold the last picture,
    // frozen and without the sign, for ever.
    if (!r.failed() && p.source.kind == SourceParams::Kind::v4l2 && p.source.stall_ms == 0)
        r.fail_key(
            r.line_of(s, "stall_ms"), s, "stall_ms",
            "must be > 0 for a V4L2 scene camera: a camera that vanishes is reopened only after the display has given "
            "its picture back, which it does after stall_ms without a new one");
    r.integer(s, "width", p.width, 16, 8192);
    r.integer(s, "height", p.height, 16, 8192);
    r.number(s, "behind_mm", p.behind_mm, kAny);
    r.number(s, "right_mm", p.right_mm, kAny);
    r.number(s, "above_mm", p.above_mm, kAny);
    r.number(s, "focal_px", p.focal_px, Range{1.0, 1e5});
}

}  // namespace teleaid::config_detail
