// The ring model fit (vision/ring_model_fit.hpp) on small, blurred, noisy rings rendered here by
// brute force (supersampled coverage, then a sampled Gaussian), not by the model's own table.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "teleaid/config/config.hpp"
#include "teleaid/sim/renderer.hpp"
#include "teleaid/vision/planar_pose.hpp"
#include "teleaid/vision/ring_model_fit.hpp"

namespace teleaid {
namespace {

struct Scene {
    double cx = 32.0, cy = 32.0;
    double outer_px = 4.5, hole_px = 2.25;  // radii; hole_px = 0 draws a dark disk
    double hole_dx_px = 0.0;                // the hole's offset (a decoy's)
    double squash = 1.0;                    // y scale of the ellipse
    double blur_px = 1.3, noise = 3.0;
    double card = 190.0, ink = 120.0;
    unsigned seed = 1;
};

std::vector<std::uint8_t> render(const Scene& s, int size = 64) {
    std::vector<double> coverage(static_cast<std::size_t>(size) * size);
    constexpr int kSub = 8;
    for (int v = 0; v < size; ++v)
        for (int u = 0; u < size; ++u) {
            double acc = 0.0;
            for (int a = 0; a < kSub; ++a)
                for (int b = 0; b < kSub; ++b) {
                    const double x = u - 0.5 + (a + 0.5) / kSub - s.cx,
                                 y = (v - 0.5 + (b + 0.5) / kSub - s.cy) * s.squash;
                    const bool in_ring = std::hypot(x, y) < s.outer_px;
                    const bool in_hole = std::hypot(x - s.hole_dx_px, y) < s.hole_px;
                    acc += in_ring && !in_hole ? s.ink : s.card;
                }
            coverage[static_cast<std::size_t>(v) * size + u] = acc / (kSub * kSub);
        }
    std::mt19937 rng(s.seed);
    std::normal_distribution<double> gauss(0.0, 1.0);
    std::vector<std::uint8_t> image(coverage.size());
    const int K = static_cast<int>(std::ceil(3.5 * s.blur_px));
    for (int v = 0; v < size; ++v)
        for (int u = 0; u < size; ++u) {
            double acc = 0.0, wsum = 0.0;
            for (int dv = -K; dv <= K; ++dv)
                for (int du = -K; du <= K; ++du) {
                    const int uu = std::clamp(u + du, 0, size - 1), vv = std::clamp(v + dv, 0, size - 1);
                    const double w = std::exp(-0.5 * (du * du + dv * dv) / (s.blur_px * s.blur_px));
                    acc += w * coverage[static_cast<std::size_t>(vv) * size + uu];
                    wsum += w;
                }
            const double value = acc / wsum + s.noise * gauss(rng);
            image[static_cast<std::size_t>(v) * size + u] =
                static_cast<std::uint8_t>(std::clamp(std::floor(value + 0.5), 0.0, 255.0));
        }
    return image;
}

RingModelGuess guess_near(const Scene& s, double dx, double dy) {
    RingModelGuess g;
    g.centre_px = Eigen::Vector2d(s.cx + dx, s.cy + dy);
    g.radius_px = 4.2;  // the detector's nearest scale, not the truth
    g.inner_over_outer = 0.5;
    g.uncertainty_px = 3.0;
    g.noise_sigma = s.noise;
    return g;
}

TEST(RingModelFit, SmallBlurredNoisyRingsAreCentredToAFewHundredthsOfAPixel) {
    RingModelFitter fitter;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> offset(-0.5, 0.5), guess_error(-1.0, 1.0);
    double worst = 0.0;
    for (unsigned i = 0; i < 20; ++i) {
        Scene s;
        s.cx = 32.0 + offset(rng);
        s.cy = 32.0 + offset(rng);
        s.outer_px = 4.0 + 0.1 * (i % 8);  // 8–9.4 px across
        s.hole_px = 0.5 * s.outer_px;
        s.squash = 1.0 + 0.02 * (i % 5);
        s.seed = i + 1;
        const auto pixels = render(s);
        const ImageView image{pixels.data(), 64, 64, 64};
        RingModel ring;
        ASSERT_TRUE(fitter.fit(image, guess_near(s, guess_error(rng), guess_error(rng)), RingModelLimits{}, ring))
            << "ring " << i << ": " << fitter.reason();
        const double error = std::hypot(ring.centre_px.x() - s.cx, ring.centre_px.y() - s.cy);
        worst = std::max(worst, error);
        EXPECT_LT(error, 0.12) << "ring " << i;
        EXPECT_NEAR(ring.outer.semi_major, s.outer_px, 0.5) << "ring " << i;
        EXPECT_NEAR(ring.blur_sigma_px, s.blur_px, 0.35) << "ring " << i;
        EXPECT_NEAR(ring.darkness, s.card - s.ink, 12.0) << "ring " << i;
        EXPECT_GT(ring.hole_snr, RingModelLimits{}.min_hole_snr);
    }
    RecordProperty("worst_centre_error_px", std::to_string(worst));
}

TEST(RingModelFit, ADarkDiskOfTheSameSizeIsRefusedForWantOfAHole) {
    RingModelFitter fitter;
    for (unsigned seed = 1; seed <= 5; ++seed) {
        Scene s;
        s.hole_px = 0.0;
        s.seed = seed;
        const auto pixels = render(s);
        RingModel ring;
        EXPECT_FALSE(
            fitter.fit(ImageView{pixels.data(), 64, 64, 64}, guess_near(s, 0.3, -0.2), RingModelLimits{}, ring));
        EXPECT_STREQ(fitter.reason(), "ring model's hole is not seen") << "seed " << seed;
    }
}

TEST(RingModelFit, AWasherWithAnOffCentreHoleIsRefused) {
    // The detector's decoys: a hole moved by a third of the radius.
    RingModelFitter fitter;
    int refused = 0;
    for (unsigned seed = 1; seed <= 5; ++seed) {
        Scene s;
        s.outer_px = 5.5;
        s.hole_px = 2.75;
        s.hole_dx_px = 0.33 * s.outer_px;
        s.blur_px = 0.8;
        s.seed = seed;
        const auto pixels = render(s);
        RingModel ring;
        refused +=
            fitter.fit(ImageView{pixels.data(), 64, 64, 64}, guess_near(s, 0.0, 0.0), RingModelLimits{}, ring) ? 0 : 1;
    }
    EXPECT_EQ(refused, 5);
}

TEST(RingModelFit, AWindowLeavingTheImageIsAClearRefusal) {
    Scene s;
    s.cx = 3.0;
    const auto pixels = render(s);
    RingModelFitter fitter;
    RingModel ring;
    EXPECT_FALSE(fitter.fit(ImageView{pixels.data(), 64, 64, 64}, guess_near(s, 0.0, 0.0), RingModelLimits{}, ring));
    EXPECT_STREQ(fitter.reason(), "ring model window leaves the image");
}

TEST(RingModelFit, TheTemplateIsTheBlurredRingsCoverage) {
    std::vector<float> tpl;
    ring_template(4.0, 0.5, 0.3, 8, tpl);
    ASSERT_EQ(tpl.size(), 17u * 17u);
    const auto at = [&](int x, int y) { return tpl[static_cast<std::size_t>(y + 8) * 17 + (x + 8)]; };
    EXPECT_LT(at(0, 0), 0.05f);              // the hole
    EXPECT_GT(at(3, 0), 0.95f);              // the band
    EXPECT_LT(at(8, 0), 0.01f);              // the card
    EXPECT_NEAR(at(0, 3), at(3, 0), 1e-6f);  // round
}

}  // namespace
}  // namespace teleaid

