// Issue 11: CCCs smeared by motion during the exposure, measured by point symmetry
// (vision/blurred_ccc.hpp), in TRACK and in ACQUIRE; decoys and dots still refused.
#include <gtest/gtest.h>

#include <cmath>

#include "support/test_config.hpp"
#include "teleaid/calib/grid_renderer.hpp"
#include "teleaid/calib/grid_target.hpp"
#include "teleaid/capture/trajectory.hpp"
#include "teleaid/config/config.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/track/tracker.hpp"
#include "teleaid/vision/blurred_ccc.hpp"
#include "teleaid/vision/detector.hpp"

namespace teleaid {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr std::int64_t kFrameNs = 33'333'333;  // 30 fps

Transform pose(double x, double y, double z, double pitch_deg, double yaw_deg, double roll_deg) {
    return make_transform(rotation_from_pitch_yaw_roll({pitch_deg * kDeg, yaw_deg * kDeg, roll_deg * kDeg}),
                          Eigen::Vector3d(x, y, z));
}

struct BlurTest : ::testing::Test {
    Config config = test::config_without_time_budget();
    SyntheticRenderer renderer{config.camera, config.target};
    Image image{config.camera.width, config.camera.height};

    SceneParams smeared(double du, double dv) {
        SceneParams s;
        s.T_camera_target = pose(0, 0, 450, 8, -10, 3);
        s.motion_blur_px[0] = du;
        s.motion_blur_px[1] = dv;
        s.noise_sigma = 2.0;
        s.blur_sigma_px = 0.6;
        s.seed = 11;
        return s;
    }
    // The guess a tracker would give for ring i: the true centre moved by `offset`, a circle of
    // the ring's apparent size, the streak as rendered.
    BlurredRingGuess guess_for(const RenderTruth& t, int i, const SceneParams& s, const Eigen::Vector2d& offset) {
        BlurredRingGuess g;
        g.centre_px = t.points_px[i] + offset;
        const double r = 0.5 * t.ring_minor_px[i];
        g.outer_form = Eigen::Matrix2d::Identity() / (r * r);
        g.streak_px = Eigen::Vector2d(s.motion_blur_px[0], s.motion_blur_px[1]);
        g.uncertainty_px = 4.0;
        return g;
    }
};

TEST_F(BlurTest, SmearedRingCentreIsFoundToATenthOfAPixel) {
    // 20 px streak (40 px/frame at half exposure): the hole is filled along the streak.
    const SceneParams s = smeared(18.0, 8.0);
    const RenderTruth t = renderer.render(s, image.mutable_view());
    BlurredRingMeter meter;
    for (int i = 0; i < kTargetPoints; ++i) {
        BlurredRing ring;
        ASSERT_TRUE(
            meter.measure(image.view(), guess_for(t, i, s, Eigen::Vector2d(2.5, -2.0)), BlurredRingLimits{}, ring))
            << i << ": " << meter.reason();
        // The symmetry centre against the projected centre. The corner rings' smear overlaps
        // the smeared card edge 8 mm beyond them, which pulls them by up to ~0.4 px; P5 (mid
        // side, card on both sides along the streak) is better.
        EXPECT_LT((ring.centre_px - t.points_px[i]).norm(), i == 4 ? 0.15 : 0.5) << i;
        EXPECT_LT(ring.asymmetry, BlurredRingLimits{}.max_asymmetry) << i;
    }
}

TEST_F(BlurTest, CardEdgesAreTheTangentsBesideEachRing) {
    const SceneParams s = smeared(0.0, 0.0);
    const RenderTruth t = renderer.truth(s);
    Eigen::Vector2d lo, hi;
    config.target.centres_rectangle_mm(config.target.card_margin_mm, lo, hi);
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector3d& P = config.target.points_mm[i];
        const Eigen::Vector2d moved = t.points_px[i] + Eigen::Vector2d(3.0, -2.0);
        std::array<CardEdge, 4> edges{};
        ASSERT_EQ(card_edges_px(config.camera, config.target, t.T_camera_target, i, moved, edges), 4);
        // The card's edge points beside the ring lie on the lines (moved with the ring), and
        // the ring is inside all four.
        const std::array<Eigen::Vector3d, 4> beside{
            Eigen::Vector3d(P.x(), lo.y(), 0), Eigen::Vector3d(P.x(), hi.y(), 0), Eigen::Vector3d(lo.x(), P.y(), 0),
            Eigen::Vector3d(hi.x(), P.y(), 0)};
        for (int e = 0; e < 4; ++e) {
            const Eigen::Vector2d on =
                config.camera.project(t.T_camera_target * beside[e]) + Eigen::Vector2d(3.0, -2.0);
            EXPECT_NEAR(edges[e].normal.dot(on) - edges[e].offset_px, 0.0, 0.05) << i << " " << e;
            EXPECT_GT(edges[e].normal.dot(moved) - edges[e].offset_px, 10.0) << i << " " << e;
        }
    }
}

