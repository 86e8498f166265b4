// The white card's outline (vision/card_outline.hpp) as the small-target path's pose guess: a far
// target's card, found in the synthetic camera's "small" envelope, gives the rings' places to
// within a pixel or so; the detector then finds targets whose rings rank nowhere among the blobs,
// and a card without all five rings stays a card.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <vector>

#include "teleaid/config/config.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/vision/card_outline.hpp"
#include "teleaid/vision/detector.hpp"
#include "teleaid/vision/planar_pose.hpp"

namespace teleaid {
namespace {

std::array<Eigen::Vector3d, 4> card_corners_mm(const TargetModel& target) {
    Eigen::Vector2d lo, hi;
    target.centres_rectangle_mm(target.card_margin_mm, lo, hi);
    return {Eigen::Vector3d(lo.x(), lo.y(), 0.0), Eigen::Vector3d(hi.x(), lo.y(), 0.0),
            Eigen::Vector3d(hi.x(), hi.y(), 0.0), Eigen::Vector3d(lo.x(), hi.y(), 0.0)};
}

// Where the card's corners are in the image (the truth the quads are measured against).
std::array<Eigen::Vector2d, 4> card_corners_px(const Config& config, const Transform& T_camera_target) {
    const auto card_mm = card_corners_mm(config.target);
    std::array<Eigen::Vector2d, 4> out;
    for (std::size_t k = 0; k < 4; ++k) out[k] = config.camera.project(T_camera_target * card_mm[k]);
    return out;
}

// The small envelope's scenes, each rendered with its card's true corners and the quads found.
struct SmallCardScenes {
    Config config = default_config();
    SceneEnvelope envelope;
    SyntheticRenderer renderer{config.camera, config.target};
    Image image{config.camera.width, config.camera.height};
    CardOutlineScratch scratch;
    bool ok = envelope_from_name("small", config.camera, envelope);
    // The last scene rendered.
    SceneParams scene;
    RenderTruth truth;
    std::array<Eigen::Vector2d, 4> corners_truth{};
    std::array<CardQuad, 4> quads;
    int n_quads = 0;