namespace {

// The synthetic camera's "small" envelope (small, dim, blurred targets), its renderer and a
// fitter, for the tests that sample it.
struct SmallEnvelope {
    teleaid::Config config = teleaid::default_config();
    teleaid::SceneEnvelope envelope;
    teleaid::SyntheticRenderer renderer{config.camera, config.target};
    teleaid::TargetRingsFitter fitter{config.camera, config.target};
    teleaid::Image image{config.camera.width, config.camera.height};
    bool ok = teleaid::envelope_from_name("small", config.camera, envelope);
};

// A rough pose from the truth's centres moved by up to `offset_px` (what the blob detector gives).
bool rough_pose(const teleaid::Config& config, const teleaid::RenderTruth& truth, double offset_px, std::uint32_t seed,
                teleaid::Transform& T) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> angle(0.0, 6.283185307179586);
    std::array<Eigen::Vector2d, teleaid::kTargetPoints> pts;
    for (int k = 0; k < teleaid::kTargetPoints; ++k) {
        const double a = angle(rng);
        pts[k] = truth.points_px[k] + offset_px * Eigen::Vector2d(std::cos(a), std::sin(a));
    }
    teleaid::PlanarPose pose;
    if (!teleaid::estimate_planar_pose(config.camera, config.target.points_mm, pts, teleaid::PoseParams{}, pose))
        return false;
    T = pose.T_camera_target;
    return true;
}

}  // namespace

