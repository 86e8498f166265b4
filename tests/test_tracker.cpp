// The ACQUIRE/TRACK state machine on rendered sequences with known truth.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "support/allocation_counter.hpp"
#include "support/test_config.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/track/tracker.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr std::int64_t kFrameNs = 16'666'667;  // 60 fps

Transform pose(double x, double y, double z, double pitch_deg, double yaw_deg, double roll_deg) {
    return make_transform(rotation_from_pitch_yaw_roll({pitch_deg * kDeg, yaw_deg * kDeg, roll_deg * kDeg}),
                          Eigen::Vector3d(x, y, z));
}

struct TrackerTest : ::testing::Test {
    Config config = test::config_without_time_budget();
    SyntheticRenderer renderer{config.camera, config.target};
    Tracker tracker{config.camera, config.target, config.detector, config.tracker};
    Image image{config.camera.width, config.camera.height};
    std::int64_t t_ns = 1'000'000'000;

    // Renders `s` and runs the tracker on it, one frame later than the last.
    std::pair<RenderTruth, const TrackResult*> step(const SceneParams& s) {
        const RenderTruth truth = renderer.render(s, image.mutable_view());
        t_ns += kFrameNs;
        return {truth, &tracker.process(image.view(), t_ns)};
    }
};

bool pose_close(const Transform& a, const Transform& b, double mm, double deg) {
    return (a.translation() - b.translation()).norm() < mm &&
           rotation_angle_between(a.linear(), b.linear()) < deg * kDeg;
}

TEST_F(TrackerTest, AcquiresThenTracksThenStopsWhenSwitchedOff) {
    SceneParams s;
    s.T_camera_target = pose(0, 0, 450, 10, -15, 5);
    auto [t1, r1] = step(s);
    EXPECT_EQ(r1->state, TrackerState::kAcquire);
    ASSERT_TRUE(r1->found) << r1->reason;
    EXPECT_EQ(tracker.state(), TrackerState::kTrack);
    auto [t2, r2] = step(s);
    EXPECT_EQ(r2->state, TrackerState::kTrack);
    ASSERT_TRUE(r2->found) << r2->reason;
    EXPECT_FALSE(r2->degraded);
    EXPECT_EQ(r2->points_valid, 0x1f);
    for (int i = 0; i < kTargetPoints; ++i) EXPECT_LT((r2->points_px[i] - t2.points_px[i]).norm(), 0.1);
    EXPECT_TRUE(pose_close(r2->T_camera_target, t2.T_camera_target, 0.5, 0.2));

    tracker.set_enabled(false);
    auto [t3, r3] = step(s);
    EXPECT_EQ(r3->state, TrackerState::kNotTracking);
    EXPECT_FALSE(r3->found);
    tracker.set_enabled(true);
    auto [t4, r4] = step(s);
    EXPECT_EQ(r4->state, TrackerState::kAcquire);
    EXPECT_TRUE(r4->found);
    EXPECT_EQ(tracker.counters().acquires, 2u);
}

TEST_F(TrackerTest, FollowsFastBlurredMotionWithoutReacquiring) {
    // Sideways sweep with acceleration up to ~45 px per frame and matching motion blur.
    const int frames = 40;
    int wrong = 0, found = 0;
    double prev_u = 0.0;
    for (int k = 0; k < frames; ++k) {
        const double phase = std::sin(2.0 * 3.14159265 * k / frames);
        SceneParams s;
        const double x = 90.0 * phase;
        s.T_camera_target = pose(x, 10.0 * phase, 520, 20 * phase, -10, 15);
        const double dx_mm = 90.0 * (std::sin(2.0 * 3.14159265 * (k + 1) / frames) - phase);
        s.motion_blur_px[0] = 0.5 * dx_mm * config.camera.fx / 520.0;
        s.noise_sigma = 2.0;
        s.seed = static_cast<std::uint64_t>(k + 1);
        auto [truth, r] = step(s);
        if (k > 0) {
            EXPECT_LT(std::abs(truth.points_px[0].x() - prev_u), 60.0);
        }
        prev_u = truth.points_px[0].x();
        if (!r->found) continue;
        ++found;
        if (!pose_close(r->T_camera_target, truth.T_camera_target, 5.0, 1.0)) ++wrong;
    }
    EXPECT_EQ(wrong, 0);
    EXPECT_EQ(found, frames);
    EXPECT_EQ(tracker.counters().acquires, 1u) << "tracking was lost and the image searched again";
}

