// Google Benchmark: each vision stage and the whole full-image detection (the ACQUIRE state) at
// 640×480, 1280×720 and 1920×1080, on synthetic frames of the default target with clutter,
// decoys and sensor noise. Frames are rendered before timing starts.
//
//   build/release/bench_vision --benchmark_min_time=0.5
#include <benchmark/benchmark.h>

#include <vector>

#include "teleaid/calib/grid_renderer.hpp"
#include "teleaid/calib/grid_target.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/track/tracker.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid {
namespace {

// The default camera scaled to another size (same field of view).
Config config_for(int width, int height) {
    Config c = default_config();
    const double s = double(width) / c.camera.width;
    c.camera.width = width;
    c.camera.height = height;
    c.camera.fx *= s;
    c.camera.fy *= s;
    c.camera.cx = 0.5 * (width - 1);
    c.camera.cy = 0.5 * (height - 1);
    return c;
}

struct Frames {
    Config config;
    std::vector<Image> images;
};

// Eight scenes across the envelope, rendered once per size.
const Frames& frames(int width, int height) {
    static std::vector<Frames> cache;
    for (const Frames& f : cache)
        if (f.config.camera.width == width) return f;
    Frames f{config_for(width, height), {}};
    SyntheticRenderer renderer(f.config.camera, f.config.target);
    SceneEnvelope env;
    env.depth_max_mm = 1000.0;
    for (int i = 0; i < 8; ++i) {
        SceneParams s = sample_scene(renderer, env, 4242 + i);
        s.clutter = 8;
        s.decoys = 3;
        s.noise_sigma = 2.0;
        f.images.emplace_back(width, height);
        renderer.render(s, f.images.back().mutable_view());
    }
    cache.push_back(std::move(f));
    return cache.back();
}

void BM_Detect(benchmark::State& state) {
    const Frames& f = frames(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
    Detector detector(f.config.camera, f.config.target, f.config.detector);
    std::size_t i = 0, found = 0, n = 0;
    for (auto _ : state) {
        const Detection& d = detector.detect(f.images[i++ % f.images.size()].view());
        found += d.found;
        ++n;
        benchmark::DoNotOptimize(d.pose.T_camera_target);
    }
    state.counters["found_fraction"] = double(found) / double(n);
}

void BM_Threshold(benchmark::State& state) {
    const Frames& f = frames(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
    AdaptiveThreshold threshold;
    threshold.configure(f.config.camera.width, f.config.camera.height, f.config.detector.threshold);
    std::size_t i = 0;
    for (auto _ : state) benchmark::DoNotOptimize(threshold.compute(f.images[i++ % f.images.size()].view()));
}

void BM_Components(benchmark::State& state) {
    const Frames& f = frames(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
    AdaptiveThreshold threshold;
    threshold.configure(f.config.camera.width, f.config.camera.height, f.config.detector.threshold);
    ConnectedComponents cc;
    cc.configure(f.config.camera.width, f.config.camera.height);
    const TileThresholds t = threshold.compute(f.images[0].view());
    for (auto _ : state) {
        cc.label(f.images[0].view(), t);
        benchmark::DoNotOptimize(cc.components().data());
    }
    state.counters["runs"] = double(cc.runs().size());
}

void BM_Ccc(benchmark::State& state) {
    const Frames& f = frames(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)));
    AdaptiveThreshold threshold;
    threshold.configure(f.config.camera.width, f.config.camera.height, f.config.detector.threshold);
    ConnectedComponents cc;
    cc.configure(f.config.camera.width, f.config.camera.height);
    cc.label(f.images[0].view(), threshold.compute(f.images[0].view()));
    CccExtractor extractor;
    extractor.configure(f.config.detector.ccc);
    std::size_t count = 0;
    for (auto _ : state) {
        const auto cccs = extractor.extract(f.images[0].view(), cc, Eigen::Vector2i::Zero(), f.config.camera,
                                            f.config.target, f.config.detector.components);
        count = cccs.size();
        benchmark::DoNotOptimize(cccs.data());
    }
    state.counters["cccs"] = double(count);
}

void BM_Pose(benchmark::State& state) {
    const Config c = default_config();
    std::array<Eigen::Vector2d, kTargetPoints> px;
    const Transform T = make_transform(rotation_from_pitch_yaw_roll({0.4, -0.3, 1.0}), Eigen::Vector3d(20, -10, 400));
    for (int i = 0; i < kTargetPoints; ++i)
        px[i] = c.camera.project(T * c.target.points_mm[i]) + Eigen::Vector2d(0.02 * i, -0.01 * i);
    PlanarPose pose;
    for (auto _ : state) {
        estimate_planar_pose(c.camera, c.target.points_mm, px, c.detector.pose, pose);
        benchmark::DoNotOptimize(pose.rms_px);
    }
}

// One TRACK step (paper §4.6: the five windows, their CCCs and the warm-started pose) on a 60 fps
// sequence of the synthetic camera's trajectories, rendered before timing. The sequence is played
// in order; the ACQUIRE at its start is outside the timing. Arguments: [tracker] rays and
// profile_tracking (1: refine from the last ray profile, 0: search every window), so one run
// compares them on the same machine state.
void BM_TrackStep(benchmark::State& state, TrajectoryKind kind) {
    Config c = default_config();
    static std::vector<std::pair<TrajectoryKind, std::vector<Image>>> cache;
    const std::vector<Image>* seq = nullptr;
    for (const auto& [k, images] : cache)
        if (k == kind) seq = &images;
    if (!seq) {
        const Trajectory trajectory(kind, c.camera, c.target);
        SyntheticRenderer renderer(c.camera, c.target);
        std::vector<Image> images;
        for (int i = 0; i < 120; ++i) {
            images.emplace_back(c.camera.width, c.camera.height);
            renderer.render(trajectory.scene(i, 60.0), images.back().mutable_view());
        }
        cache.emplace_back(kind, std::move(images));
        seq = &cache.back().second;
    }
    c.tracker.rays = static_cast<int>(state.range(0));
    c.tracker.profile_tracking = state.range(1) != 0;
    Tracker tracker(c.camera, c.target, c.detector, c.tracker);
    constexpr std::int64_t kFrameNs = 16'666'667;
    std::size_t i = 0, tracked = 0, n = 0;
    std::int64_t t_ns = 0;
    for (auto _ : state) {
        if (i % seq->size() == 0) {
            state.PauseTiming();
            tracker.reset();
            tracker.process((*seq)[0].view(), t_ns += kFrameNs);
            ++i;
            state.ResumeTiming();
        }
        const TrackResult& r = tracker.process((*seq)[i++ % seq->size()].view(), t_ns += kFrameNs);
        tracked += r.found && r.state == TrackerState::kTrack;
        ++n;
        benchmark::DoNotOptimize(r.T_camera_target);
    }
    state.counters["tracked_fraction"] = double(tracked) / double(n);
    const auto& k = tracker.counters();
    state.counters["from_profile"] = double(k.points_from_profile) /
                                     double(std::max<std::uint64_t>(1, k.points_from_profile + k.points_from_window));
}
BENCHMARK_CAPTURE(BM_TrackStep, approach, TrajectoryKind::approach)
    ->ArgNames({"rays", "profile"})
    ->Args({16, 1})
    ->Args({16, 0})
    ->Args({32, 1})
    ->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_TrackStep, sweep, TrajectoryKind::sweep)
    ->ArgNames({"rays", "profile"})
    ->Args({16, 1})
    ->Args({16, 0})
    ->Args({32, 1})
    ->Unit(benchmark::kMicrosecond);

#define SIZES ->Args({640, 480})->Args({1280, 720})->Args({1920, 1080})->Unit(benchmark::kMicrosecond)
// The worst case of ACQUIRE (issue 16 item 5): a frame full of rings (192 of a calibration grid,
// none of them the target), which took 0.2-0.6 s before the time budget. Argument: [ccc]
// time_budget_ms (0: none); wall time per frame, one thread.
void BM_DetectCalibrationGrid(benchmark::State& state) {
    Config c = default_config();
    c.detector.ccc.time_budget_ms = static_cast<double>(state.range(0));
    const Result<GridTarget> grid = make_grid_target(12, 16, 16.0);
    if (!grid.ok()) {
        state.SkipWithError(grid.error().message.c_str());
        return;
    }
    GridRenderer renderer(c.camera, grid.value());
    GridScene scene;
    scene.T_camera_target =
        make_transform(rotation_from_pitch_yaw_roll({0.087, -0.07, 0.035}), Eigen::Vector3d(-120, -88, 420));
    Image image(c.camera.width, c.camera.height);
    renderer.render(scene, image.mutable_view());
    Detector detector(c.camera, c.target, c.detector);
    int cut = 0, n = 0;
    for (auto _ : state) {
        const Detection& d = detector.detect(image.view());
        cut += d.out_of_time;
        ++n;
        benchmark::DoNotOptimize(d.found);
    }
    state.counters["out_of_time"] = double(cut) / double(n);
}

BENCHMARK(BM_Detect) SIZES;
BENCHMARK(BM_DetectCalibrationGrid)
    ->ArgName("budget_ms")
    ->Arg(8)
    ->Arg(20)
    ->Arg(0)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK(BM_Threshold) SIZES;
BENCHMARK(BM_Components) SIZES;
BENCHMARK(BM_Ccc) SIZES;
BENCHMARK(BM_Pose)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace teleaid

BENCHMARK_MAIN();