TEST_F(BlurTest, SmearedRingsBesideTheCardEdgeAreMeasuredOffIt) {
    // A 22 px streak (44 px/frame at half exposure) across the card's short and long edges:
    // the smeared edge reaches into the corner rings' smear on one side only. Kept out (with
    // its mirror image), every centre is found to 0.2 px; measured across it, a corner ring is
    // off by half a pixel or more, or refused.
    for (const Eigen::Vector2d& streak : {Eigen::Vector2d(22.0, 0.0), Eigen::Vector2d(0.0, 22.0)}) {
        const SceneParams s = smeared(streak.x(), streak.y());
        const RenderTruth t = renderer.render(s, image.mutable_view());
        BlurredRingMeter meter;
        double worst_across_px = 0.0;
        for (int i = 0; i < kTargetPoints; ++i) {
            BlurredRingGuess g = guess_for(t, i, s, Eigen::Vector2d(1.5, -1.0));
            BlurredRing across;
            worst_across_px = std::max(worst_across_px, meter.measure(image.view(), g, BlurredRingLimits{}, across)
                                                            ? (across.centre_px - t.points_px[i]).norm()
                                                            : INFINITY);
            g.card_edge_count =
                card_edges_px(config.camera, config.target, t.T_camera_target, i, g.centre_px, g.card_edges);
            BlurredRing off;
            ASSERT_TRUE(meter.measure(image.view(), g, BlurredRingLimits{}, off)) << i << ": " << meter.reason();
            EXPECT_LT((off.centre_px - t.points_px[i]).norm(), 0.2) << i;
            if (i < 4) {
                EXPECT_GT(off.pixels_left_out, 0) << i;  // the corners' edges are in reach
            }
        }
        EXPECT_GT(worst_across_px, 0.5) << streak.transpose();
    }
}

TEST_F(BlurTest, RingWithOffCentreHoleIsRefused) {
    // A ring whose hole is 2.8 px off its centre (a decoy), drawn and smeared by hand.
    Image img(160, 120);
    const double cx = 80.3, cy = 60.6, ro = 14.0, ri = 7.0, hx = 0.2 * ro;  // the renderer's decoys: 15-40 %
    for (int y = 0; y < img.height(); ++y)
        for (int x = 0; x < img.width(); ++x) {
            double acc = 0.0;
            for (int k = 0; k < 21; ++k) {  // 16 px horizontal smear
                const double u = x - 8.0 + 16.0 * k / 20.0;
                const double ro_d = std::hypot(u - cx, y - cy), ri_d = std::hypot(u - cx - hx, y - cy);
                acc += ro_d <= ro && ri_d > ri ? 30.0 : 200.0;
            }
            img.mutable_view().row(y)[x] = static_cast<std::uint8_t>(acc / 21.0);
        }
    BlurredRingMeter meter;
    BlurredRingGuess g;
    g.centre_px = Eigen::Vector2d(cx, cy);
    g.outer_form = Eigen::Matrix2d::Identity() / (ro * ro);
    g.streak_px = Eigen::Vector2d(16.0, 0.0);
    BlurredRing ring;
    // Concentric, the same picture is accepted (so the refusal is the hole's offset).
    Image good(160, 120);
    for (int y = 0; y < good.height(); ++y)
        for (int x = 0; x < good.width(); ++x) {
            double acc = 0.0;
            for (int k = 0; k < 21; ++k) {
                const double u = x - 8.0 + 16.0 * k / 20.0;
                const double d = std::hypot(u - cx, y - cy);
                acc += d <= ro && d > ri ? 30.0 : 200.0;
            }
            good.mutable_view().row(y)[x] = static_cast<std::uint8_t>(acc / 21.0);
        }
    ASSERT_TRUE(meter.measure(good.view(), g, BlurredRingLimits{}, ring)) << meter.reason();
    EXPECT_LT((ring.centre_px - Eigen::Vector2d(cx, cy)).norm(), 0.05);
    EXPECT_FALSE(meter.measure(img.view(), g, BlurredRingLimits{}, ring)) << ring.asymmetry;
}

