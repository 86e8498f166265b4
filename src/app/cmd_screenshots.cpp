// teleaid screenshots: the operator display (paper §3.2) on a synthetic frame, one PNG per aid
// element, all of them together, the zero-error view (Figure 3.2-2) and a lost target. The
// target is rendered by the synthetic camera and found by the real detector; the goal is a
// nearby pose, so every number on the screen comes from the same code the service runs.
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <numbers>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <sys/stat.h>

#include "commands.hpp"
#include "config_option.hpp"
#include "options.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/display/screen_recorder.hpp"
#include "teleaid/image/frame.hpp"
#include "teleaid/image/yuv.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/sim/scene_view.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid::app {

namespace {

const char* kScreenshotsHelp =
    "usage: teleaid screenshots --out-dir DIR [--config FILE] [--width W --height H] [--scale S] [--format F]\n"
    "Writes PNGs of the operator display on a synthetic frame: each aid element alone (01..06),\n"
    "all together (07), the zero-error view of the paper's Figure 3.2-2 (08), the goal behind the\n"
    "camera (09), a lost target (10); then the full-screen wrist layout ([display] layout = \"wrist\")\n"
    "with every element (11) and a trial without the aid there, the video only (12); the paper's\n"
    "layout (13: the synthetic colour scene camera full-screen, the wrist view 1:1 upper right). The screen is\n"
    "[display] file_width x file_height at video_scale unless given; F is rgb565, rgb888, bgr888,\n"
    "xrgb8888 or xbgr8888.\n";

constexpr double kDeg = std::numbers::pi / 180.0;

Transform pose(double x, double y, double z, double pitch_deg, double yaw_deg, double roll_deg) {
    return make_transform(rotation_from_pitch_yaw_roll({pitch_deg * kDeg, yaw_deg * kDeg, roll_deg * kDeg}),
                          Eigen::Vector3d(x, y, z));
}

TrackResult track_from(const Detection& d, TrackerState state) {
    TrackResult t;
    t.state = state;
    t.found = d.found;
    t.reason = d.reason;
    if (!d.found) return t;
    t.points_valid = 0x1F;
    t.points_px = d.points_px;
    for (int i = 0; i < kTargetPoints; ++i) t.ring_radius_px[i] = ring_radius_px(d.cccs[i]);
    t.T_camera_target = d.pose.T_camera_target;
    t.reprojection_rms_px = d.pose.rms_px;
    t.ambiguity_ratio = d.pose.ambiguity_ratio();
    t.times = d.times;
    return t;
}

struct Shot {
    const char* file;
    const char* what;
};

// What the shots are drawn from: the config, and the screen ([display] with the command line's
// size and scale) in its pixel format, written into out_dir.
struct ScreenshotSetup {
    std::string out_dir;
    Config config;
    DisplayParams display;
    PixelFormat format;
};

// Reads the command line and the config into `setup`; an exit status when the command ends
// here (its help, or a bad option, said on stderr).
std::optional<int> read_setup(int argc, char** argv, ScreenshotSetup& setup) {
    Options opt(argc, argv);
    if (opt.printed_help(kScreenshotsHelp)) return 0;
    setup.out_dir = opt.out_dir("screenshots");
    const std::string config_path = opt.value("--config");
    auto width = opt.number("--width", 0), height = opt.number("--height", 0), scale = opt.number("--scale", 0);
    const std::string format_name = opt.value("--format", "xrgb8888");
    for (const auto* r : {&width, &height, &scale})
        if (!*r) {
            std::fprintf(stderr, "teleaid screenshots: %s\n", r->message().c_str());
            return 2;
        }
    if (const auto rest = opt.rest(); !rest.empty()) {
        std::fprintf(stderr, "teleaid screenshots: unexpected argument '%s'\n%s", rest[0].c_str(), kScreenshotsHelp);
        return 2;
    }
    if (setup.out_dir.empty()) {
        std::fputs(kScreenshotsHelp, stderr);
        return 2;
    }
    auto loaded = config_or_default(config_path);
    if (!loaded) {
        std::fprintf(stderr, "teleaid screenshots: %s\n", loaded.message().c_str());
        return 1;
    }
    setup.config = std::move(loaded).value();
    auto format = parse_pixel_format(format_name);
    if (!format) {
        std::fprintf(stderr, "teleaid screenshots: --format: %s\n", format.message().c_str());
        return 2;
    }
    setup.format = *format;
    DisplayParams& display = setup.display;
    display = setup.config.display;
    if (*width > 0) display.file_width = static_cast<int>(*width);
    if (*height > 0) display.file_height = static_cast<int>(*height);
    if (*scale > 0) display.video_scale = static_cast<int>(*scale);
    if (display.file_width < 64 || display.file_height < 64 || display.file_width > 8192 ||
        display.file_height > 8192 || display.video_scale < 1 || display.video_scale > 8) {
        std::fputs("teleaid screenshots: screen 64..8192 px a side, scale 1..8\n", stderr);
        return 2;
    }
    return std::nullopt;
}

// Like mkdir -p: every missing folder on the way; false (said on stderr) when `dir` cannot be made.
bool make_directories(const std::string& dir) {
    for (std::size_t slash = dir.find('/', 1); slash != std::string::npos; slash = dir.find('/', slash + 1))
        ::mkdir(dir.substr(0, slash).c_str(), 0755);
    if (::mkdir(dir.c_str(), 0755) != 0 && errno != EEXIST) {
        std::fprintf(stderr, "teleaid screenshots: %s: cannot create: %s\n", dir.c_str(), std::strerror(errno));
        return false;
    }
    return true;
}

// The aid over a frame in which `track` was measured, against the goal `goal`.
AidFrame aid_for(const Config& config, const TrackResult& track, const Transform& goal, std::int64_t now_ns) {
    AidFrame aid;
    aid.track = track;
    aid.now_ns = now_ns;
    aid.has_goal = true;
    std::snprintf(aid.goal_name.data(), aid.goal_name.size(), "%s", "truss connector");
    aid.T_camera_target_goal = goal;
    aid.has_error = track.found;
    if (track.found) {
        aid.error = compute_pose_error(track.T_camera_target, goal, config.T_tool_camera, config.pose_error_mode);
        aid.within_tolerance = is_within_tolerance(aid.error, config.aid);
    }
    aid.aid = config.aid;
    aid.fps = 30.0;
    aid.latency_ms = 14.2;
    return aid;
}

// The aid's elements with only `keep` on (none with a null `keep`).
AidParams only(AidParams p, bool AidParams::*keep) {
    p.crosshairs = p.wireframe = p.orientation_reticle = p.orientation_text = p.translation_reticle =
        p.translation_text = false;
    if (keep) p.*keep = true;
    return p;
}

// The goal where the motion E (in the tool frame) would take the tool. Exact mode:
// E = A · now · goal⁻¹ · A⁻¹, so goal = A⁻¹ · E⁻¹ · A · now.
Transform goal_after(const Config& config, const Transform& E, const Transform& T_camera_target_now) {
    const Transform& A = config.T_tool_camera;
    return A.inverse() * E.inverse() * A * T_camera_target_now;
}

// The screen's pixels and the shots written from them; counts the shots that failed.
class Screen {
public:
    Screen(const DisplayParams& display, const PixelFormat& format, std::string out_dir)
        : pixels_(static_cast<std::size_t>(display.file_width) * display.file_height * format.bytes_per_pixel),
          view_{pixels_.data(), display.file_width, display.file_height, display.file_width * format.bytes_per_pixel,
                format},
          out_dir_(std::move(out_dir)) {}
    const PixelView& view() const { return view_; }
    int failures() const { return failures_; }