TEST(TargetRingsFit, FiveSmallDimRingsFittedTogetherFromARoughPose) {
    using namespace teleaid;
    SmallEnvelope small;
    ASSERT_TRUE(small.ok);
    const Config& config = small.config;
    const SceneEnvelope& envelope = small.envelope;
    SyntheticRenderer& renderer = small.renderer;
    TargetRingsFitter& fitter = small.fitter;
    Image& image = small.image;
    int fitted = 0, tried = 0;
    for (int i = 0; i < 12; ++i) {
        const SceneParams scene = sample_scene(renderer, envelope, 4242u + static_cast<std::uint64_t>(i));
        const RenderTruth truth = renderer.render(scene, image.mutable_view());
        Transform guess;
        if (!truth.target_present || !rough_pose(config, truth, 0.7, 17u + static_cast<std::uint32_t>(i), guess))
            continue;
        ++tried;
        TargetRingsFit fit;
        if (!fitter.fit(image.view(), guess, scene.noise_sigma, TargetRingsLimits{}, fit)) continue;
        ++fitted;
        // Whatever it accepts is right: every centre within a quarter of a ring radius (1 px).
        for (int k = 0; k < kTargetPoints; ++k)
            EXPECT_LT((fit.centre_px[k] - truth.points_px[k]).norm(), 1.0) << "scene " << i << " ring " << k;
        EXPECT_NEAR(fit.blur_sigma_px, scene.blur_sigma_px, 0.6) << "scene " << i;
        EXPECT_GE(fit.hole_snr_total, TargetRingsLimits{}.min_hole_snr_total);
    }
    EXPECT_GE(tried, 10);
    EXPECT_GE(fitted, tried / 3) << "fitted " << fitted << " of " << tried;  // a third at least; 6–8 px rings are hard
}

TEST(TargetRingsFit, DarkDotsInTheTargetsLayoutAreRefusedForWantOfHoles) {
    using namespace teleaid;
    const Config config = default_config();
    TargetModel dots = config.target;
    dots.ring_inner_diameter_mm = 0.0;  // the card printed with dark disks in the rings' places
    SceneEnvelope envelope;
    ASSERT_TRUE(envelope_from_name("small", config.camera, envelope));
    envelope.ring_outer_px_min = 9.0;  // large enough that real rings would show their holes
    SyntheticRenderer renderer(config.camera, dots);
    TargetRingsFitter fitter(config.camera, config.target);
    Image image(config.camera.width, config.camera.height);
    int tried = 0;
    for (int i = 0; i < 8; ++i) {
        const SceneParams scene = sample_scene(renderer, envelope, 777u + static_cast<std::uint64_t>(i));
        const RenderTruth truth = renderer.render(scene, image.mutable_view());
        Transform guess;
        if (!truth.target_present || !rough_pose(config, truth, 0.3, 5u + static_cast<std::uint32_t>(i), guess))
            continue;
        ++tried;
        TargetRingsFit fit;
        EXPECT_FALSE(fitter.fit(image.view(), guess, scene.noise_sigma, TargetRingsLimits{}, fit))
            << "scene " << i << ": holes " << fit.hole_snr_total;
    }
    EXPECT_GE(tried, 6);
}