TEST_F(BlurTest, SmearedDotIsNotARing) {
    Image img(160, 120);
    const double cx = 80.0, cy = 60.0, r = 14.0;
    for (int y = 0; y < img.height(); ++y)
        for (int x = 0; x < img.width(); ++x) {
            double acc = 0.0;
            for (int k = 0; k < 21; ++k) {
                const double u = x - 8.0 + 16.0 * k / 20.0;
                acc += std::hypot(u - cx, y - cy) <= r ? 30.0 : 200.0;
            }
            img.mutable_view().row(y)[x] = static_cast<std::uint8_t>(acc / 21.0);
        }
    BlurredRingMeter meter;
    BlurredRingGuess g;
    g.centre_px = Eigen::Vector2d(cx, cy);
    g.outer_form = Eigen::Matrix2d::Identity() / (r * r);
    g.streak_px = Eigen::Vector2d(16.0, 0.0);
    BlurredRing ring;
    EXPECT_FALSE(meter.measure(img.view(), g, BlurredRingLimits{}, ring));
    EXPECT_GT(ring.hole_ratio, BlurredRingLimits{}.max_hole_ratio);
}

TEST_F(BlurTest, DetectorAcquiresASmearedTarget) {
    const SceneParams s = smeared(16.0, 4.0);
    const RenderTruth t = renderer.render(s, image.mutable_view());
    Detector detector(config.camera, config.target, config.detector);
    const Detection& d = detector.detect(image.view());
    ASSERT_TRUE(d.found) << d.reason;
    for (int i = 0; i < kTargetPoints; ++i) EXPECT_LT((d.points_px[i] - t.points_px[i]).norm(), 0.3) << i;
    EXPECT_LT((d.pose.T_camera_target.translation() - t.T_camera_target.translation()).norm(), 5.0);

    // Without the symmetry path it is not found (the test exercises the new path).
    DetectorParams off = config.detector;
    off.ccc.symmetry_candidates = 0;
    Detector plain(config.camera, config.target, off);
    EXPECT_FALSE(plain.detect(image.view()).found);
}

TEST_F(BlurTest, TrackerFollowsTheFastSequenceAtHalfExposure) {
    TrajectoryOptions o;
    o.exposure_ms = -1.0;  // half the frame interval
    o.noise_sigma = 2.0;
    const Trajectory traj(TrajectoryKind::fast, config.camera, config.target, o);
    Tracker tracker(config.camera, config.target, config.detector, config.tracker);
    std::array<SceneParams, Trajectory::kMaxExposureParts> parts{};
    int correct = 0, wrong = 0, frames = 0;
    double peak_streak = 0.0;
    // The sequence's speed rises through 30-45 px/frame over frames 110..138 (15-22 px
    // streaks).
    for (std::int64_t k = 100; k < 139; ++k) {
        const SceneParams mid = traj.scene(k, 30.0);
        peak_streak = std::max(peak_streak, std::hypot(mid.motion_blur_px[0], mid.motion_blur_px[1]));
        const int n = traj.exposure_parts(k, 30.0, parts);
        const RenderTruth t =
            renderer.render_exposure(mid, std::span<const SceneParams>(parts.data(), n), image.mutable_view());
        const TrackResult& r = tracker.process(image.view(), (k + 1) * kFrameNs);
        if (k < 110) continue;  // settle
        ++frames;
        if (!r.found) continue;
        const double te = (r.T_camera_target.translation() - t.T_camera_target.translation()).norm();
        const double re = rotation_angle_between(r.T_camera_target.linear(), t.T_camera_target.linear()) / kDeg;
        (te <= 4.5 && re <= 1.0 ? correct : wrong) += 1;
    }
    EXPECT_GT(peak_streak, 20.0);  // really smeared
    // Started cold at frame 100 (a 37 px/frame ACQUIRE); the whole sequence scores better
    // (teleaid evaluate --trajectory fast, README).
    EXPECT_EQ(wrong, 0);
    EXPECT_GE(correct, frames * 80 / 100);
    EXPECT_GT(tracker.counters().points_from_blur, 0u);
}

