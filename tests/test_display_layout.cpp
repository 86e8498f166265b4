// [display] layout = "wrist" (issue 12): the camera view alone at the largest integer scale that
// fits above the text region, nearest-neighbour, the aid drawn at screen resolution.
#include <vector>

#include <gtest/gtest.h>

#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid {
namespace {

struct Screen {
    std::vector<std::uint32_t> pixels;
    PixelView view;
    Screen(int w, int h) : pixels(static_cast<std::size_t>(w) * h) {
        view.data = reinterpret_cast<std::uint8_t*>(pixels.data());
        view.width = w;
        view.height = h;
        view.line_length = w * 4;
    }
    std::uint32_t at(int x, int y) const { return pixels[static_cast<std::size_t>(y) * view.width + x]; }
};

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

}  // namespace
}  // namespace teleaid
