// Frame sources: Y4M and PGM files, the synthetic camera and its trajectories, the V4L2 camera
// (against a real device where one exists), the reopening wrapper and the factory.
#include <gtest/gtest.h>

#include "support/allocation_counter.hpp"
#include "support/test_config.hpp"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "teleaid/capture/frame_pool.hpp"
#include "teleaid/capture/pgm_directory_source.hpp"
#include "teleaid/capture/reopening_source.hpp"
#include "teleaid/capture/synthetic_source.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/capture/v4l2_source.hpp"
#include "teleaid/capture/y4m_source.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/devices/make_source.hpp"
#include "teleaid/image/pgm.hpp"
#include "teleaid/image/y4m.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid {
namespace {

namespace fs = std::filesystem;

// A fresh directory per test, removed afterwards.
struct TempDir {
    fs::path path;
    TempDir() {
        const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
        path = fs::temp_directory_path() /
               ("teleaid_capture_" + std::string(info->name()) + "_" + std::to_string(::getpid()));
        fs::remove_all(path);
        fs::create_directories(path);
    }
    ~TempDir() {
        std::error_code ec;
        fs::remove_all(path, ec);
    }
    std::string file(const std::string& name) const { return (path / name).string(); }
};

// A frame whose every pixel says which frame it is and where it is.
std::uint8_t pattern(int frame, int x, int y) { return static_cast<std::uint8_t>(frame * 37 + x + 3 * y); }

std::string write_y4m(const TempDir& dir, int frames, int w, int h, int fps) {
    const std::string path = dir.file("seq.y4m");
    auto writer = Y4mWriter::create(path, w, h, fps, 1);
    EXPECT_TRUE(writer.ok());
    Image img(w, h);
    for (int k = 0; k < frames; ++k) {
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) img.at(x, y) = pattern(k, x, y);
        EXPECT_TRUE(writer.value()->write_frame(img.view()).ok());
    }
    EXPECT_TRUE(writer.value()->close().ok());
    return path;
}

bool frame_matches(const CapturedFrame& f, int k) {
    for (int y = 0; y < f.luma.height; ++y)
        for (int x = 0; x < f.luma.width; ++x)
            if (f.luma.at(x, y) != pattern(k, x, y)) return false;
    return true;
}

// ---- Y4M ----

// The live synthetic cameras' clock: the newest frame due wins, the ones passed over are
// counted; unpaced, nothing is waited for and nothing passed over (no division by its period).
TEST(LiveClockTest, TakesTheNewestFrameDueAndCountsThoseItPassesOver) {
    LiveClock unpaced;
    unpaced.start(0);
    std::int64_t k = 7;
    std::uint32_t dropped = 0;
    EXPECT_TRUE(unpaced.wait_newest(0, k, dropped));
    EXPECT_EQ(k, 7);
    EXPECT_EQ(dropped, 0u);

    LiveClock paced;
    paced.start(5'000'000);  // 5 ms
    k = 0;
    EXPECT_TRUE(paced.wait_newest(1000, k, dropped)) << "frame 0 is due at the start";
    EXPECT_EQ(dropped, 0u);
    ::usleep(30'000);  // six periods
    k = 1;
    ASSERT_TRUE(paced.wait_newest(1000, k, dropped));
    EXPECT_GE(k, 6);
    EXPECT_EQ(dropped, static_cast<std::uint32_t>(k - 1));
    // A frame not due within the timeout: false, `k` as it was.
    std::int64_t far = k + 1000;
    EXPECT_FALSE(paced.wait_newest(1, far, dropped));
    EXPECT_EQ(far, k + 1000);
}

TEST(Y4mSourceTest, YieldsEveryFrameWithItsLumaAndSequenceThenEnd) {
    TempDir dir;
    const std::string path = write_y4m(dir, 6, 40, 30, 25);
    Y4mSource src({path, 3, /*paced=*/false, 60.0, 40, 30});
    ASSERT_TRUE(src.start().ok());
    EXPECT_EQ(src.width(), 40);
    EXPECT_EQ(src.height(), 30);
    EXPECT_FALSE(src.live());
    EXPECT_DOUBLE_EQ(src.fps(), 25.0);
    for (int k = 0; k < 6; ++k) {
        CapturedFrame f;
        auto r = src.grab(f, 100);
        ASSERT_TRUE(r.ok()) << r.message();
        ASSERT_EQ(r.value(), GrabStatus::kFrame);
        EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(k));
        EXPECT_EQ(f.dropped_before, 0u);
        EXPECT_GT(f.times.capture_ns, 0);
        EXPECT_TRUE(frame_matches(f, k)) << "frame " << k;
        src.release(f);
    }
    CapturedFrame f;
    auto r = src.grab(f, 100);
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(r.value(), GrabStatus::kEnd);
    // start() again rewinds.
    ASSERT_TRUE(src.start().ok());
    ASSERT_EQ(src.grab(f, 100).value(), GrabStatus::kFrame);
    EXPECT_EQ(f.sequence, 0u);
    EXPECT_TRUE(frame_matches(f, 0));
    src.release(f);
}