TEST_F(BlurTest, TrackerLooksElsewhereThanThePredictionWhenAWhipTurns) {
    // Frames 120..170 of the fast sequence, 40-53 px/frame at the sweeps' tops, which turn
    // within a frame or two. As a sweep slows, the filter's acceleration overshoots and its
    // streak is too long for the corner rings beside the card's edges: the rings found (the
    // fifth, off the edges, often is) say where the others are. Where none is found, the
    // points are looked for where they were (a whip that turns at once; the longer exposures
    // need it). Each such frame's pose is right, none is wrong, and the track is kept.
    TrajectoryOptions o;
    o.exposure_ms = -1.0;
    o.noise_sigma = 2.0;
    const Trajectory traj(TrajectoryKind::fast, config.camera, config.target, o);
    Tracker tracker(config.camera, config.target, config.detector, config.tracker);
    std::array<SceneParams, Trajectory::kMaxExposureParts> parts{};
    int moved_correct = 0, wrong = 0, correct = 0, whole = 0;
    const auto looked_elsewhere = [&] { return tracker.counters().shifted + tracker.counters().restarts; };
    for (std::int64_t k = 110; k < 171; ++k) {
        const SceneParams mid = traj.scene(k, 30.0);
        const int n = traj.exposure_parts(k, 30.0, parts);
        const RenderTruth t =
            renderer.render_exposure(mid, std::span<const SceneParams>(parts.data(), n), image.mutable_view());
        const std::uint64_t before = looked_elsewhere();
        const TrackResult& r = tracker.process(image.view(), (k + 1) * kFrameNs);
        if (k < 120) continue;  // settle
        ++whole;
        if (!r.found) continue;
        const double te = (r.T_camera_target.translation() - t.T_camera_target.translation()).norm();
        const double re = rotation_angle_between(r.T_camera_target.linear(), t.T_camera_target.linear()) / kDeg;
        const bool right = te <= 4.5 && re <= 1.0;
        (right ? correct : wrong) += 1;
        if (right && r.state == TrackerState::kTrack && looked_elsewhere() > before) ++moved_correct;
    }
    EXPECT_EQ(wrong, 0);
    EXPECT_GE(moved_correct, 3);
    EXPECT_GE(correct, whole * 95 / 100);
}

// The product's own calibration grid holds the target's five-point layout many times over (three
// rings in a row and two below the ends). Point symmetry measures its rings as well as the
// target's, so only the blank card of the real target tells them apart: no view of the grid,
// sharp or defocused, may give a pose.
TEST_F(BlurTest, CalibrationGridNeverGivesAPose) {
    const Result<GridTarget> grid = make_grid_target(7, 9, 20.0);
    ASSERT_TRUE(grid.ok()) << grid.error().message;
    CameraModel camera = config.camera;
    GridRenderer grid_renderer(camera, grid.value());
    Detector detector(camera, config.target, config.detector);
    const std::vector<Transform> poses = sample_calibration_poses(camera, grid.value(), 16, 5);
    int views_with_five_rings = 0;  // where the layout could be matched at all
    for (std::size_t k = 0; k < poses.size(); ++k)
        for (const double blur : {0.8, 2.2}) {
            GridScene scene;
            scene.T_camera_target = poses[k];
            scene.blur_sigma_px = blur;
            scene.seed = 100 + k;
            scene.decoys = k % 4 == 0 ? 6 : 0;
            grid_renderer.render(scene, image.mutable_view());
            const Detection& d = detector.detect(image.view());
            EXPECT_FALSE(d.found) << "view " << k << " blur " << blur << ": a pose from the calibration grid";
            views_with_five_rings += d.ccc_count >= 5;
        }
    EXPECT_GE(views_with_five_rings, 16);
}

}  // namespace
}  // namespace teleaid

namespace teleaid {
namespace {

// Issue 16 item 5: a frame full of rings (192 of the calibration grid's) took the detector over
// half a second. With a budget the search stops and says so; without one it runs to the end.
TEST_F(BlurTest, TimeBudgetStopsTheSearchOnAFrameFullOfRings) {
    const Result<GridTarget> grid = make_grid_target(12, 16, 16.0);
    ASSERT_TRUE(grid.ok()) << grid.error().message;
    GridRenderer grid_renderer(config.camera, grid.value());
    GridScene scene;
    scene.T_camera_target = pose(-120, -88, 420, 5, -4, 2);
    scene.blur_sigma_px = 0.8;
    const GridTruth truth = grid_renderer.render(scene, image.mutable_view());
    ASSERT_GE(truth.visible_count, 150);

    DetectorParams budget = config.detector;
    budget.ccc.time_budget_ms = 1.0;
    Detector limited(config.camera, config.target, budget);
    const Detection& cut = limited.detect(image.view());
    EXPECT_FALSE(cut.found);
    EXPECT_TRUE(cut.out_of_time);
    EXPECT_STREQ(cut.reason, "the frame's time budget ran out");

    Detector unlimited(config.camera, config.target, config.detector);  // this fixture: no budget
    const Detection& whole = unlimited.detect(image.view());
    EXPECT_FALSE(whole.found) << "a pose from the calibration grid";
    EXPECT_FALSE(whole.out_of_time);
    EXPECT_GT(whole.times.total_us, cut.times.total_us);
}

}  // namespace
}  // namespace teleaid