    // One screenshot: the whole screen drawn afresh by `layout`, written as shot.file.
    void shoot(Compositor& layout, const Shot& shot, ImageView video, const AidFrame& aid) {
        layout.invalidate();
        (void)layout.draw(video, aid, view_);
        save(shot);
    }
    // The screen as it is, written as shot.file.
    void save(const Shot& shot) {
        const std::string path = out_dir_ + "/" + shot.file;
        if (auto w = write_screen_png(path, view_); !w) {
            std::fprintf(stderr, "teleaid screenshots: %s\n", w.message().c_str());
            ++failures_;
            return;
        }
        std::printf("%s  %s\n", path.c_str(), shot.what);
    }

private:
    std::vector<std::uint8_t> pixels_;
    PixelView view_;
    std::string out_dir_;
    int failures_ = 0;
};

// 01..07: each aid element alone, then all of them.
void shoot_aid_elements(Screen& screen, Compositor& compositor, ImageView video, AidFrame aid) {
    const AidParams all = aid.aid;
    const std::pair<Shot, bool AidParams::*> singles[] = {
        {{"01-crosshairs.png", "crosshairs on the five CCC centres"}, &AidParams::crosshairs},
        {{"02-wireframe.png", "target wireframe (cyan) and the goal outline (orange, dashed)"}, &AidParams::wireframe},
        {{"03-orientation-reticle.png", "orientation reticle: moving T against the hollow reference"},
         &AidParams::orientation_reticle},
        {{"04-orientation-text.png", "orientation text: pitch, yaw, roll"}, &AidParams::orientation_text},
        {{"05-translation-reticle.png", "translation reticle: X and Y bars, depth colour on the crosshair"},
         &AidParams::translation_reticle},
        {{"06-translation-text.png", "translation text: X, Y, Z in cm"}, &AidParams::translation_text},
    };
    for (const auto& [shot, keep] : singles) {
        aid.aid = only(all, keep);
        screen.shoot(compositor, shot, video, aid);
    }
    aid.aid = all;
    screen.shoot(compositor, {"07-all.png", "every aid element"}, video, aid);
}

// 11, 12: the wrist view full-screen (the largest integer scale, the aid at screen resolution),
// with every element and in a trial without the aid.
void shoot_wrist_layout(Screen& screen, const ScreenshotSetup& setup, ImageView video, const AidFrame& aid) {
    DisplayParams wrist_display = setup.display;
    wrist_display.layout = DisplayParams::Layout::wrist;
    Compositor wrist(wrist_display, setup.config.camera, setup.config.target);
    screen.shoot(wrist,
                 {"11-wrist.png", "layout \"wrist\": the camera view at the largest integer scale, every element"},
                 video, aid);
    AidFrame hidden = aid;
    hidden.video_only = true;
    screen.shoot(wrist, {"12-trial-without-aid.png", "a trial without the aid (paper §6.3): the video only"}, video,
                 hidden);
}

// 13, Figure 6.2-2: the synthetic scene camera ([scene_source] kind "synthetic": about 1.2 m
// behind and 1.1 m to the right of the task) seeing the card and the tool where the wrist camera
// is; the wrist view 1:1 upper right with the aid.
void shoot_paper_layout(Screen& screen, const ScreenshotSetup& setup, const Transform& T_camera_target, ImageView video,
                        const AidFrame& aid) {
    const Config& config = setup.config;
    SceneViewOptions scene_view;
    scene_view.width = config.scene_source.width;
    scene_view.height = config.scene_source.height;
    scene_view.focal_px = config.scene_source.focal_px;
    scene_view.behind_mm = config.scene_source.behind_mm;
    scene_view.right_mm = config.scene_source.right_mm;
    scene_view.above_mm = config.scene_source.above_mm;
    SceneViewRenderer scene_camera(config.target, scene_view, Trajectory::home_pose());
    Yuv420Image colour(scene_view.width, scene_view.height);
    std::uint8_t* cb = colour.chroma();
    scene_camera.render(T_camera_target, colour.luma().data, cb,
                        cb + Yuv420Image::chroma_size(colour.width(), colour.height()));
    DisplayParams paper_display = setup.display;
    paper_display.layout = DisplayParams::Layout::paper;
    Compositor paper(paper_display, config.camera, config.target);
    paper.set_scene(colour.view());
    (void)paper.draw(video, aid, screen.view());
    screen.save(
        {"13-paper.png", "layout \"paper\" (Figure 6.2-2): the scene camera at 2x, the wrist view 1:1 upper right"});
}

}  // namespace