TEST(Y4mSourceTest, PacedFramesAreStampedOnePeriodApart) {
    TempDir dir;
    const std::string path = write_y4m(dir, 3, 16, 8, 1000);  // 1 ms apart, so the test is quick
    Y4mSource src({path, 2, /*paced=*/true, 60.0, 0, 0});
    ASSERT_TRUE(src.start().ok());
    std::vector<std::int64_t> stamps;
    while (stamps.size() < 3) {
        CapturedFrame f;
        auto r = src.grab(f, 1000);
        ASSERT_TRUE(r.ok());
        if (r.value() == GrabStatus::kTimeout) continue;
        ASSERT_EQ(r.value(), GrabStatus::kFrame);
        stamps.push_back(f.times.capture_ns);
        src.release(f);
    }
    // The schedule, not the wall clock: exactly one period apart unless the pipeline fell behind.
    for (std::size_t i = 1; i < stamps.size(); ++i) EXPECT_GE(stamps[i] - stamps[i - 1], 1'000'000 - 1);
}

TEST(Y4mSourceTest, StarvesWhileEveryBufferIsHeld) {
    TempDir dir;
    const std::string path = write_y4m(dir, 5, 16, 8, 30);
    Y4mSource src({path, 2, false, 60.0, 0, 0});
    ASSERT_TRUE(src.start().ok());
    CapturedFrame a, b, c;
    ASSERT_EQ(src.grab(a, 10).value(), GrabStatus::kFrame);
    ASSERT_EQ(src.grab(b, 10).value(), GrabStatus::kFrame);
    EXPECT_NE(a.luma.data, b.luma.data);
    EXPECT_EQ(src.grab(c, 10).value(), GrabStatus::kStarved);
    EXPECT_TRUE(frame_matches(a, 0));  // still intact while held
    src.release(a);
    ASSERT_EQ(src.grab(c, 10).value(), GrabStatus::kFrame);
    EXPECT_EQ(c.sequence, 2u);  // nothing was skipped while starved
    EXPECT_TRUE(frame_matches(c, 2));
    EXPECT_TRUE(frame_matches(b, 1));
    src.release(b);
    src.release(c);
}

TEST(Y4mSourceTest, WrongSizeMissingFileAndTruncationAreErrorsNamingTheFile) {
    TempDir dir;
    const std::string path = write_y4m(dir, 2, 16, 8, 30);
    Y4mSource wrong({path, 2, false, 60.0, 640, 480});
    auto r = wrong.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find(path), std::string::npos);
    EXPECT_NE(r.message().find("16x8"), std::string::npos);

    Y4mSource missing({dir.file("none.y4m"), 2, false, 60.0, 0, 0});
    r = missing.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("none.y4m"), std::string::npos);

    // Cut the last frame short.
    fs::resize_file(path, fs::file_size(path) - 20);
    Y4mSource cut({path, 2, false, 60.0, 0, 0});
    ASSERT_TRUE(cut.start().ok());
    CapturedFrame f;
    ASSERT_EQ(cut.grab(f, 10).value(), GrabStatus::kFrame);
    cut.release(f);
    auto g = cut.grab(f, 10);
    ASSERT_FALSE(g.ok());
    EXPECT_NE(g.message().find("frame 1"), std::string::npos) << g.message();
}

TEST(Y4mSourceTest, SteadyStateGrabAndReleaseAllocateNothing) {
    TempDir dir;
    const std::string path = write_y4m(dir, 40, 64, 48, 30);
    Y4mSource src({dir.file("seq.y4m"), 3, false, 60.0, 0, 0});
    ASSERT_TRUE(src.start().ok());
    CapturedFrame f;
    ASSERT_EQ(src.grab(f, 10).value(), GrabStatus::kFrame);  // first read warms the FILE buffer
    src.release(f);
    int frames = 0;
    GrabStatus last = GrabStatus::kFrame;
    {
        testing::AllocationCounter counter;
        for (;;) {
            auto r = src.grab(f, 10);
            if (!r.ok() || r.value() != GrabStatus::kFrame) {
                last = r.ok() ? r.value() : GrabStatus::kTimeout;
                break;
            }
            ++frames;
            src.release(f);
        }
        EXPECT_EQ(counter.count(), 0);
    }
    EXPECT_EQ(frames, 39);
    EXPECT_EQ(last, GrabStatus::kEnd);
}

// ---- PGM directory ----

