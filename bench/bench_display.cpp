// Google Benchmark: composing the operator's screen (issue 4's target: a 640×480 grey frame plus
// the overlay into XRGB8888 in ≤ 0.5 ms median on one core). Every iteration changes the pose
// error and the frame rate, so the reticles move and the text fields are redrawn, as in
// tracking; two screen buffers alternate as with a panning framebuffer.
//
//   build/release/bench_display --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/display/compositor.hpp"
#include "teleaid/sim/scene_view.hpp"

namespace teleaid {
namespace {

struct Bench {
    Config config = default_config();
    Image video{640, 480};
    std::vector<std::uint8_t> pixels[2];
    PixelView screens[2];
    AidFrame aid;

    Bench(int width, int height, PixelFormat format) {
        for (int y = 0; y < 480; ++y)
            for (int x = 0; x < 640; ++x) video.at(x, y) = static_cast<std::uint8_t>((x * 5 + y * 3) & 0xFF);
        for (int b = 0; b < 2; ++b) {
            pixels[b].assign(static_cast<std::size_t>(width) * height * format.bytes_per_pixel, 0);
            screens[b] = PixelView{pixels[b].data(), width, height, width * format.bytes_per_pixel, format};
        }
        const Transform now =
            make_transform(rotation_from_pitch_yaw_roll({0.1, -0.2, 0.1}), Eigen::Vector3d(20, 10, 450));
        aid.track.state = TrackerState::kTrack;
        aid.track.found = true;
        aid.track.points_valid = 0x1F;
        aid.track.T_camera_target = now;
        for (int i = 0; i < kTargetPoints; ++i) {
            aid.track.points_px[i] = config.camera.project(now * config.target.points_mm[i]);
            aid.track.ring_radius_px[i] = 12.0;
        }
        aid.has_goal = true;
        aid.goal_name[0] = 'g';
        aid.T_camera_target_goal = make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 400));
        aid.has_error = true;
        aid.aid = config.aid;
        aid.error = compute_pose_error(now, aid.T_camera_target_goal, Transform::Identity(), PoseErrorMode::exact);
    }
};

enum class SceneLayout { kI420, kYuyv, kNv12, kSynthetic };

void run(benchmark::State& state, int width, int height, PixelFormat format, int scale,
         DisplayParams::Layout layout = DisplayParams::Layout::centre, SceneLayout scene_layout = SceneLayout::kI420) {
    Bench b(width, height, format);
    DisplayParams display = b.config.display;
    display.video_scale = scale;
    display.layout = layout;
    Compositor compositor(display, b.config.camera, b.config.target);
    // Layout paper: a 640x480 colour scene picture (its content does not change the cost).
    Yuv420Image scene(640, 480);
    for (int y = 0; y < 480; ++y)
        for (int x = 0; x < 640; ++x) scene.luma().row(y)[x] = static_cast<std::uint8_t>((x + y) & 0xff);
    std::fill(scene.chroma(), scene.chroma() + 2 * Yuv420Image::chroma_size(640, 480), std::uint8_t{100});
    // The same picture as a camera's YUYV or NV12 buffer (issue 12: converted where it lies).
    std::vector<std::uint8_t> yuyv(640 * 480 * 2, 100), nv12(640 * 480 * 3 / 2, 100);
    for (int y = 0; y < 480; ++y)
        for (int x = 0; x < 640; ++x)
            yuyv[static_cast<std::size_t>(y * 1280 + 2 * x)] = nv12[static_cast<std::size_t>(y * 640 + x)] =
                scene.luma().row(y)[x];
    // The synthetic scene camera renders a picture per frame: its cost here too.
    SceneViewRenderer scene_camera(b.config.target, SceneViewOptions{}, Trajectory::home_pose());
    std::uint8_t* cb = scene.chroma();
    std::uint8_t* cr = cb + Yuv420Image::chroma_size(640, 480);
    if (layout == DisplayParams::Layout::paper) {
        switch (scene_layout) {
            case SceneLayout::kI420:
            case SceneLayout::kSynthetic: compositor.set_scene(scene.view()); break;
            case SceneLayout::kYuyv: compositor.set_scene(YCbCrView::yuyv(yuyv.data(), 640, 480, 1280)); break;
            case SceneLayout::kNv12:
                compositor.set_scene(YCbCrView::nv12(nv12.data(), nv12.data() + 640 * 480, 640, 480, 640));
                break;
        }
    }
    int i = 0;
    for (auto _ : state) {
        if (scene_layout == SceneLayout::kSynthetic)
            scene_camera.render(Trajectory::home_pose(), scene.luma().data, cb, cr);
        b.aid.error.rotation.yaw = 0.05 * std::sin(0.1 * i);
        b.aid.error.translation_mm.x() = 20.0 * std::cos(0.07 * i);
        b.aid.fps = 30.0 + 0.1 * (i % 10);
        const RowSpan rows = compositor.draw(b.video.view(), b.aid, b.screens[i & 1], i & 1);
        benchmark::DoNotOptimize(rows);
        benchmark::ClobberMemory();
        ++i;
    }
    state.SetItemsProcessed(state.iterations());
}