TEST_F(TrackerTest, GoesOnDegradedWithFourThenRecoversTheFifth) {
    SceneParams s;
    s.T_camera_target = pose(5, -5, 480, -15, 20, -30);
    ASSERT_TRUE(step(s).second->found);
    s.ring_present[2] = false;  // P3 covered
    for (int k = 0; k < 5; ++k) {
        auto [truth, r] = step(s);
        ASSERT_TRUE(r->found) << r->reason;
        EXPECT_TRUE(r->degraded);
        EXPECT_EQ(r->points_valid, 0x1f & ~(1 << 2));
        EXPECT_EQ(r->state, TrackerState::kTrack);
        EXPECT_TRUE(pose_close(r->T_camera_target, truth.T_camera_target, 5.0, 1.0));
    }
    s.ring_present[2] = true;
    auto [truth, r] = step(s);
    ASSERT_TRUE(r->found);
    EXPECT_FALSE(r->degraded);
    EXPECT_EQ(r->points_valid, 0x1f);
    EXPECT_EQ(tracker.counters().acquires, 1u);
}

TEST_F(TrackerTest, LosesTheTargetLeavingTheImageAndReacquiresOnTheFirstWholeFrame) {
    // Slides right out of the image and back; every frame where all five rings are visible must
    // have a pose, and none where they are not may have a wrong one.
    int missed_visible = 0, wrong = 0;
    bool was_lost = false;
    for (int k = 0; k <= 60; ++k) {
        const double x = k <= 30 ? 12.0 * k : 12.0 * (60 - k);
        SceneParams s;
        s.T_camera_target = pose(x, 0, 600, 0, 10, 0);
        auto [truth, r] = step(s);
        const bool visible = truth.target_present;
        if (!visible) was_lost = true;
        if (visible && !r->found) ++missed_visible;
        if (r->found && !pose_close(r->T_camera_target, truth.T_camera_target, 5.0, 1.0)) ++wrong;
        if (!visible && !r->found) {
            EXPECT_GT(r->lost_since_ns, 0);
        }
    }
    EXPECT_TRUE(was_lost) << "the sequence should leave the image";
    EXPECT_EQ(missed_visible, 0);
    EXPECT_EQ(wrong, 0);
    EXPECT_GE(tracker.counters().losses, 1u);
}

TEST_F(TrackerTest, ProfileTrackingIsUsedOnSmoothMotionAndIsAsAccurateAsTheWindowSearch) {
    // The same slow drift through both TRACK paths: refining from the last ray profile
    // (the default) and searching every window (profile_tracking = false).
    TrackerParams windows_only = config.tracker;
    windows_only.profile_tracking = false;
    Tracker by_window(config.camera, config.target, config.detector, windows_only);
    double worst_profile = 0.0, worst_window = 0.0;
    for (int k = 0; k < 30; ++k) {
        SceneParams s;
        s.T_camera_target = pose(-40.0 + 3.0 * k, 10.0 - 0.5 * k, 500 - 2.0 * k, 10 + 0.3 * k, -20 + 0.5 * k, 5);
        s.noise_sigma = 2.0;
        s.seed = static_cast<std::uint64_t>(k + 7);
        auto [truth, r] = step(s);
        const TrackResult& w = by_window.process(image.view(), t_ns);
        ASSERT_TRUE(r->found && w.found) << r->reason << " / " << w.reason;
        if (k == 0) continue;
        for (int i = 0; i < kTargetPoints; ++i) {
            worst_profile = std::max(worst_profile, (r->points_px[i] - truth.points_px[i]).norm());
            worst_window = std::max(worst_window, (w.points_px[i] - truth.points_px[i]).norm());
        }
    }
    const auto& c = tracker.counters();
    EXPECT_EQ(c.acquires, 1u);
    EXPECT_GE(c.points_from_profile, 29u * kTargetPoints) << "from the window: " << c.points_from_window;
    EXPECT_EQ(by_window.counters().points_from_profile, 0u);
    EXPECT_LT(worst_profile, 0.15);
    EXPECT_LT(worst_profile, worst_window + 0.05) << "window search worst " << worst_window;
}