TEST(PgmDirectorySourceTest, FilesInNameOrderAndACorruptOneIsSkipped) {
    TempDir dir;
    auto write = [&](const std::string& name, int k) {
        Image img(12, 10);
        for (int y = 0; y < 10; ++y)
            for (int x = 0; x < 12; ++x) img.at(x, y) = pattern(k, x, y);
        ASSERT_TRUE(write_pgm(dir.file(name), img.view()).ok());
    };
    write("frame_0002.pgm", 2);
    write("frame_0000.pgm", 0);
    write("frame_0003.pgm", 3);
    { std::ofstream(dir.file("frame_0001.pgm")) << "P5\n12 10\n255\nshort"; }  // truncated
    { std::ofstream(dir.file("notes.txt")) << "not an image"; }

    PgmDirectorySource src({dir.path.string(), 2, false, 60.0, 12, 10});
    ASSERT_TRUE(src.start().ok());
    std::vector<int> seen;
    std::vector<std::uint32_t> dropped;
    for (;;) {
        CapturedFrame f;
        auto r = src.grab(f, 10);
        ASSERT_TRUE(r.ok()) << r.message();
        if (r.value() == GrabStatus::kEnd) break;
        ASSERT_EQ(r.value(), GrabStatus::kFrame);
        const int k = static_cast<int>(f.sequence);
        seen.push_back(k);
        dropped.push_back(f.dropped_before);
        EXPECT_TRUE(frame_matches(f, k)) << src.file_of(f.sequence);
        EXPECT_NE(src.file_of(f.sequence).find("frame_000" + std::to_string(k)), std::string::npos);
        src.release(f);
    }
    EXPECT_EQ(seen, (std::vector<int>{0, 2, 3}));
    EXPECT_EQ(dropped, (std::vector<std::uint32_t>{0, 1, 0}));
    EXPECT_EQ(src.files_skipped(), 1);
}

TEST(PgmDirectorySourceTest, EmptyOrMissingDirectoryIsAnError) {
    TempDir dir;
    PgmDirectorySource empty({dir.path.string(), 2, false, 60.0, 0, 0});
    auto r = empty.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find(dir.path.string()), std::string::npos);
    PgmDirectorySource missing({dir.file("nope"), 2, false, 60.0, 0, 0});
    r = missing.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("nope"), std::string::npos);
}

// ---- Trajectories ----

struct TrajectoryFixture : ::testing::Test {
    Config config = test::config_without_time_budget();
    SyntheticRenderer renderer{config.camera, config.target};
    static constexpr double kFps = 60.0;

    Trajectory make(TrajectoryKind kind) const { return Trajectory(kind, config.camera, config.target); }
    RenderTruth truth(const Trajectory& t, std::int64_t k) const { return renderer.truth(t.scene(k, kFps)); }
    static int visible(const RenderTruth& t) {
        return static_cast<int>(std::count(t.visible.begin(), t.visible.end(), true));
    }
};

using TrajectoryTest = TrajectoryFixture;

TEST_F(TrajectoryTest, NamesRoundTrip) {
    for (const auto k : {TrajectoryKind::approach, TrajectoryKind::sweep, TrajectoryKind::exit,
                         TrajectoryKind::occluder, TrajectoryKind::tour, TrajectoryKind::still})
        EXPECT_EQ(trajectory_from_name(trajectory_name(k)), k);
    EXPECT_FALSE(trajectory_from_name("orbit").has_value());
}

TEST_F(TrajectoryTest, ScenesAreAPureFunctionOfFrameAndRate) {
    const Trajectory a = make(TrajectoryKind::tour), b = make(TrajectoryKind::tour);
    for (std::int64_t k : {0, 1, 77, 300, 555, 900, 1200, 5000}) {
        const SceneParams sa = a.scene(k, kFps), sb = b.scene(k, kFps), sa2 = a.scene(k, kFps);
        EXPECT_TRUE(sa.T_camera_target.isApprox(sb.T_camera_target, 0.0)) << k;
        EXPECT_TRUE(sa.T_camera_target.isApprox(sa2.T_camera_target, 0.0)) << k;
        EXPECT_EQ(sa.motion_blur_px[0], sb.motion_blur_px[0]);
        EXPECT_EQ(sa.motion_blur_px[1], sb.motion_blur_px[1]);
        EXPECT_EQ(sa.occluder.u_px, sb.occluder.u_px);
        EXPECT_EQ(sa.seed, sb.seed);
    }
    // Different frames differ in their noise.
    EXPECT_NE(a.scene(3, kFps).seed, a.scene(4, kFps).seed);
    // The tour repeats.
    const std::int64_t P = a.period_frames(kFps);
    EXPECT_TRUE(a.scene(17, kFps).T_camera_target.isApprox(a.scene(17 + P, kFps).T_camera_target, 1e-12));
}