void BM_Compose_640x480_Xrgb8888_Screen1280x1024(benchmark::State& s) {
    run(s, 1280, 1024, pixel_format_xrgb8888(), 1);
}
void BM_Compose_640x480_Xrgb8888_Screen640x480(benchmark::State& s) { run(s, 640, 480, pixel_format_xrgb8888(), 1); }
void BM_Compose_640x480_Rgb565_Screen1280x1024(benchmark::State& s) { run(s, 1280, 1024, pixel_format_rgb565(), 1); }
void BM_Compose_640x480_Rgb888_Screen1280x1024(benchmark::State& s) { run(s, 1280, 1024, pixel_format_rgb888(), 1); }
void BM_Compose_640x480_Scale2_Xrgb8888_Screen1280x1024(benchmark::State& s) {
    run(s, 1280, 1024, pixel_format_xrgb8888(), 2);
}
// Issue 12's layouts at 1280x1024: the wrist view alone at 2x, and the paper's (scene at 2x,
// wrist 1:1 upper right).
void BM_Compose_LayoutWrist_Xrgb8888_Screen1280x1024(benchmark::State& s) {
    run(s, 1280, 1024, pixel_format_xrgb8888(), 1, DisplayParams::Layout::wrist);
}
void BM_Compose_LayoutPaper_Xrgb8888_Screen1280x1024(benchmark::State& s) {
    run(s, 1280, 1024, pixel_format_xrgb8888(), 1, DisplayParams::Layout::paper);
}

void BM_Compose_LayoutPaper_SceneYuyv_Xrgb8888_Screen1280x1024(benchmark::State& s) {
    run(s, 1280, 1024, pixel_format_xrgb8888(), 1, DisplayParams::Layout::paper, SceneLayout::kYuyv);
}
void BM_Compose_LayoutPaper_SceneNv12_Xrgb8888_Screen1280x1024(benchmark::State& s) {
    run(s, 1280, 1024, pixel_format_xrgb8888(), 1, DisplayParams::Layout::paper, SceneLayout::kNv12);
}
// The synthetic scene camera's render (on the scene thread in the product) plus the compose.
void BM_Compose_LayoutPaper_SyntheticSceneRender_Xrgb8888_Screen1280x1024(benchmark::State& s) {
    run(s, 1280, 1024, pixel_format_xrgb8888(), 1, DisplayParams::Layout::paper, SceneLayout::kSynthetic);
}
void BM_SyntheticSceneRender_640x480(benchmark::State& state) {
    const Config config = default_config();
    SceneViewRenderer r(config.target, SceneViewOptions{}, Trajectory::home_pose());
    Yuv420Image image(640, 480);
    std::uint8_t* cb = image.chroma();
    int i = 0;
    for (auto _ : state) {
        Transform T = Trajectory::home_pose();
        T.translation().x() += 30.0 * std::sin(0.1 * i++);
        r.render(T, image.luma().data, cb, cb + Yuv420Image::chroma_size(640, 480));
        benchmark::ClobberMemory();
    }
}

// The video conversion alone, 640×480 grey → XRGB8888.
void BM_GreyToXrgb8888_640x480(benchmark::State& state) {
    Image video(640, 480, 100);
    std::vector<std::uint8_t> out(640 * 480 * 4);
    const GreyConverter conv(pixel_format_xrgb8888());
    for (auto _ : state) {
        for (int y = 0; y < 480; ++y) conv.convert(video.view().row(y), out.data() + y * 640 * 4, 640);
        benchmark::ClobberMemory();
    }
}

BENCHMARK(BM_Compose_640x480_Xrgb8888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_640x480_Xrgb8888_Screen640x480)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_640x480_Rgb565_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_640x480_Rgb888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_640x480_Scale2_Xrgb8888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_LayoutWrist_Xrgb8888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_LayoutPaper_Xrgb8888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_LayoutPaper_SceneYuyv_Xrgb8888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_LayoutPaper_SceneNv12_Xrgb8888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_Compose_LayoutPaper_SyntheticSceneRender_Xrgb8888_Screen1280x1024)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_SyntheticSceneRender_640x480)->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_GreyToXrgb8888_640x480)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace teleaid

BENCHMARK_MAIN();