TEST(TargetRingsFit, ARingInTheClippedEndOfTheCardIsMeasuredAgainstTheLightItWasUnder) {
    using namespace teleaid;
    const Config config = default_config();
    SyntheticRenderer renderer(config.camera, config.target);
    TargetRingsFitter fitter(config.camera, config.target);
    Image image(config.camera.width, config.camera.height);
    // A far card (rings 10 px across) under a light ramp that drives its bright end past the
    // sensor's 255: that end's rings sit in clipped pixels.
    SceneParams scene;
    scene.T_camera_target = Transform::Identity();
    scene.T_camera_target.translation() = Eigen::Vector3d(0.0, 0.0, 1160.0);
    scene.white_level = 300.0;
    scene.contrast = 0.5;
    scene.shading = 0.35;
    scene.shading_dir = 0.0;  // along x: P2 and P3 (+x) brightest
    scene.blur_sigma_px = 1.3;
    scene.noise_sigma = 3.0;
    scene.seed = 11;
    const RenderTruth truth = renderer.render(scene, image.mutable_view());
    ASSERT_TRUE(truth.target_present);
    const Eigen::Vector2i p2 = truth.points_px[1].cast<int>();
    int clipped = 0;
    for (int dy = -8; dy <= 8; ++dy)
        for (int dx = -8; dx <= 8; ++dx) clipped += image.view().at(p2.x() + dx, p2.y() + dy) == 255;
    ASSERT_GT(clipped, 100) << "the scene must clip around P2";
    Transform guess;
    ASSERT_TRUE(rough_pose(config, truth, 0.5, 3u, guess));
    TargetRingsFit fit;
    ASSERT_TRUE(fitter.fit(image.view(), guess, scene.noise_sigma, TargetRingsLimits{}, fit)) << fitter.reason();
    for (int k = 0; k < kTargetPoints; ++k) EXPECT_LT((fit.centre_px[k] - truth.points_px[k]).norm(), 0.3) << k;
    // A clipped pixel only says "at least 255": the background fitted there is the light's,
    // above 255, and the ring's contrast agrees with the unclipped rings'.
    EXPECT_GT(fit.background[1], 262.0);
    const double c_clipped = fit.darkness[1] / fit.background[1], c_dim = fit.darkness[0] / fit.background[0];
    EXPECT_NEAR(c_clipped / c_dim, 1.0, 0.25);
}

// The small envelope's 2–3× light ramp clips one end of the card: a small ring there may have
// most of its window at 255, its background free upwards, and its D/B then says nothing. The
// five are judged by the contrasts of the rings that are measured, the clipped one only by how
// dark its band is.
TEST(TargetRingsFit, ASmallRingWhoseWindowIsClippedIsNotJudgedByItsContrast) {
    using namespace teleaid;
    SmallEnvelope small;
    ASSERT_TRUE(small.ok);
    const Image& image = small.image;
    int clipped_scenes = 0, fitted = 0;
    for (int i = 0; i < 60; ++i) {
        const SceneParams scene = sample_scene(small.renderer, small.envelope, 6600u + static_cast<std::uint64_t>(i));
        const RenderTruth truth = small.renderer.render(scene, small.image.mutable_view());
        if (!truth.target_present) continue;
        // A ring with a third of its window (its radius and 3.5 px) at the top level.
        bool clipped = false;
        for (int k = 0; k < kTargetPoints && !clipped; ++k) {
            const double r = 0.5 * truth.ring_minor_px[k] + 3.5;
            int at_top = 0, n = 0;
            for (int v = static_cast<int>(truth.points_px[k].y() - r); v <= truth.points_px[k].y() + r; ++v)
                for (int u = static_cast<int>(truth.points_px[k].x() - r); u <= truth.points_px[k].x() + r; ++u) {
                    if (u < 0 || v < 0 || u >= image.width() || v >= image.height() ||
                        (Eigen::Vector2d(u, v) - truth.points_px[k]).norm() > r)
                        continue;
                    at_top += image.view().at(u, v) == 255;
                    ++n;
                }
            clipped = at_top * 3 > n;
        }
        Transform guess;
        if (!clipped || !rough_pose(small.config, truth, 0.5, 9u + static_cast<std::uint32_t>(i), guess)) continue;
        ++clipped_scenes;
        TargetRingsFit fit;
        if (!small.fitter.fit(image.view(), guess, scene.noise_sigma, TargetRingsLimits{}, fit)) continue;
        ++fitted;
        for (int k = 0; k < kTargetPoints; ++k)
            EXPECT_LT((fit.centre_px[k] - truth.points_px[k]).norm(), 1.0) << "scene " << i << " ring " << k;
    }
    // Measured: 9 of the 15 such scenes fitted; 6 while the clipped ring's D/B was held to the
    // others'.
    ASSERT_GE(clipped_scenes, 10);
    EXPECT_GE(fitted, 8) << "fitted " << fitted << " of " << clipped_scenes;
}