TEST_F(TrajectoryTest, ApproachReachesTheGoalAndHoldsStillNearIt) {
    const Trajectory t = make(TrajectoryKind::approach);
    EXPECT_GT(t.pose_at(0, kFps).translation().z(), 800.0);
    const Transform goal = Trajectory::goal_pose();
    for (std::int64_t k = 240; k < 1200; k += 37) {
        const Transform T = t.scene(k, kFps).T_camera_target;
        EXPECT_LT((T.translation() - goal.translation()).norm(), 1.0) << k;
        EXPECT_LT(rotation_angle_between(T.linear(), goal.linear()), 0.2 * 3.14159265 / 180.0) << k;
        EXPECT_EQ(visible(truth(t, k)), 5) << k;
    }
    // Monotonic approach: the distance to the goal never grows on the way.
    double last = 1e9;
    for (std::int64_t k = 0; k < 240; k += 4) {  // 240: the goal, then the tremor
        const double d = (t.pose_at(static_cast<double>(k), kFps).translation() - goal.translation()).norm();
        EXPECT_LE(d, last + 1e-9) << k;
        last = d;
    }
}

TEST_F(TrajectoryTest, SweepMovesUpTo60PxPerFrameWithMatchingBlur) {
    const Trajectory t = make(TrajectoryKind::sweep);
    const std::int64_t n = t.period_frames(kFps);
    auto centre = [&](std::int64_t k) {
        const RenderTruth tr = truth(t, k);
        Eigen::Vector2d c = Eigen::Vector2d::Zero();
        for (const auto& p : tr.points_px) c += p / kTargetPoints;
        return c;
    };
    double peak = 0.0;
    RenderTruth prev = truth(t, 0);
    for (std::int64_t k = 1; k <= n; ++k) {
        const RenderTruth cur = truth(t, k);
        EXPECT_EQ(visible(cur), 5) << k;
        double motion = 0.0;
        for (int i = 0; i < kTargetPoints; ++i)
            motion = std::max(motion, (cur.points_px[i] - prev.points_px[i]).norm());
        EXPECT_LE(motion, 60.0) << k;
        peak = std::max(peak, motion);
        // Blur = the motion during the 2 ms exposure, 0.12 of a frame at 60 fps (the velocity
        // at frame k from a central difference).
        const SceneParams s = t.scene(k, kFps);
        const Eigen::Vector2d velocity = 0.5 * (centre(k + 1) - centre(k - 1));
        const Eigen::Vector2d blur(s.motion_blur_px[0], s.motion_blur_px[1]);
        if (velocity.norm() > 15.0) {
            EXPECT_LT((blur - 0.12 * velocity).norm(), 0.1 * blur.norm()) << k;
        }
        prev = cur;
    }
    EXPECT_GT(peak, 20.0);
    EXPECT_GT(peak, 50.0);  // it really is fast
    // Ends where it began.
    EXPECT_LT((truth(t, n).points_px[0] - truth(t, 0).points_px[0]).norm(), 0.5);
}

TEST_F(TrajectoryTest, ExitLeavesTheImageAndComesBack) {
    const Trajectory t = make(TrajectoryKind::exit);
    const std::int64_t n = t.period_frames(kFps);
    int partial = 0, gone = 0;
    std::int64_t last_missing = -1;
    for (std::int64_t k = 0; k < n; ++k) {
        const int v = visible(truth(t, k));
        if (v < 5) last_missing = k;
        if (v > 0 && v < 5) ++partial;
        if (v == 0) ++gone;
    }
    EXPECT_EQ(visible(truth(t, 0)), 5);
    EXPECT_GT(partial, 0);
    EXPECT_GT(gone, 10);
    ASSERT_GT(last_missing, 0);
    EXPECT_LT(last_missing, n - 1);
    for (std::int64_t k = last_missing + 1; k < n; ++k) EXPECT_EQ(visible(truth(t, k)), 5) << k;
}

TEST_F(TrajectoryTest, OccluderCoversRingsForAWhileAndLeaves) {
    const Trajectory t = make(TrajectoryKind::occluder);
    const std::int64_t n = t.period_frames(kFps);
    int four = 0, fewer = 0;
    for (std::int64_t k = 0; k < n; ++k) {
        const RenderTruth tr = truth(t, k);
        const int v = visible(tr);
        if (v == 4) {
            ++four;
            if (!tr.visible[4]) {
                EXPECT_TRUE(tr.visible[0] && tr.visible[1]);
            }
        }
        if (v < 4) ++fewer;
    }
    EXPECT_GT(four, 30);  // the stop over P5 (0.8 s) and the passes
    EXPECT_GT(fewer, 0);  // the bar over the two rings of a short side
    EXPECT_EQ(visible(truth(t, 0)), 5);
    EXPECT_EQ(visible(truth(t, n - 1)), 5);
    // Drawn: the bar is dark where it stops (over P5).
    const std::int64_t k = static_cast<std::int64_t>(1.6 * kFps);
    const SceneParams s = t.scene(k, kFps);
    ASSERT_TRUE(s.occluder.active());
    EXPECT_FALSE(truth(t, k).visible[4]);
    Image img(config.camera.width, config.camera.height);
    renderer.render(s, img.mutable_view());
    const RenderTruth tr = truth(t, k);
    const int u = static_cast<int>(std::lround(tr.points_px[4].x())),
              v = static_cast<int>(std::lround(tr.points_px[4].y()));
    EXPECT_LT(img.at(u, v), 60);  // the hole of P5 is white when uncovered
}