int cmd_screenshots(int argc, char** argv) {
    ScreenshotSetup setup;
    if (const std::optional<int> status = read_setup(argc, argv, setup)) return *status;
    if (!make_directories(setup.out_dir)) return 1;
    const Config& config = setup.config;

    // The scene: the target a little off to the side and turned, as an operator would start.
    SyntheticRenderer renderer(config.camera, config.target);
    Detector detector(config.camera, config.target, config.detector);
    SceneParams scene;
    scene.T_camera_target = pose(18.0, 12.0, 430.0, 9.0, -13.0, 7.0);
    scene.noise_sigma = 1.0;
    scene.shading = 0.15;
    scene.shading_dir = 0.6;
    scene.clutter = 6;
    scene.seed = 7;
    Image image(config.camera.width, config.camera.height);
    renderer.render(scene, image.mutable_view());
    const Detection found = detector.detect(image.view());
    if (!found.found) {
        std::fprintf(stderr, "teleaid screenshots: the detector did not find the synthetic target (%s)\n",
                     found.reason);
        return 1;
    }
    const TrackResult track = track_from(found, TrackerState::kTrack);
    const Transform goal = goal_after(config, pose(-24.0, 16.0, 38.0, 5.0, -8.0, 6.0), track.T_camera_target);

    const std::int64_t now = monotonic_ns();
    Screen screen(setup.display, setup.format, setup.out_dir);
    Compositor compositor(setup.display, config.camera, config.target);
    const AidFrame aid = aid_for(config, track, goal, now);
    shoot_aid_elements(screen, compositor, image.view(), aid);

    // Figure 3.2-2: the goal is where the tool is now.
    screen.shoot(compositor, {"08-zero-error.png", "zero error: the T fills the reference, within tolerance"},
                 image.view(), aid_for(config, track, track.T_camera_target, now));
    // The goal behind the camera (Z < 0): the reference crosshair changes colour.
    const Transform goal_behind =
        goal_after(config, pose(30.0, -20.0, -45.0, -3.0, 10.0, -12.0), track.T_camera_target);
    screen.shoot(compositor, {"09-goal-behind.png", "goal behind (Z < 0): crosshair colour flips; bars right and up"},
                 image.view(), aid_for(config, track, goal_behind, now));

    // A lost target: two rings covered, the tracker searching; the video stays live.
    SceneParams covered = scene;
    covered.ring_present = {true, false, false, true, true};
    covered.seed = 8;
    Image lost_image(config.camera.width, config.camera.height);
    renderer.render(covered, lost_image.mutable_view());
    TrackResult lost = track_from(detector.detect(lost_image.view()), TrackerState::kAcquire);
    lost.lost_since_ns = now - 2'400'000'000;
    screen.shoot(compositor, {"10-lost.png", "target lost: live video, the aid says so"}, lost_image.view(),
                 aid_for(config, lost, goal, now));

    shoot_wrist_layout(screen, setup, image.view(), aid);
    shoot_paper_layout(screen, setup, scene.T_camera_target, image.view(), aid);
    return screen.failures() ? 1 : 0;
}

}  // namespace teleaid::app