TEST_F(TrackerTest, WarmStartedFramesCarryTheAmbiguityOfThePoseTheyDescendFrom) {
    SceneParams s;
    s.T_camera_target = pose(10, -5, 480, 25, -20, 10);
    s.noise_sigma = 1.0;
    auto [t1, r1] = step(s);
    ASSERT_TRUE(r1->found) << r1->reason;
    ASSERT_EQ(r1->state, TrackerState::kAcquire);
    const double acquired = r1->ambiguity_ratio;
    EXPECT_GT(acquired, 1.0);
    // The acquisition's value is the detector's on that frame.
    Detector detector(config.camera, config.target, config.detector);
    renderer.render(s, image.mutable_view());
    const Detection& d = detector.detect(image.view());
    ASSERT_TRUE(d.found);
    EXPECT_DOUBLE_EQ(acquired, d.pose.ambiguity_ratio());
    // Small steady motion: every frame is warm-started (no second minimum computed); each carries
    // the acquisition's ratio instead of 0 ("most ambiguous").
    for (int k = 1; k <= 5; ++k) {
        s.T_camera_target = pose(10 + 0.4 * k, -5, 480 - 0.5 * k, 25, -20, 10);
        s.seed = static_cast<std::uint64_t>(k + 1);
        auto [t, r] = step(s);
        ASSERT_TRUE(r->found) << r->reason;
        ASSERT_EQ(r->state, TrackerState::kTrack);
        EXPECT_DOUBLE_EQ(r->ambiguity_ratio, acquired) << "frame " << k;
    }
}

TEST(CccExtractorTrack, FollowsAShiftAndRefusesAProfileThatIsNotThere) {
    const Config config = test::config_without_time_budget();
    SyntheticRenderer renderer(config.camera, config.target);
    Image image(config.camera.width, config.camera.height);
    SceneParams s;
    s.T_camera_target = pose(0, 0, 450, 25, -15, 10);
    renderer.render(s, image.mutable_view());
    Detector detector(config.camera, config.target, config.detector);
    const Detection d = detector.detect(image.view());
    ASSERT_TRUE(d.found) << d.reason;
    const Ccc before = d.cccs[0];
    ASSERT_GT(before.profile.rays, 0);

    // Move the target by a few pixels and refine P1 from its old profile moved by a rough guess.
    s.T_camera_target.translation() += Eigen::Vector3d(4.0, -3.0, 0.0);
    const RenderTruth truth = renderer.render(s, image.mutable_view());
    CccExtractor extractor;
    CccParams params = config.detector.ccc;
    params.rays = config.tracker.rays;
    extractor.configure(params);
    const Eigen::Vector2d actual_shift = truth.points_px[0] - before.centre_px;
    Ccc after;
    ASSERT_TRUE(extractor.track(image.view(), before.profile, actual_shift + Eigen::Vector2d(1.5, -1.0), 3.0,
                                config.camera, config.target, after));
    EXPECT_LT((after.centre_px - truth.points_px[0]).norm(), 0.1);
    EXPECT_TRUE(after.concentric);
    EXPECT_EQ(after.profile.rays, params.rays);

    // A profile moved onto the white card (no ring there) is refused, not measured.
    Ccc nowhere;
    EXPECT_FALSE(extractor.track(image.view(), before.profile, Eigen::Vector2d(0.0, 60.0), 3.0, config.camera,
                                 config.target, nowhere));
}

TEST_F(TrackerTest, TrackingStepAllocatesNothing) {
    SceneParams s;
    s.T_camera_target = pose(0, 0, 500, 0, 0, 0);
    renderer.render(s, image.mutable_view());
    ASSERT_TRUE(tracker.process(image.view(), t_ns += kFrameNs).found);
    ASSERT_TRUE(tracker.process(image.view(), t_ns += kFrameNs).found);
    testing::AllocationCounter counter;
    for (int k = 0; k < 10; ++k) tracker.process(image.view(), t_ns += kFrameNs);
    EXPECT_EQ(counter.count(), 0);
}

}  // namespace
}  // namespace teleaid