TEST_F(TrajectoryTest, TourVisitsEveryMotion) {
    const Trajectory t = make(TrajectoryKind::tour);
    const std::int64_t n = t.period_frames(kFps);
    EXPECT_GT(n, 15 * 60);
    bool exit_seen = false, occluded_seen = false, fast_seen = false;
    RenderTruth prev = truth(t, 0);
    for (std::int64_t k = 1; k < n; k += 1) {
        const RenderTruth cur = truth(t, k);
        const SceneParams s = t.scene(k, kFps);
        if (visible(cur) == 0) exit_seen = true;
        if (s.occluder.active() && visible(cur) == 4) occluded_seen = true;
        if ((cur.points_px[0] - prev.points_px[0]).norm() > 40.0 && visible(cur) == 5) fast_seen = true;
        prev = cur;
    }
    EXPECT_TRUE(exit_seen);
    EXPECT_TRUE(occluded_seen);
    EXPECT_TRUE(fast_seen);
}

// The truth is the rendered image's: the detector agrees with it.
TEST_F(TrajectoryTest, TruthMatchesTheRenderedImage) {
    Detector detector(config.camera, config.target, config.detector);
    Image img(config.camera.width, config.camera.height);
    const Trajectory tour = make(TrajectoryKind::tour);
    // Approach half way, at the goal, home, sweeping (slow and fast), before the exit.
    int checked = 0;
    for (std::int64_t k : {150, 280, 400, 541, 560, 780}) {
        const SceneParams s = tour.scene(k, kFps);
        const RenderTruth t = renderer.render(s, img.mutable_view());
        ASSERT_EQ(visible(t), 5) << k;
        const Detection& d = detector.detect(img.view());
        ASSERT_TRUE(d.found) << "frame " << k << ": " << d.reason;
        EXPECT_LT((d.pose.T_camera_target.translation() - t.T_camera_target.translation()).norm(), 1.0) << k;
        EXPECT_LT(rotation_angle_between(d.pose.T_camera_target.linear(), t.T_camera_target.linear()),
                  1.0 * 3.14159265 / 180.0)
            << k;
        ++checked;
    }
    EXPECT_EQ(checked, 6);
}

// ---- Synthetic source ----

struct SyntheticFixture : ::testing::Test {
    Config config = test::config_without_time_budget();
    SyntheticFixture() {
        // A small camera keeps the per-grab render quick.
        config.camera.width = 160;
        config.camera.height = 120;
        config.camera.fx = config.camera.fy = 145.0;
        config.camera.cx = 79.5;
        config.camera.cy = 59.5;
    }
    SyntheticSourceOptions options(TrajectoryKind kind, bool live, bool paced, std::int64_t frames) const {
        SyntheticSourceOptions o;
        o.trajectory = kind;
        o.scene.supersample = 2;
        o.live = live;
        o.paced = paced;
        o.frames = frames;
        o.buffers = 3;
        return o;
    }
};

using SyntheticSourceTest = SyntheticFixture;

TEST_F(SyntheticSourceTest, ReplayYieldsEveryFrameWithItsTruthThenEnd) {
    SyntheticSource src(config.camera, config.target, options(TrajectoryKind::exit, false, false, 12));
    EXPECT_FALSE(src.live());
    ASSERT_TRUE(src.start().ok());
    SyntheticRenderer renderer(config.camera, config.target);
    Trajectory t(TrajectoryKind::exit, config.camera, config.target, src.trajectory().options());
    Image expected(160, 120);
    for (int k = 0; k < 12; ++k) {
        CapturedFrame f;
        auto r = src.grab(f, 100);
        ASSERT_TRUE(r.ok());
        ASSERT_EQ(r.value(), GrabStatus::kFrame);
        EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(k));
        EXPECT_EQ(f.dropped_before, 0u);
        const auto truth = src.truth(f);
        ASSERT_TRUE(truth.has_value());
        const RenderTruth rt = renderer.render(t.scene(k, 60.0), expected.mutable_view());
        EXPECT_TRUE(truth->T_camera_target.isApprox(rt.T_camera_target, 1e-12));
        EXPECT_EQ(truth->rings_visible, 5);
        EXPECT_EQ(std::memcmp(f.luma.data, expected.data(), 160 * 120), 0) << k;
        src.release(f);
    }
    CapturedFrame f;
    EXPECT_EQ(src.grab(f, 100).value(), GrabStatus::kEnd);
}

