// [source]: where frames come from. Plain data, read by config and used by make_source() to
// pick a Source (firmware-config/teleaid.toml documents every key).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

namespace teleaid {

struct SourceParams {
    enum class Kind { synthetic, v4l2, y4m, pgm_dir };
    Kind kind = Kind::synthetic;
    std::string device = "/dev/video0";  // v4l2
    std::string path;                    // y4m file or PGM directory
    int fps = 60;                        // requested camera rate; pacing rate of file/synthetic sources
    int buffers = 4;                     // driver buffers (v4l2) or frames in the pool
    bool paced = true;                   // file/synthetic: hold each frame to its time, or run flat out
    std::string trajectory = "tour";     // synthetic: the scripted motion (trajectory.hpp)

    // v4l2: "auto" (GREY, else NV12, else YUYV natively, else YU12 through libv4l2's
    // conversion), or one of "GREY", "YUYV", "NV12" (native only) or "YU12" (converted by
    // libv4l2 from whatever the camera gives, e.g. MJPG).
    std::string pixel_format = "auto";
    // v4l2: "yes" captures through libv4l2 (its conversions); "no" calls the kernel directly
    // (native GREY, NV12, YUYV and YU12 only), which is what a CSI camera under libcamerify
    // needs: libcamera's V4L2 layer sees the program's own calls, not libv4l2's syscall(2)s.
    // "auto": "no" when LD_PRELOAD names v4l2-compat (libcamerify), else "yes".
    std::string libv4l2 = "auto";
    // The one backoff (capture/backoff.hpp): a vanished camera is reopened, and `teleaid run`
    // retries a camera or screen missing at start, after reopen_min_ms, doubling up to reopen_max_ms.
    int reopen_min_ms = 100;
    int reopen_max_ms = 5000;
    // v4l2: no frame for this long while streaming counts as a vanished camera (0: never).
    int stall_ms = 2000;

    // synthetic: a live camera (drops frames nobody takes in time) or a replay that waits for
    // the pipeline and so yields every frame.
    bool live = true;
    int frames = 0;     // synthetic: frames before kEnd (0: endless)
    int prerender = 0;  // synthetic: frames rendered before the clock starts, then looped (0: render per grab)
    // The exposure time, ms. synthetic: motion blur is the image motion during it; < 0: half the
    // frame interval (what a camera on auto exposure indoors runs at). v4l2: >= 0 sets the
    // camera to manual exposure of this time (V4L2_CID_EXPOSURE_ABSOLUTE) and tells the tracker;
    // < 0 leaves the camera's own (auto) exposure, which the tracker then estimates.
    double exposure_ms = -1.0;
    double gain = -1.0;        // v4l2: >= 0 sets V4L2_CID_GAIN (the driver's units); < 0: leave it
    double noise_sigma = 1.5;  // synthetic: sensor noise, grey levels
    std::uint64_t seed = 1;    // synthetic: noise seed
};

// [scene_source]: the paper's second camera (§6.2), a fixed colour camera looking at the task,
// shown full-screen in layout "paper". Its frames are never searched. Absent: no scene camera.
// The keys of [source] (each its own value, the same defaults), plus its own picture size (the
// scene camera has no [camera] section) and where the synthetic one stands.
struct SceneSourceParams {
    bool enabled = false;  // the section is present
    SourceParams source;
    int width = 640;
    int height = 480;
    // synthetic: the camera's place in the target's frame, mm (paper §6.2: about 1.2 m behind the
    // task and 1.1 m to its right), looking at the card's centre; and its focal length, px.
    double behind_mm = 1200.0;
    double right_mm = 1100.0;
    double above_mm = 250.0;
    double focal_px = 560.0;
};

// [source] libv4l2 resolved: "yes" true, "no" false; "auto" false exactly when `ld_preload`
// (the process's LD_PRELOAD, may be null) names libcamera's v4l2-compat layer (libcamerify).
inline bool resolve_libv4l2(const std::string& setting, const char* ld_preload) {
    if (setting == "yes") return true;
    if (setting == "no") return false;
    return !(ld_preload && std::string_view(ld_preload).find("v4l2-compat") != std::string_view::npos);
}

}  // namespace teleaid