    // Renders the envelope's scene of `seed` and finds its quads; false where it holds no target.
    bool render(std::uint64_t seed) {
        scene = sample_scene(renderer, envelope, seed);
        truth = renderer.render(scene, image.mutable_view());
        if (!truth.target_present) return false;
        corners_truth = card_corners_px(config, scene.T_camera_target);
        n_quads = find_card_quads(image.view(), config.camera, scene.noise_sigma, CardOutlineLimits{}, scratch, quads);
        return true;
    }
};

// The quad's corner order against the model's: the cyclic shift that puts its corners nearest
// the truth's, and the worst corner's distance then.
double best_shift(const CardQuad& q, const std::array<Eigen::Vector2d, 4>& truth, int& shift) {
    double best = 1e9;
    for (int s = 0; s < 4; ++s) {
        double worst = 0.0;
        for (std::size_t i = 0; i < 4; ++i)
            worst = std::max(worst, (q.corners_px[(i + static_cast<std::size_t>(s)) % 4] - truth[i]).norm());
        if (worst < best) {
            best = worst;
            shift = s;
        }
    }
    return best;
}

}  // namespace

TEST(CardOutline, TheLargestQuadInAnOctagonTakesEveryOtherCorner) {
    std::vector<Eigen::Vector2d> octagon;
    for (int i = 0; i < 8; ++i) {
        const double a = -i * 3.141592653589793 / 4.0;  // clockwise in the image
        octagon.emplace_back(10.0 * std::cos(a), 10.0 * std::sin(a));
    }
    std::array<int, 4> at{};
    ASSERT_TRUE(largest_inscribed_quad(octagon, at));
    // The inscribed square (area 200) and not, say, a kite of adjacent corners.
    const double area = 0.5 * std::abs((octagon[at[2]] - octagon[at[0]]).x() * (octagon[at[3]] - octagon[at[1]]).y() -
                                       (octagon[at[2]] - octagon[at[0]]).y() * (octagon[at[3]] - octagon[at[1]]).x());
    EXPECT_NEAR(area, 200.0, 1e-9);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(at[i + 1] - at[i], 2);
    EXPECT_FALSE(largest_inscribed_quad(std::span(octagon).first(3), at));
}

TEST(CardOutline, AFarCardsOutlinePutsItsRingsWithinAPixelOrTwo) {
    SmallCardScenes s;
    ASSERT_TRUE(s.ok);
    const Config& config = s.config;
    CardPoseScratch pose_scratch;
    const auto card_mm = card_corners_mm(config.target);
    int scenes = 0, found = 0, placed = 0;
    std::vector<double> ring_err;
    for (int i = 0; i < 16; ++i) {
        if (!s.render(9100u + static_cast<std::uint64_t>(i))) continue;
        ++scenes;
        // The quad near the target, its corners in each of the four orders (the detector tries
        // them all; the rings' fit decides), the best placement of the rings.
        double best = 1e9;
        for (int q = 0; q < s.n_quads; ++q) {
            const CardQuad& quad = s.quads[static_cast<std::size_t>(q)];
            int nearest = 0;
            if (best_shift(quad, s.corners_truth, nearest) > 40.0) continue;
            for (int shift = 0; shift < 4; ++shift) {
                std::array<Eigen::Vector2d, 4> corners;
                for (std::size_t k = 0; k < 4; ++k)
                    corners[k] = quad.corners_px[(k + static_cast<std::size_t>(shift)) % 4];
                PlanarPose pose;
                if (!estimate_planar_pose(config.camera, card_mm, corners, PoseParams{}, pose)) continue;
                Transform T = pose.T_camera_target;
                if (!fit_card_pose(config.camera, card_mm, quad, shift, pose_scratch, T)) continue;
                double worst = 0.0;
                for (int k = 0; k < kTargetPoints; ++k)
                    worst = std::max(
                        worst, (config.camera.project(T * config.target.points_mm[k]) - s.truth.points_px[k]).norm());
                best = std::min(best, worst);
            }
        }
        if (best == 1e9) continue;
        ++found;
        ring_err.push_back(best);
        placed += best < 1.5;
    }
    ASSERT_GE(scenes, 14);
    // Measured: a quad near the card in 12 of 16 scenes, the rings' worst placement under 1.5 px
    // in 7 of them (0.4–0.9 px, 1.35 once). The others are cards with a side lost against a
    // background as light as the card, or cut short where the light's ramp dims it.
    EXPECT_GE(found, scenes / 2) << "cards found " << found << " of " << scenes;
    EXPECT_GE(placed, found / 2) << "rings placed within 1.5 px " << placed << " of " << found;
    std::sort(ring_err.begin(), ring_err.end());
    ASSERT_GE(ring_err.size(), 4u);
    EXPECT_LT(ring_err[3], 1.0);  // the best four within a pixel: a guess the joint fit starts from
}

// Under the small envelope's 2–3× light ramp the card's dim end is ragged in the threshold's
// outline, and a side drawn from it may miss the boundary pixels it is fitted to; the grey
// image still shows the edge, and each side is measured there from the outline's corners.
TEST(CardOutline, ACardsDimEndIsMeasuredWhereTheThresholdLeavesItRagged) {
    SmallCardScenes s;
    ASSERT_TRUE(s.ok);
    int scenes = 0, found = 0, all_sides = 0;
    for (int i = 0; i < 48; ++i) {
        if (!s.render(7700u + static_cast<std::uint64_t>(i))) continue;
        ++scenes;
        for (int q = 0; q < s.n_quads; ++q) {
            const CardQuad& quad = s.quads[static_cast<std::size_t>(q)];
            int shift = 0;
            if (best_shift(quad, s.corners_truth, shift) > 4.0) continue;
            ++found;
            all_sides += std::all_of(quad.edge_ideal_px.begin(), quad.edge_ideal_px.end(),
                                     [](const auto& crossings) { return crossings.size() >= 4; });
            break;
        }
    }
    ASSERT_GE(scenes, 40);
    // Measured: 22 of 48 cards with every corner within 4 px, 20 of them with all four sides
    // measured. With a side refused where the outline's boundary pixels missed it: 17 and 15.
    EXPECT_GE(found, 20) << "cards within 4 px " << found << " of " << scenes;
    EXPECT_GE(all_sides, 18) << "cards with all four sides measured " << all_sides;
}

TEST(CardOutline, TheDetectorFindsFarTargetsByTheirCardsAndNoCardWithoutItsFiveRings) {
    const Config config = default_config();
    SceneEnvelope envelope;
    ASSERT_TRUE(envelope_from_name("small", config.camera, envelope));
    SyntheticRenderer renderer(config.camera, config.target);
    Image image(config.camera.width, config.camera.height);
    DetectorParams params = config.detector;
    params.ccc.time_budget_ms = 0.0;  // exact: the whole search, whatever the machine's load
    Detector detector(config.camera, config.target, params);
    int scenes = 0, correct = 0, wrong = 0, found_on_four = 0, found_when_near = 0, found_when_far = 0;
    for (int i = 0; i < 12; ++i) {
        SceneParams scene = sample_scene(renderer, envelope, 5300u + static_cast<std::uint64_t>(i));
        RenderTruth truth = renderer.render(scene, image.mutable_view());
        if (!truth.target_present) continue;
        ++scenes;
        const Detection& d = detector.detect(image.view());
        if (d.found) {
            double worst = 0.0;
            for (int k = 0; k < kTargetPoints; ++k)
                worst = std::max(worst, (d.points_px[k] - truth.points_px[k]).norm());
            (worst < 1.5 ? correct : wrong) += 1;
            // Told the rings were 20 px a moment ago (the tracker, just after losing a near
            // target), the detector does not look for a far one.
            DetectHint near;
            near.recent_ring_radius_px = 20.0;
            found_when_near += detector.detect(image.view(), near).found;
            // And told they were this small, it does.
            DetectHint far;
            far.recent_ring_radius_px = 5.0;
            found_when_far += detector.detect(image.view(), far).found;
        }
        // The same card with one ring covered: its outline still gives the pose, and the joint
        // fit must refuse the blank place.
        scene.ring_present[static_cast<std::size_t>(i % kTargetPoints)] = false;
        renderer.render(scene, image.mutable_view());
        found_on_four += detector.detect(image.view()).found;
    }
    ASSERT_GE(scenes, 10);
    EXPECT_EQ(wrong, 0);
    EXPECT_EQ(found_on_four, 0);
    EXPECT_EQ(found_when_near, 0);
    EXPECT_EQ(found_when_far, correct + wrong);
    // Measured: 7 of 12.
    EXPECT_GE(correct, scenes / 3) << "correct " << correct << " of " << scenes;
}

}  // namespace teleaid
