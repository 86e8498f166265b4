// The ACQUIRE/TRACK state machine on rendered sequences with known truth.
#include <gtest/gtest.h>

#include <cmath>

#include "support/allocation_counter.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/track/tracker.hpp"

namespace teleaid {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr std::int64_t kFrameNs = 16'666'667;  // 60 fps

Transform pose(double x, double y, double z, double pitch_deg, double yaw_deg, double roll_deg) {
    return make_transform(rotation_from_pitch_yaw_roll({pitch_deg * kDeg, yaw_deg * kDeg, roll_deg * kDeg}),
                          Eigen::Vector3d(x, y, z));
}

struct TrackerTest : ::testing::Test {
    Config config = default_config();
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
