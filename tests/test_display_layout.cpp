// [display] layout = "wrist" (issue 12): the camera view alone at the largest integer scale that
// fits above the text region, nearest-neighbour, the aid drawn at screen resolution.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/screen.hpp"

#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/geometry/pose_error.hpp"
#include "teleaid/image/y4m.hpp"
#include "teleaid/image/yuv.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid {
namespace {

using test::Screen;

TEST(WristLayout, LargestIntegerScaleThatFitsAboveTheText) {
    const Config config = default_config();
    DisplayParams d = config.display;
    d.layout = DisplayParams::Layout::wrist;
    d.video_scale = 1;  // ignored by this layout
    const Compositor c(d, config.camera, config.target);
    struct Case {
        int sw, sh, vw, vh, scale;
    };
    for (const Case& k : {Case{1280, 1024, 640, 480, 2}, Case{1280, 960, 640, 480, 1}, Case{1920, 1080, 640, 480, 2},
                          Case{2560, 2048, 640, 480, 4}, Case{800, 600, 640, 480, 1}}) {
        SCOPED_TRACE(std::to_string(k.sw) + "x" + std::to_string(k.sh));
        const OverlayLayout l = c.layout_for(k.sw, k.sh, k.vw, k.vh);
        EXPECT_EQ(l.scale, k.scale);
        EXPECT_LE(l.video.h, l.aid_area.h);
        EXPECT_LE(l.video.w, k.sw);
        EXPECT_GT(l.video.h + k.vh, l.aid_area.h) << "one step larger would not fit";
        EXPECT_EQ(l.video.x, (k.sw - l.video.w) / 2);
        // Both reticles over the picture, in its lower half, left and right of the middle.
        for (const Point2& p : {l.orientation_anchor, l.translation_centre}) {
            EXPECT_GT(p.x, l.video.x);
            EXPECT_LT(p.x, l.video.right());
            EXPECT_GT(p.y, l.video.y + 0.5 * l.video.h);
            EXPECT_LT(p.y, l.video.bottom());
        }
        EXPECT_LT(l.orientation_anchor.x, l.video.x + 0.5 * l.video.w);
        EXPECT_GT(l.translation_centre.x, l.video.x + 0.5 * l.video.w);
    }
    // The default layout keeps video_scale.
    DisplayParams centre = config.display;
    centre.video_scale = 1;
    EXPECT_EQ(Compositor(centre, config.camera, config.target).layout_for(1280, 1024, 640, 480).scale, 1);
}

// Nearest-neighbour at 2x: every screen pixel of the picture not touched by the aid is its camera
// pixel's grey, each camera pixel a 2x2 block; the crosshairs sit on the CCC centres at screen
// resolution.
TEST(WristLayout, PictureIsExactPixelsAtTwiceTheSizeWithTheAidAtScreenResolution) {
    const Config config = default_config();
    Image image(config.camera.width, config.camera.height);
    SceneParams scene;
    scene.T_camera_target = Trajectory::goal_pose();
    SyntheticRenderer(config.camera, config.target).render(scene, image.mutable_view());
    DisplayParams d = config.display;
    d.layout = DisplayParams::Layout::wrist;
    Compositor c(d, config.camera, config.target);
    Screen screen(1280, 1024);
    AidFrame aid;  // not tracking: the video alone
    c.draw(image.view(), aid, screen.view);
    const OverlayLayout& l = c.layout();
    ASSERT_EQ(l.scale, 2);
    const GreyConverter grey(screen.view.format);
    int wrong = 0;
    for (int y = 0; y < l.video.h; ++y)
        for (int x = 0; x < l.video.w; ++x)
            wrong += screen.at(l.video.x + x, l.video.y + y) != grey.lut(image.view().at(x / 2, y / 2));
    EXPECT_EQ(wrong, 0);

    // With a pose: a crosshair's centre on screen is the camera point mapped at 2x (sub-pixel).
    TrackResult t;
    t.state = TrackerState::kTrack;
    t.found = true;
    t.points_valid = 0x1F;
    t.points_px[0] = Eigen::Vector2d(100.25, 200.75);
    const Point2 p = screen_from_camera(l, t.points_px[0]);
    EXPECT_DOUBLE_EQ(p.x, l.video.x + 2 * 100.25 + 0.5);
    EXPECT_DOUBLE_EQ(p.y, l.video.y + 2 * 200.75 + 0.5);
}

// A colour scene with every pixel distinct enough to catch a wrong offset or scale: Y a diagonal
// ramp, Cb across, Cr down.
Yuv420Image colour_scene(int w, int h) {
    Yuv420Image scene(w, h);
    MutableImageView y = scene.luma();
    for (int r = 0; r < h; ++r)
        for (int c = 0; c < w; ++c) y.row(r)[c] = static_cast<std::uint8_t>(16 + (r + 3 * c) % 220);
    const int cw = (w + 1) / 2, ch = (h + 1) / 2;
    std::uint8_t* cb = scene.chroma();
    std::uint8_t* cr = cb + Yuv420Image::chroma_size(w, h);
    for (int r = 0; r < ch; ++r)
        for (int c = 0; c < cw; ++c) {
            cb[r * cw + c] = static_cast<std::uint8_t>(60 + (c * 136) / cw);
            cr[r * cw + c] = static_cast<std::uint8_t>(200 - (r * 136) / ch);
        }
    return scene;
}

// Figure 6.2-2: the scene at 2x fills the screen above the text, the wrist view sits 1:1 in the
// upper right quadrant; every pixel is the scene's (at 2x) or the wrist frame's, apart from the
// aid's, and the aid draws only inside the wrist view.
TEST(PaperLayout, SceneAtTwiceTheSizeAndTheWristViewOneToOneInTheUpperRightQuadrant) {
    const Config config = default_config();
    Image wrist(config.camera.width, config.camera.height);
    SceneParams scene_params;
    scene_params.T_camera_target = Trajectory::goal_pose();
    SyntheticRenderer(config.camera, config.target).render(scene_params, wrist.mutable_view());
    const Yuv420Image scene = colour_scene(640, 480);
    DisplayParams d = config.display;
    d.layout = DisplayParams::Layout::paper;
    Screen screen(1280, 1024);
    const GreyConverter grey(screen.view.format);

    // With the aid: a pose and a goal off to the side.
    TrackResult t;
    t.state = TrackerState::kTrack;
    t.found = true;
    t.points_valid = 0x1F;
    for (int i = 0; i < kTargetPoints; ++i) t.points_px[i] = Eigen::Vector2d(200 + 60 * i, 220 + 10 * i);
    t.T_camera_target = Trajectory::goal_pose();
    AidFrame aid;
    aid.track = t;
    aid.has_goal = true;
    aid.T_camera_target_goal = Trajectory::goal_pose();
    aid.T_camera_target_goal.translation().x() += 25.0;
    aid.has_error = true;
    aid.error =
        compute_pose_error(t.T_camera_target, aid.T_camera_target_goal, config.T_tool_camera, config.pose_error_mode);

    for (const bool video_only : {true, false}) {
        SCOPED_TRACE(video_only ? "aid hidden" : "aid shown");
        Compositor c(d, config.camera, config.target);
        c.set_scene(scene.view());
        aid.video_only = video_only;
        c.draw(wrist.view(), aid, screen.view);
        const OverlayLayout& l = c.layout();
        ASSERT_EQ(l.scene_scale, 2);
        EXPECT_EQ((std::vector<int>{l.scene.x, l.scene.y, l.scene.w, l.scene.h}), (std::vector<int>{0, 0, 1280, 960}));
        EXPECT_EQ((std::vector<int>{l.video.x, l.video.y, l.video.w, l.video.h}), (std::vector<int>{640, 0, 640, 480}));
        const YCbCrView v = scene.view();
        int scene_wrong = 0, wrist_wrong = 0;
        for (int y = 0; y < 960; ++y)
            for (int x = 0; x < 1280; ++x) {
                const bool in_wrist = x >= 640 && y < 480;
                std::uint32_t want = 0;
                if (in_wrist) {
                    want = grey.lut(wrist.view().at(x - 640, y));
                } else {
                    const int sx = x / 2, sy = y / 2;
                    want = pack_colour(screen.view.format,
                                       rgb_from_ycbcr(v.y[sy * v.y_stride + sx], v.cb[(sy / 2) * v.c_stride + sx / 2],
                                                      v.cr[(sy / 2) * v.c_stride + sx / 2]));
                }
                (in_wrist ? wrist_wrong : scene_wrong) += screen.at(x, y) != want;
            }
        if (video_only) {
            EXPECT_EQ(scene_wrong, 0);
            EXPECT_EQ(wrist_wrong, 0);
        } else {
            EXPECT_EQ(scene_wrong, 0) << "the aid stays inside the wrist view";
            EXPECT_GT(wrist_wrong, 1000) << "the whole aid is drawn on the wrist view";
            EXPECT_LT(wrist_wrong, 640 * 480 / 4);
        }
    }
}

TEST(PaperLayout, WithoutASceneTheSceneAreaSaysSoAndTheWristViewStays) {
    const Config config = default_config();
    Image wrist(config.camera.width, config.camera.height);
    for (int y = 0; y < wrist.height(); ++y)
        for (int x = 0; x < wrist.width(); ++x) wrist.at(x, y) = static_cast<std::uint8_t>((x + y) & 0xff);
    DisplayParams d = config.display;
    d.layout = DisplayParams::Layout::paper;
    d.wrist_corner = DisplayParams::Corner::lower_left;
    Compositor c(d, config.camera, config.target);
    Screen screen(1280, 1024);
    c.draw(wrist.view(), AidFrame{}, screen.view);
    const OverlayLayout& l = c.layout();
    EXPECT_EQ((std::vector<int>{l.video.x, l.video.y}), (std::vector<int>{0, 480}));
    const GreyConverter grey(screen.view.format);
    EXPECT_EQ(screen.at(5, 480 + 7), grey.lut(wrist.view().at(5, 7)));
    EXPECT_EQ(screen.at(1000, 100), pack_colour(screen.view.format, Rgb{40, 40, 40})) << "the scene area, greyed";
    int sign = 0;  // the "NO SCENE CAMERA" text
    for (int y = 0; y < 960; ++y)
        for (int x = 0; x < 1280; ++x) sign += screen.at(x, y) == pack_colour(screen.view.format, aid_colour::kWarn);
    EXPECT_GT(sign, 100);
}

// ---------------------------------------------------------------- replay --scene

std::string read_text(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// `teleaid replay --scene SCENE.y4m WRIST.y4m --out OUT.y4m`: each composed frame is scene frame k
// at 2x with wrist frame k 1:1 in the upper right quadrant (checked in the recording's own 4:2:0:
// luma within 2 levels, the scene's colour within 3).
TEST(SceneReplay, ComposesTheSceneAndWristRecordingsFrameForFrame) {
    char tmpl[] = "/tmp/teleaid-scene-XXXXXX";
    ASSERT_NE(::mkdtemp(tmpl), nullptr);
    const std::string dir = tmpl;
    const Config config = default_config();
    constexpr int kFrames = 3;
    std::vector<Image> wrist;
    std::vector<Yuv420Image> scene;
    {
        auto w = Y4mWriter::create(dir + "/wrist.y4m", 640, 480, 30, 1);
        auto sc = Y4mWriter::create(dir + "/scene.y4m", 640, 480, 30, 1, Y4mWriter::Chroma::k420jpeg);
        ASSERT_TRUE(w.ok() && sc.ok());
        for (int k = 0; k < kFrames; ++k) {
            SceneParams p;
            p.T_camera_target = Trajectory::goal_pose();
            p.T_camera_target.translation().x() += 10.0 * k;
            wrist.emplace_back(640, 480);
            SyntheticRenderer(config.camera, config.target).render(p, wrist.back().mutable_view());
            ASSERT_TRUE((*w)->write_frame(wrist.back().view()).ok());
            // Mild colours (no clamping in the round trip), different in every frame.
            Yuv420Image s(640, 480);
            for (int y = 0; y < 480; ++y)
                for (int x = 0; x < 640; ++x)
                    s.luma().row(y)[x] = static_cast<std::uint8_t>(60 + (x + 2 * y + 17 * k) % 130);
            std::uint8_t* cb = s.chroma();
            std::uint8_t* cr = cb + Yuv420Image::chroma_size(640, 480);
            for (int y = 0; y < 240; ++y)
                for (int x = 0; x < 320; ++x) {
                    cb[y * 320 + x] = static_cast<std::uint8_t>(108 + (x + 5 * k) % 40);
                    cr[y * 320 + x] = static_cast<std::uint8_t>(148 - (y + 7 * k) % 40);
                }
            ASSERT_TRUE((*sc)->write_frame_planes(s.view().y, 640 * 480 * 3 / 2).ok());
            scene.push_back(std::move(s));
        }
        ASSERT_TRUE((*w)->close().ok());
        ASSERT_TRUE((*sc)->close().ok());
    }
    // No aid element: the quadrant is the wrist frame alone.
    std::ofstream(dir + "/c.toml")
        << "[display]\nfile = \"" << dir
        << "/fb.raw\"\n[aid]\ncrosshairs = false\nwireframe = false\n"
           "orientation_reticle = false\norientation_text = false\ntranslation_reticle = false\n"
           "translation_text = false\n";
    const std::string cmd = std::string(TELEAID_BINARY) + " replay --config " + dir + "/c.toml --log " + dir +
                            "/log.jsonl --fast --scene " + dir + "/scene.y4m --out " + dir + "/out.y4m " + dir +
                            "/wrist.y4m 2>" + dir + "/err.txt";
    ASSERT_EQ(std::system(cmd.c_str()), 0) << read_text(dir + "/err.txt");
    auto out = Y4mReader::open(dir + "/out.y4m");
    ASSERT_TRUE(out.ok()) << out.message();
    ASSERT_EQ((*out)->header().width, 1280);
    ASSERT_EQ((*out)->header().height, 1024);
    Yuv420Image frame(1280, 1024);
    for (int k = 0; k < kFrames; ++k) {
        SCOPED_TRACE("frame " + std::to_string(k));
        const Result<bool> got = (*out)->read_frame(frame.luma(), frame.chroma());
        ASSERT_TRUE(got.ok() && *got);
        const YCbCrView o = frame.view(), s = scene[static_cast<std::size_t>(k)].view();
        int luma_off = 0, chroma_off = 0;
        for (int y = 0; y < 960; ++y)
            for (int x = 0; x < 1280; ++x) {
                const bool in_wrist = x >= 640 && y < 480;
                const int want = in_wrist ? wrist[static_cast<std::size_t>(k)].view().at(x - 640, y)
                                          : s.y[(y / 2) * s.y_stride + x / 2];
                luma_off += std::abs(o.y[y * o.y_stride + x] - want) > 2;
            }
        for (int cy = 0; cy < 480; ++cy)
            for (int cx = 0; cx < 640; ++cx) {
                if (cx >= 320 && cy < 240) continue;  // the wrist quadrant: grey
                const int i = (cy / 2) * s.c_stride + cx / 2;
                chroma_off += std::abs(o.cb[cy * o.c_stride + cx] - s.cb[i]) > 3 ||
                              std::abs(o.cr[cy * o.c_stride + cx] - s.cr[i]) > 3;
            }
        EXPECT_EQ(luma_off, 0);
        EXPECT_EQ(chroma_off, 0);
    }
    std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace teleaid