TEST_F(SyntheticSourceTest, LiveSourceDropsFramesNobodyTookAndCountsThem) {
    auto o = options(TrajectoryKind::still, true, true, 0);
    o.fps = 1000.0;  // 1 ms per frame: a 15 ms pause must lose some
    SyntheticSource src(config.camera, config.target, o);
    EXPECT_TRUE(src.live());
    ASSERT_TRUE(src.start().ok());
    std::uint64_t last = 0;
    std::uint64_t dropped = 0;
    for (int i = 0; i < 5; ++i) {
        CapturedFrame f;
        GrabStatus st;
        do st = src.grab(f, 100).value();
        while (st == GrabStatus::kTimeout);
        ASSERT_EQ(st, GrabStatus::kFrame);
        if (i > 0) {
            EXPECT_EQ(f.sequence, last + f.dropped_before + 1);
        }  // every gap is counted
        last = f.sequence;
        dropped += f.dropped_before;
        src.release(f);
        ::usleep(15000);
    }
    EXPECT_GT(dropped, 0u);
    EXPECT_EQ(dropped, src.dropped_total());
}

TEST_F(SyntheticSourceTest, PrerenderedFramesLoopAndStarveLikeAPool) {
    SyntheticSource src(config.camera, config.target, options(TrajectoryKind::sweep, false, false, 7));
    ASSERT_TRUE(src.prerender(3).ok());
    EXPECT_EQ(src.prerendered(), 3);
    ASSERT_TRUE(src.start().ok());
    std::vector<CapturedFrame> held(3);
    for (int k = 0; k < 3; ++k) ASSERT_EQ(src.grab(held[k], 10).value(), GrabStatus::kFrame);
    CapturedFrame extra;
    EXPECT_EQ(src.grab(extra, 10).value(), GrabStatus::kStarved);
    const auto t1 = src.truth(held[1]);
    ASSERT_TRUE(t1.has_value());
    for (auto& f : held) src.release(f);
    std::vector<const std::uint8_t*> pixels;
    for (int k = 3; k < 7; ++k) {
        CapturedFrame f;
        ASSERT_EQ(src.grab(f, 10).value(), GrabStatus::kFrame);
        EXPECT_EQ(f.sequence, static_cast<std::uint64_t>(k));
        pixels.push_back(f.luma.data);
        if (k == 4) {
            EXPECT_TRUE(src.truth(f)->T_camera_target.isApprox(t1->T_camera_target, 0.0));
        }
        src.release(f);
    }
    EXPECT_EQ(pixels[0], held[0].luma.data);  // frame 3 shows prerendered frame 0
    EXPECT_EQ(pixels[1], held[1].luma.data);
    EXPECT_EQ(src.grab(extra, 10).value(), GrabStatus::kEnd);
}

TEST_F(SyntheticSourceTest, SteadyStateGrabAndReleaseAllocateNothing) {
    // Prerendered (the bench's mode) and rendered per grab.
    for (const int prerender : {4, 0}) {
        SyntheticSource src(config.camera, config.target, options(TrajectoryKind::tour, false, false, 0));
        if (prerender > 0) {
            ASSERT_TRUE(src.prerender(prerender).ok());
        }
        ASSERT_TRUE(src.start().ok());
        CapturedFrame f;
        ASSERT_EQ(src.grab(f, 10).value(), GrabStatus::kFrame);
        src.release(f);
        testing::AllocationCounter counter;
        for (int i = 0; i < 20; ++i) {
            ASSERT_EQ(src.grab(f, 10).value(), GrabStatus::kFrame);
            src.release(f);
        }
        EXPECT_EQ(counter.count(), 0) << "prerender " << prerender;
    }
}

// ---- Reopening ----

// A scripted source: grab fails at `fail_at`, then start() fails `start_failures` times.
class FlakySource final : public Source {
public:
    int fail_at = 3;
    int start_failures = 2;
    int starts = 0, stops = 0, held = 0, released_while_stopped = 0;
    bool running = false;
    std::uint64_t seq = 0;
    std::uint8_t pixel = 0;

    Result<void> start() override {
        ++starts;
        if (starts > 1 && start_failures-- > 0) return make_error("camera /dev/fake: no such device");
        running = true;
        seq = 0;
        return {};
    }
    void stop() override {
        EXPECT_EQ(held, 0) << "stopped with frames held";
        ++stops;
        running = false;
    }
    Result<GrabStatus> grab(CapturedFrame& out, int) override {
        if (!running) return make_error("not running");
        if (starts == 1 && static_cast<int>(seq) == fail_at)
            return make_error("camera /dev/fake vanished: VIDIOC_DQBUF: No such device");
        out.luma = ImageView{&pixel, 1, 1, 1};
        out.sequence = seq++;
        out.buffer_index = 0;
        ++held;
        return GrabStatus::kFrame;
    }
    void release(const CapturedFrame&) override {
        if (!running) ++released_while_stopped;
        --held;
    }
    int buffer_count() const override { return 4; }
    int width() const override { return 1; }
    int height() const override { return 1; }
    bool live() const override { return true; }
    std::string describe() const override { return "camera /dev/fake"; }
};

TEST(ReopeningSourceTest, AVanishedSourceIsDrainedStoppedAndReopenedWithBackoff) {
    auto flaky = std::make_unique<FlakySource>();
    FlakySource* inner = flaky.get();
    ReopeningSource src(std::move(flaky), ReopenOptions{1, 4, 0});
    ASSERT_TRUE(src.start().ok());
    std::deque<CapturedFrame> pipeline;  // frames the "pipeline" still holds
    std::vector<std::uint64_t> sequences;
    int timeouts = 0;
    for (int i = 0; i < 400 && sequences.size() < 8; ++i) {
        CapturedFrame f;
        auto r = src.grab(f, 5);
        ASSERT_TRUE(r.ok()) << "the wrapper must not pass errors on: " << r.message();
        if (r.value() == GrabStatus::kFrame) {
            sequences.push_back(f.sequence);
            pipeline.push_back(f);
        } else {
            ++timeouts;
        }
        // The pipeline hands frames back one grab late, so two are held when the camera goes.
        while (pipeline.size() > 2 || (r.value() != GrabStatus::kFrame && !pipeline.empty())) {
            src.release(pipeline.front());
            pipeline.pop_front();
        }
    }
    for (auto& f : pipeline) src.release(f);
    ASSERT_EQ(sequences.size(), 8u);
    for (std::size_t i = 0; i < sequences.size(); ++i) EXPECT_EQ(sequences[i], i);  // continuous across the reopen
    EXPECT_EQ(src.reconnects(), 1);
    EXPECT_TRUE(src.connected());
    EXPECT_EQ(inner->starts, 4);  // the first, two failures, the success
    EXPECT_EQ(inner->stops, 1);
    EXPECT_EQ(inner->released_while_stopped, 0);
    EXPECT_GE(timeouts, 3);
}

TEST(ReopeningSourceTest, AFailedFirstStartIsReturned) {
    auto flaky = std::make_unique<FlakySource>();
    flaky->starts = 1;  // the next start() is a "retry" and fails
    ReopeningSource src(std::move(flaky), ReopenOptions{});
    auto r = src.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("/dev/fake"), std::string::npos);
    CapturedFrame f;
    EXPECT_FALSE(src.grab(f, 1).ok());
}

// ---- V4L2 ----

TEST(V4l2SourceTest, MissingDeviceIsAnErrorNamingIt) {
    V4l2SourceOptions o;
    o.device = "/dev/nonexistent";
    V4l2Source src(o);
    auto r = src.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("/dev/nonexistent"), std::string::npos) << r.message();
    EXPECT_NE(r.message().find("no such device"), std::string::npos) << r.message();
    src.stop();  // harmless when never started
    CapturedFrame f;
    EXPECT_FALSE(src.grab(f, 1).ok());
}

TEST(V4l2SourceTest, ARegularFileOrANonVideoDeviceIsAClearError) {
    TempDir dir;
    const std::string path = dir.file("video0");
    { std::ofstream(path) << "not a camera"; }
    V4l2SourceOptions o;
    o.device = path;
    V4l2Source file_src(o);
    auto r = file_src.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find(path), std::string::npos) << r.message();
    EXPECT_NE(r.message().find("regular file"), std::string::npos) << r.message();

    o.device = "/dev/null";  // a character device, but not V4L2
    V4l2Source null_src(o);
    r = null_src.start();
    ASSERT_FALSE(r.ok());
    EXPECT_NE(r.message().find("/dev/null"), std::string::npos) << r.message();
    EXPECT_NE(r.message().find("not a V4L2 device"), std::string::npos) << r.message();
}

TEST(V4l2SourceTest, GrabsTenFramesFromARealCameraWhereThereIsOne) {
    std::vector<std::string> tried;
    for (int n = 0; n < 64; ++n) {
        const std::string dev = "/dev/video" + std::to_string(n);
        struct stat st {};
        if (::stat(dev.c_str(), &st) != 0) continue;
        for (const auto& [w, h] : {std::pair{640, 480}, std::pair{320, 240}, std::pair{1280, 720}}) {
            V4l2SourceOptions o;
            o.device = dev;
            o.width = w;
            o.height = h;
            o.fps = 30;
            V4l2Source src(o);
            auto r = src.start();
            if (!r) {
                tried.push_back(r.message());
                continue;
            }
            std::uint64_t last_seq = 0;
            std::int64_t last_ns = 0;
            for (int i = 0; i < 10; ++i) {
                CapturedFrame f;
                auto g = src.grab(f, 2000);
                ASSERT_TRUE(g.ok()) << g.message();
                ASSERT_EQ(g.value(), GrabStatus::kFrame) << src.describe() << " gave no frame in 2 s";
                EXPECT_EQ(f.luma.width, w);
                EXPECT_EQ(f.luma.height, h);
                EXPECT_GE(f.luma.stride, w);
                EXPECT_GT(f.times.capture_ns, 0);
                if (i > 0) {
                    EXPECT_GT(f.sequence, last_seq);
                    EXPECT_GE(f.times.capture_ns, last_ns);
                }
                last_seq = f.sequence;
                last_ns = f.times.capture_ns;
                volatile std::uint8_t sink = f.luma.at(w - 1, h - 1);  // the whole frame is mapped
                (void)sink;
                src.release(f);
            }
            src.stop();
            return;
        }
    }
    std::string why = tried.empty() ? "no /dev/video* device" : "no usable capture device:";
    for (const auto& t : tried) why += "\n  " + t;
    GTEST_SKIP() << why;
}

// ---- Factory and config ----

TEST(MakeSourceTest, PicksTheSourceTheConfigNames) {
    Config c = test::config_without_time_budget();
    c.source.kind = SourceParams::Kind::synthetic;
    c.source.trajectory = "still";
    auto s = make_source(c);
    ASSERT_TRUE(s.ok()) << s.message();
    EXPECT_NE(dynamic_cast<SyntheticSource*>(s.value().get()), nullptr);
    EXPECT_NE(s.value()->describe().find("still"), std::string::npos);

    c.source.kind = SourceParams::Kind::v4l2;
    c.source.device = "/dev/nonexistent";
    s = make_source(c);
    ASSERT_TRUE(s.ok());
    auto* reopening = dynamic_cast<ReopeningSource*>(s.value().get());
    ASSERT_NE(reopening, nullptr);
    EXPECT_NE(dynamic_cast<V4l2Source*>(&reopening->inner()), nullptr);
    auto started = s.value()->start();
    ASSERT_FALSE(started.ok());
    EXPECT_NE(started.message().find("/dev/nonexistent"), std::string::npos);

    c.source.kind = SourceParams::Kind::y4m;
    c.source.path = "";
    s = make_source(c);
    ASSERT_FALSE(s.ok());
    EXPECT_NE(s.message().find("source.path"), std::string::npos);
    c.source.path = "x.y4m";
    s = make_source(c);
    ASSERT_TRUE(s.ok());
    EXPECT_NE(dynamic_cast<Y4mSource*>(s.value().get()), nullptr);
    c.source.kind = SourceParams::Kind::pgm_dir;
    s = make_source(c);
    ASSERT_TRUE(s.ok());
    EXPECT_NE(dynamic_cast<PgmDirectorySource*>(s.value().get()), nullptr);
}

TEST(SourceConfigTest, KeysAreReadAndBadValuesNamed) {
    auto c = parse_config(
        "[source]\nkind = \"v4l2\"\npixel_format = \"YUYV\"\nreopen_min_ms = 50\nreopen_max_ms = 800\n"
        "stall_ms = 0\nlive = false\nframes = 300\nprerender = 30\nexposure_ms = 4.0\nnoise_sigma = 2.5\n"
        "seed = 9\ntrajectory = \"sweep\"\n",
        "t.toml");
    ASSERT_TRUE(c.ok()) << c.message();
    EXPECT_EQ(c->source.kind, SourceParams::Kind::v4l2);
    EXPECT_EQ(c->source.pixel_format, "YUYV");
    EXPECT_EQ(c->source.reopen_min_ms, 50);
    EXPECT_EQ(c->source.reopen_max_ms, 800);
    EXPECT_EQ(c->source.stall_ms, 0);
    EXPECT_FALSE(c->source.live);
    EXPECT_EQ(c->source.frames, 300);
    EXPECT_EQ(c->source.prerender, 30);
    EXPECT_DOUBLE_EQ(c->source.exposure_ms, 4.0);
    EXPECT_DOUBLE_EQ(c->source.noise_sigma, 2.5);
    EXPECT_EQ(c->source.seed, 9u);
    EXPECT_EQ(c->source.trajectory, "sweep");

    auto bad = parse_config("[source]\n\ntrajectory = \"orbit\"\n", "t.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("t.toml:3"), std::string::npos) << bad.message();
    EXPECT_NE(bad.message().find("source.trajectory"), std::string::npos) << bad.message();
    bad = parse_config("[source]\npixel_format = \"RGB3\"\n", "t.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("source.pixel_format"), std::string::npos) << bad.message();
    bad = parse_config("[source]\nreopen_min_ms = 500\nreopen_max_ms = 100\n", "t.toml");
    ASSERT_FALSE(bad.ok());
    EXPECT_NE(bad.message().find("reopen_max_ms"), std::string::npos) << bad.message();
}

}  // namespace
}  // namespace teleaid
