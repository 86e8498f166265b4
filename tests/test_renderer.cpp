// The synthetic camera: truth conventions, pixel-area rendering, appearance effects, the scene
// sampler, and a cross-check of the truth against the independent renderer's eval sample.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "teleaid/geometry/transform.hpp"
#include "teleaid/sim/renderer.hpp"

namespace teleaid {
namespace {

constexpr double kPiT = 3.14159265358979323846;

CameraModel plain_camera(int w = 640, int h = 480) {
    CameraModel cam;
    cam.width = w;
    cam.height = h;
    cam.fx = 580.0;
    cam.fy = 580.0;
    cam.cx = 0.5 * (w - 1);
    cam.cy = 0.5 * (h - 1);
    cam.distortion = {0, 0, 0, 0, 0};
    return cam;
}

CameraModel lens_camera(int w = 640, int h = 480) {
    CameraModel cam = plain_camera(w, h);
    cam.distortion = {-0.25, 0.08, 0.0005, -0.0003, 0.0};
    return cam;
}

// Head-on, upright, at 500 mm, slightly off-axis so that ring centres fall between pixels.
SceneParams clean_scene(const Eigen::Vector3d& t = Eigen::Vector3d(3.3, -2.7, 500.0)) {
    SceneParams s;
    s.T_camera_target = make_transform(Eigen::Matrix3d::Identity(), t);
    s.white_level = 250.0;
    s.black_level = 0.0;
    s.contrast = 1.0;
    s.noise_sigma = 0.0;
    s.blur_sigma_px = 0.0;
    s.shading = 0.0;
    s.clutter = 0;
    s.decoys = 0;
    s.extra_cccs = 0;
    return s;
}

int px(const Image& im, const Eigen::Vector2d& uv) {
    return im.at(static_cast<int>(std::lround(uv.x())), static_cast<int>(std::lround(uv.y())));
}

// Darkness-weighted centroid (weight white − I) in a (2h+1)² window around `c`.
Eigen::Vector2d dark_centroid(const Image& im, const Eigen::Vector2d& c, int h, double white) {
    const int u0 = static_cast<int>(std::lround(c.x())), v0 = static_cast<int>(std::lround(c.y()));
    double sw = 0, su = 0, sv = 0;
    for (int v = v0 - h; v <= v0 + h; ++v)
        for (int u = u0 - h; u <= u0 + h; ++u) {
            const double w = white - im.at(u, v);
            sw += w;
            su += w * u;
            sv += w * v;
        }
    return {su / sw, sv / sw};
}

double window_mean(const Image& im, int u0, int v0, int u1, int v1) {
    double s = 0;
    int n = 0;
    for (int v = v0; v <= v1; ++v)
        for (int u = u0; u <= u1; ++u) {
            s += im.at(u, v);
            ++n;
        }
    return s / n;
}

TEST(SyntheticRenderer, TruthIsPinholeProjectionHeadOn) {
    const CameraModel cam = plain_camera();
    const TargetModel tm;
    SyntheticRenderer r(cam, tm);
    const SceneParams s = clean_scene();
    const RenderTruth t = r.truth(s);
    const Eigen::Vector3d tr = s.T_camera_target.translation();
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector3d& P = tm.points_mm[static_cast<std::size_t>(i)];
        EXPECT_NEAR(t.points_px[static_cast<std::size_t>(i)].x(), cam.cx + cam.fx * (P.x() + tr.x()) / tr.z(), 1e-9);
        EXPECT_NEAR(t.points_px[static_cast<std::size_t>(i)].y(), cam.cy + cam.fy * (P.y() + tr.y()) / tr.z(), 1e-9);
        EXPECT_TRUE(t.visible[static_cast<std::size_t>(i)]);
        // Head-on, a circle images as a circle of diameter f·D/Z.
        EXPECT_NEAR(t.ring_minor_px[static_cast<std::size_t>(i)], cam.fx * tm.ring_outer_diameter_mm / tr.z(), 0.01);
    }
    EXPECT_TRUE(t.target_present);
    // P5 sits at the top of the image when upright (y down), P1 left of P2.
    EXPECT_LT(t.points_px[4].y(), t.points_px[3].y());
    EXPECT_LT(t.points_px[0].x(), t.points_px[1].x());
}

TEST(SyntheticRenderer, TruthFollowsPlumbBobFormula) {
    const CameraModel cam = lens_camera();
    SyntheticRenderer r(cam, TargetModel{});
    SceneParams s = clean_scene(Eigen::Vector3d(-40.0, 25.0, 420.0));
    s.T_camera_target.linear() = rotation_from_pitch_yaw_roll({0.4, -0.3, 0.7});
    const RenderTruth t = r.truth(s);
    const auto& d = cam.distortion;
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector3d p = s.T_camera_target * TargetModel{}.points_mm[static_cast<std::size_t>(i)];
        const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
        const double rad = 1 + d[0] * r2 + d[1] * r2 * r2 + d[4] * r2 * r2 * r2;
        const double xd = x * rad + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
        const double yd = y * rad + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
        EXPECT_NEAR(t.points_px[static_cast<std::size_t>(i)].x(), cam.fx * xd + cam.cx, 1e-9);
        EXPECT_NEAR(t.points_px[static_cast<std::size_t>(i)].y(), cam.fy * yd + cam.cy, 1e-9);
    }
}

TEST(SyntheticRenderer, RingsDarkAndCentresWhite) {
    for (const CameraModel& cam : {plain_camera(), lens_camera()}) {
        const TargetModel tm;
        SyntheticRenderer r(cam, tm);
        Image im(cam.width, cam.height);
        const SceneParams s = clean_scene();
        const RenderTruth t = r.render(s, im.mutable_view());
        for (int i = 0; i < kTargetPoints; ++i) {
            const Eigen::Vector3d& P = tm.points_mm[static_cast<std::size_t>(i)];
            for (const Eigen::Vector3d& off : {Eigen::Vector3d(7.5, 0, 0), Eigen::Vector3d(-7.5, 0, 0),
                                               Eigen::Vector3d(0, 7.5, 0), Eigen::Vector3d(0, -7.5, 0)}) {
                const Eigen::Vector2d uv = cam.project(s.T_camera_target * (P + off));
                EXPECT_LT(px(im, uv), 25) << "ring " << i;
            }
            EXPECT_GT(px(im, t.points_px[static_cast<std::size_t>(i)]), 240) << "inner disk " << i;
            // Between the ring and the card edge: white card.
            const Eigen::Vector2d card = cam.project(s.T_camera_target * (P + Eigen::Vector3d(0, 14.0, 0)));
            EXPECT_EQ(px(im, card), 250);
        }
        // Beyond the card (18 mm margin): panel level.
        const Eigen::Vector2d panel = cam.project(s.T_camera_target * Eigen::Vector3d(-82.5 - 30.0, 0, 0));
        EXPECT_NEAR(px(im, panel), 250.0 * s.panel_level, 1.0);
        const Eigen::Vector2d card_edge_in = cam.project(s.T_camera_target * Eigen::Vector3d(-82.5 - 17.0, 0, 0));
        EXPECT_EQ(px(im, card_edge_in), 250);
    }
}

TEST(SyntheticRenderer, DarknessCentroidMatchesTruthHeadOn) {
    const CameraModel cam = plain_camera();
    SyntheticRenderer r(cam, TargetModel{});
    Image im(cam.width, cam.height);
    double worst = 0.0;
    for (const Eigen::Vector3d& tr : {Eigen::Vector3d(3.3, -2.7, 500.0), Eigen::Vector3d(-21.13, 17.41, 470.0),
                                      Eigen::Vector3d(0.37, 0.61, 530.0)}) {
        const SceneParams s = clean_scene(tr);
        const RenderTruth t = r.render(s, im.mutable_view());
        for (int i = 0; i < kTargetPoints; ++i) {
            const Eigen::Vector2d c = dark_centroid(im, t.points_px[static_cast<std::size_t>(i)], 14, 250.0);
            worst = std::max(worst, (c - t.points_px[static_cast<std::size_t>(i)]).norm());
        }
    }
    EXPECT_LT(worst, 0.01);
}

TEST(SyntheticRenderer, RingNotPresentIsWhiteCard) {
    const CameraModel cam = plain_camera();
    SyntheticRenderer r(cam, TargetModel{});
    Image im(cam.width, cam.height);
    SceneParams s = clean_scene();
    s.ring_present[2] = false;
    const RenderTruth t = r.render(s, im.mutable_view());
    EXPECT_FALSE(t.visible[2]);
    EXPECT_TRUE(t.visible[0]);
    EXPECT_FALSE(t.target_present);
    const int u0 = static_cast<int>(std::lround(t.points_px[2].x())),
              v0 = static_cast<int>(std::lround(t.points_px[2].y()));
    int min_v = 255;
    for (int v = v0 - 14; v <= v0 + 14; ++v)
        for (int u = u0 - 14; u <= u0 + 14; ++u) min_v = std::min<int>(min_v, im.at(u, v));
    EXPECT_EQ(min_v, 250);
    const Eigen::Vector2d dark =
        cam.project(s.T_camera_target * (TargetModel{}.points_mm[1] + Eigen::Vector3d(7.5, 0, 0)));
    EXPECT_LT(px(im, dark), 25);
}

TEST(SyntheticRenderer, DeterministicPerSeed) {
    const CameraModel cam = lens_camera();
    SyntheticRenderer r(cam, TargetModel{});
    SceneParams s = clean_scene();
    s.T_camera_target.linear() = rotation_from_pitch_yaw_roll({0.3, 0.2, -0.4});
    s.noise_sigma = 2.0;
    s.blur_sigma_px = 0.7;
    s.shading = 0.2;
    s.shading_dir = 1.0;
    s.clutter = 8;
    s.decoys = 3;
    s.extra_cccs = 1;
    s.seed = 77;
    Image a(cam.width, cam.height), b(cam.width, cam.height), c(cam.width, cam.height);
    r.render(s, a.mutable_view());
    r.render(s, b.mutable_view());
    EXPECT_TRUE(std::equal(a.data(), a.data() + cam.width * cam.height, b.data()));
    s.seed = 78;
    r.render(s, c.mutable_view());
    int differ = 0;
    for (int i = 0; i < cam.width * cam.height; ++i) differ += a.data()[i] != c.data()[i];
    EXPECT_GT(differ, cam.width * cam.height / 4);
}

TEST(SyntheticRenderer, PartlyOutOfImageIsNotVisible) {
    const CameraModel cam = plain_camera();
    SyntheticRenderer r(cam, TargetModel{});
    // P2 and P3 (x = +82.5) beyond the right edge; P1, P4, P5 inside.
    const RenderTruth t = r.truth(clean_scene(Eigen::Vector3d(250.0, 0.0, 500.0)));
    EXPECT_TRUE(t.visible[0]);
    EXPECT_FALSE(t.visible[1]);
    EXPECT_FALSE(t.visible[2]);
    EXPECT_TRUE(t.visible[3]);
    EXPECT_TRUE(t.visible[4]);
    EXPECT_FALSE(t.target_present);
    // A ring whose edge just crosses the 1 px margin.
    const double tx_edge = (cam.width - 1 - 1.0 - cam.cx) * 500.0 / cam.fx - 82.5 - 10.0;
    EXPECT_TRUE(r.truth(clean_scene(Eigen::Vector3d(tx_edge - 0.05, 0.0, 500.0))).visible[1]);
    EXPECT_FALSE(r.truth(clean_scene(Eigen::Vector3d(tx_edge + 0.05, 0.0, 500.0))).visible[1]);
}

TEST(SyntheticRenderer, TargetBehindCameraRendersPanel) {
    const CameraModel cam = lens_camera(160, 120);
    SyntheticRenderer r(cam, TargetModel{});
    Image im(cam.width, cam.height);
    SceneParams s = clean_scene(Eigen::Vector3d(0.0, 0.0, -500.0));
    const RenderTruth t = r.render(s, im.mutable_view());
    EXPECT_FALSE(t.target_present);
    for (bool v : t.visible) EXPECT_FALSE(v);
    const int panel = static_cast<int>(std::lround(250.0 * s.panel_level));
    for (int i = 0; i < cam.width * cam.height; ++i) ASSERT_EQ(im.data()[i], panel);
}

TEST(SyntheticRenderer, AdaptiveSupersamplingMissesNoEdgePixel) {
    const CameraModel cam = lens_camera(320, 240);
    SyntheticRenderer r(cam, TargetModel{});
    std::vector<SceneParams> scenes;
    {
        SceneParams s = clean_scene(Eigen::Vector3d(10.0, -5.0, 260.0));
        s.T_camera_target.linear() = rotation_from_pitch_yaw_roll({0.5, -0.6, 0.3});
        s.clutter = 12;
        s.decoys = 4;
        s.extra_cccs = 2;
        s.seed = 5;
        scenes.push_back(s);
    }
    {
        // Grazing view: the plane's horizon crosses the image.
        SceneParams s = clean_scene(Eigen::Vector3d(0.0, 0.0, 300.0));
        s.T_camera_target.linear() = rotation_from_pitch_yaw_roll({1.35, 0.2, 0.1});
        s.clutter = 12;
        s.decoys = 4;
        s.seed = 9;
        s.supersample = 5;
        scenes.push_back(s);
    }
    for (int k = 0; k < 3; ++k) {
        SceneParams s = sample_scene(r, SceneEnvelope{}, 1000 + k);
        s.noise_sigma = 0.0;
        s.blur_sigma_px = 0.0;
        s.clutter = 12;
        s.decoys = 4;
        scenes.push_back(s);
    }
    Image a(cam.width, cam.height), b(cam.width, cam.height);
    for (std::size_t n = 0; n < scenes.size(); ++n) {
        SceneParams s = scenes[n];
        r.render(s, a.mutable_view());
        s.supersample_all = true;
        r.render(s, b.mutable_view());
        int differ = 0;
        for (int i = 0; i < cam.width * cam.height; ++i) differ += a.data()[i] != b.data()[i];
        EXPECT_EQ(differ, 0) << "scene " << n;
    }
}

TEST(SyntheticRenderer, BlurPreservesMeanAndCentre) {
    const CameraModel cam = plain_camera();
    SyntheticRenderer r(cam, TargetModel{});
    Image sharp(cam.width, cam.height), blurred(cam.width, cam.height);
    SceneParams s = clean_scene();
    const RenderTruth t = r.render(s, sharp.mutable_view());
    s.blur_sigma_px = 1.0;
    r.render(s, blurred.mutable_view());
    // The blur visibly acts…
    int differ = 0;
    for (int i = 0; i < cam.width * cam.height; ++i) differ += std::abs(sharp.data()[i] - blurred.data()[i]) > 10;
    EXPECT_GT(differ, 200);
    // …keeps flat regions flat and the total brightness of a window around each ring (the window
    // stays ≥ 4 px inside the card, the kernel's radius is 3).
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector2d c = t.points_px[static_cast<std::size_t>(i)];
        const int u = static_cast<int>(std::lround(c.x())), v = static_cast<int>(std::lround(c.y()));
        EXPECT_NEAR(window_mean(blurred, u - 16, v - 16, u + 16, v + 16),
                    window_mean(sharp, u - 16, v - 16, u + 16, v + 16), 0.3);
        EXPECT_LT((dark_centroid(blurred, c, 16, 250.0) - c).norm(), 0.01);
    }
    const Eigen::Vector2d flat = cam.project(s.T_camera_target * Eigen::Vector3d(-40.0, 0.0, 0.0));
    const int u = static_cast<int>(flat.x()), v = static_cast<int>(flat.y());
    EXPECT_NEAR(window_mean(blurred, u - 8, v - 8, u + 8, v + 8), 250.0, 0.01);
}

TEST(SyntheticRenderer, MotionBlurSmearsSymmetrically) {
    const CameraModel cam = plain_camera();
    SyntheticRenderer r(cam, TargetModel{});
    Image sharp(cam.width, cam.height), moved(cam.width, cam.height);
    SceneParams s = clean_scene();
    const RenderTruth t = r.render(s, sharp.mutable_view());
    s.motion_blur_px[0] = 4.0;
    s.motion_blur_px[1] = 1.5;
    r.render(s, moved.mutable_view());
    const Eigen::Vector3d P = TargetModel{}.points_mm[0];
    // Head-on at 500 mm, 1 px = 0.862 mm: the smear is ±(1.72, 0.65) mm. A point of the inner
    // white disk (radius 5 mm) 4.2 mm from the centre along the motion gets ink smeared over it
    // (about a quarter of the exposure); one 3 mm across the motion stays white.
    const Eigen::Vector2d c = t.points_px[0];
    const Eigen::Vector3d along = 4.2 * Eigen::Vector3d(4.0, 1.5, 0).normalized();
    const Eigen::Vector3d across = 3.0 * Eigen::Vector3d(-1.5, 4.0, 0).normalized();
    const Eigen::Vector2d p_along = cam.project(s.T_camera_target * (P + along));
    const Eigen::Vector2d p_across = cam.project(s.T_camera_target * (P + across));
    EXPECT_EQ(px(sharp, p_along), 250);
    EXPECT_EQ(px(sharp, p_across), 250);
    EXPECT_LT(px(moved, p_along), 215);
    EXPECT_GE(px(moved, p_across), 248);
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector2d ci = t.points_px[static_cast<std::size_t>(i)];
        EXPECT_LT((dark_centroid(moved, ci, 16, 250.0) - ci).norm(), 0.01);
    }
    EXPECT_GT(px(moved, c), 200);
}

TEST(SyntheticRenderer, NoiseSigmaAsRequested) {
    const CameraModel cam = plain_camera();
    SyntheticRenderer r(cam, TargetModel{});
    Image im(cam.width, cam.height);
    for (double sigma : {1.0, 3.0, 6.0}) {
        SceneParams s = clean_scene();
        s.white_level = 200.0;
        s.noise_sigma = sigma;
        s.seed = 1234;
        r.render(s, im.mutable_view());
        // White card between P1 and P5, away from every ring.
        const Eigen::Vector2d a = cam.project(s.T_camera_target * Eigen::Vector3d(-60.0, -15.0, 0.0));
        const Eigen::Vector2d b = cam.project(s.T_camera_target * Eigen::Vector3d(-20.0, 15.0, 0.0));
        double s1 = 0, s2 = 0;
        int n = 0;
        for (int v = static_cast<int>(a.y()); v <= static_cast<int>(b.y()); ++v)
            for (int u = static_cast<int>(a.x()); u <= static_cast<int>(b.x()); ++u) {
                const double x = im.at(u, v);
                s1 += x;
                s2 += x * x;
                ++n;
            }
        ASSERT_GT(n, 1000);
        const double mean = s1 / n, sd = std::sqrt(s2 / n - mean * mean);
        EXPECT_NEAR(mean, 200.0, 0.5);
        EXPECT_NEAR(sd, sigma, 0.15 * sigma) << "sigma " << sigma;
    }
}

TEST(SyntheticRenderer, ShadingIsALinearRamp) {
    const CameraModel cam = plain_camera();
    SyntheticRenderer r(cam, TargetModel{});
    Image im(cam.width, cam.height);
    SceneParams s = clean_scene(Eigen::Vector3d(0.0, 0.0, 400.0));
    s.white_level = 200.0;
    s.shading = 0.2;
    s.shading_dir = 0.0;  // brighter to the right
    r.render(s, im.mutable_view());
    for (double X : {-60.0, -20.0, 20.0, 60.0}) {
        const Eigen::Vector2d uv = cam.project(s.T_camera_target * Eigen::Vector3d(X, 0.0, 0.0));
        const int u = static_cast<int>(std::lround(uv.x()));
        const double ramp = (u - 0.5 * (cam.width - 1)) / (0.5 * (cam.width - 1));
        EXPECT_NEAR(im.at(u, static_cast<int>(std::lround(uv.y()))), 200.0 * (1.0 + 0.2 * ramp), 0.51);
    }
}

TEST(SyntheticRenderer, HonoursStrideAndSize) {
    const CameraModel cam = lens_camera(200, 150);
    SyntheticRenderer r(cam, TargetModel{});
    SceneParams s = clean_scene(Eigen::Vector3d(0, 0, 900));
    s.clutter = 5;
    Image tight(cam.width, cam.height);
    r.render(s, tight.mutable_view());
    const int stride = cam.width + 13;
    std::vector<std::uint8_t> buf(static_cast<std::size_t>(stride) * cam.height, 7);
    r.render(s, MutableImageView{buf.data(), cam.width, cam.height, stride});
    for (int v = 0; v < cam.height; ++v) {
        for (int u = 0; u < cam.width; ++u) ASSERT_EQ(buf[static_cast<std::size_t>(v) * stride + u], tight.at(u, v));
        for (int u = cam.width; u < stride; ++u) ASSERT_EQ(buf[static_cast<std::size_t>(v) * stride + u], 7);
    }
    Image wrong(cam.width + 1, cam.height);
    EXPECT_THROW(r.render(s, wrong.mutable_view()), std::invalid_argument);
}

TEST(SceneSampler, AlwaysFullyVisibleAndDeterministic) {
    const CameraModel cam = lens_camera();
    SyntheticRenderer r(cam, TargetModel{});
    const SceneEnvelope env;
    double zmin = 1e9, zmax = 0, tilt_max = 0;
    for (std::uint64_t seed = 0; seed < 50; ++seed) {
        const SceneParams s = sample_scene(r, env, seed);
        const RenderTruth t = r.truth(s);
        ASSERT_TRUE(t.target_present) << "seed " << seed;
        for (double m : t.ring_minor_px) EXPECT_GE(m, env.min_ring_minor_px) << "seed " << seed;
        const double z = s.T_camera_target.translation().z();
        EXPECT_GE(z, env.depth_min_mm - 1e-9);
        EXPECT_LE(z, env.depth_max_mm + 1e-9);
        const PitchYawRoll pyr = pitch_yaw_roll_from_rotation(s.T_camera_target.linear());
        EXPECT_GE(pyr.pitch, env.pitch_min_deg * kPiT / 180.0 - 1e-9);
        EXPECT_LE(pyr.pitch, env.pitch_max_deg * kPiT / 180.0 + 1e-9);
        EXPECT_GE(pyr.yaw, env.yaw_min_deg * kPiT / 180.0 - 1e-9);
        EXPECT_LE(pyr.yaw, env.yaw_max_deg * kPiT / 180.0 + 1e-9);
        EXPECT_LE(s.noise_sigma, env.noise_max);
        EXPECT_LE(s.blur_sigma_px, env.blur_max_px);
        EXPECT_GE(s.contrast, env.contrast_min);
        EXPECT_LE(s.clutter, env.clutter_max);
        EXPECT_LE(s.decoys, env.decoys_max);
        zmin = std::min(zmin, z);
        zmax = std::max(zmax, z);
        tilt_max = std::max({tilt_max, std::abs(pyr.pitch), std::abs(pyr.yaw)});
        const SceneParams again = sample_scene(r, env, seed);
        EXPECT_TRUE(again.T_camera_target.isApprox(s.T_camera_target, 0.0));
        EXPECT_EQ(again.seed, s.seed);
        EXPECT_EQ(again.noise_sigma, s.noise_sigma);
    }
    // The envelope is explored, not collapsed onto the fallback.
    EXPECT_LT(zmin, 300.0);
    EXPECT_GT(zmax, 700.0);
    EXPECT_GT(tilt_max, 40.0 * kPiT / 180.0);
    EXPECT_FALSE(sample_scene(r, env, 1).T_camera_target.isApprox(sample_scene(r, env, 2).T_camera_target));
}

TEST(SceneSampler, HonoursAnAsymmetricEnvelope) {
    const CameraModel cam = lens_camera();
    SyntheticRenderer r(cam, TargetModel{});
    SceneEnvelope env;
    env.depth_min_mm = 180.0;
    env.depth_max_mm = 720.0;
    env.pitch_min_deg = 10.0;
    env.pitch_max_deg = 60.0;
    env.yaw_min_deg = -40.0;
    env.yaw_max_deg = -5.0;
    env.min_ring_minor_px = 8.0;
    for (std::uint64_t seed = 0; seed < 30; ++seed) {
        const SceneParams s = sample_scene(r, env, seed);
        const RenderTruth t = r.truth(s);
        ASSERT_TRUE(t.target_present) << "seed " << seed;
        for (double m : t.ring_minor_px) EXPECT_GE(m, 8.0);
        const PitchYawRoll pyr = pitch_yaw_roll_from_rotation(s.T_camera_target.linear());
        EXPECT_GE(pyr.pitch, 10.0 * kPiT / 180.0 - 1e-9) << "seed " << seed;
        EXPECT_LE(pyr.pitch, 60.0 * kPiT / 180.0 + 1e-9) << "seed " << seed;
        EXPECT_GE(pyr.yaw, -40.0 * kPiT / 180.0 - 1e-9) << "seed " << seed;
        EXPECT_LE(pyr.yaw, -5.0 * kPiT / 180.0 + 1e-9) << "seed " << seed;
        EXPECT_GE(s.T_camera_target.translation().z(), 180.0 - 1e-9);
        EXPECT_LE(s.T_camera_target.translation().z(), 720.0 + 1e-9);
    }
}

// ---- Cross-check against the independent renderer's sample (TELEAID_SHARED_DIR/eval-sample) ----

std::string shared_dir() {
#ifdef TELEAID_SHARED_DIR
    return TELEAID_SHARED_DIR;
#else
    return "";
#endif
}

// The numbers after `"key":` (up to `count`, skipping brackets and commas).
std::vector<double> json_numbers(const std::string& line, const std::string& key, int count) {
    std::vector<double> out;
    std::size_t p = line.find("\"" + key + "\"");
    if (p == std::string::npos) return out;
    p = line.find(':', p) + 1;
    while (static_cast<int>(out.size()) < count && p < line.size()) {
        const char ch = line[p];
        if (ch == '-' || ch == '+' || ch == '.' || (ch >= '0' && ch <= '9')) {
            char* end = nullptr;
            out.push_back(std::strtod(line.c_str() + p, &end));
            p = static_cast<std::size_t>(end - line.c_str());
        } else {
            ++p;
        }
    }
    return out;
}

std::vector<bool> json_bools(const std::string& line, const std::string& key, int count) {
    std::vector<bool> out;
    std::size_t p = line.find("\"" + key + "\"");
    if (p == std::string::npos) return out;
    while (static_cast<int>(out.size()) < count) {
        const std::size_t t = line.find("true", p), f = line.find("false", p);
        if (t == std::string::npos && f == std::string::npos) break;
        out.push_back(t < f);
        p = std::min(t, f) + 4;
    }
    return out;
}

// The [camera] table of the eval sample's config.toml (flat keys only).
bool load_eval_camera(CameraModel& cam) {
    std::ifstream cfg(shared_dir() + "/eval-sample/config.toml");
    if (!cfg) return false;
    std::string line;
    bool in_camera = false;
    while (std::getline(cfg, line)) {
        if (!line.empty() && line[0] == '[') in_camera = line.rfind("[camera]", 0) == 0;
        if (!in_camera) continue;
        const std::size_t eq = line.find('=');
        if (eq == std::string::npos) continue;
        std::string key = line.substr(0, eq);
        key.erase(std::remove(key.begin(), key.end(), ' '), key.end());
        const std::string val = line.substr(eq + 1);
        if (key == "distortion") {
            const std::vector<double> d = json_numbers("\"d\":" + val, "d", 5);
            for (std::size_t k = 0; k < d.size() && k < 5; ++k) cam.distortion[k] = d[k];
        } else if (key == "width") {
            cam.width = std::stoi(val);
        } else if (key == "height") {
            cam.height = std::stoi(val);
        } else if (key == "fx") {
            cam.fx = std::stod(val);
        } else if (key == "fy") {
            cam.fy = std::stod(val);
        } else if (key == "cx") {
            cam.cx = std::stod(val);
        } else if (key == "cy") {
            cam.cy = std::stod(val);
        }
    }
    return true;
}

Transform transform_from_row_major(const std::vector<double>& T) {
    Transform out = Transform::Identity();
    Eigen::Matrix4d M;
    for (int k = 0; k < 16; ++k) M(k / 4, k % 4) = T[static_cast<std::size_t>(k)];
    out.matrix() = M;
    return out;
}

bool read_pgm(const std::string& path, Image& im) {
    std::ifstream f(path, std::ios::binary);
    std::string magic;
    int w = 0, h = 0, maxv = 0;
    if (!(f >> magic >> w >> h >> maxv) || magic != "P5" || maxv != 255) return false;
    f.get();
    im = Image(w, h);
    return static_cast<bool>(f.read(reinterpret_cast<char*>(im.data()), static_cast<std::streamsize>(w) * h));
}

TEST(SyntheticRenderer, TruthAgreesWithEvalSample) {
    CameraModel cam;
    std::ifstream truth(shared_dir() + "/eval-sample/truth.jsonl");
    if (!truth || !load_eval_camera(cam)) GTEST_SKIP() << "no eval-sample (configure with -DTELEAID_SHARED_DIR=DIR)";
    std::string line;
    SyntheticRenderer r(cam, TargetModel{});
    int frames = 0;
    while (std::getline(truth, line)) {
        if (line.find('{') == std::string::npos) continue;
        const std::vector<double> T = json_numbers(line, "T_camera_target", 16);
        const std::vector<double> pts = json_numbers(line, "points_px", 10);
        const std::vector<double> minor = json_numbers(line, "ring_minor_px", 5);
        const std::vector<bool> vis = json_bools(line, "visible", 5);
        ASSERT_EQ(T.size(), 16u);
        ASSERT_EQ(pts.size(), 10u);
        SceneParams s;
        s.T_camera_target = transform_from_row_major(T);
        const RenderTruth t = r.truth(s);
        for (int i = 0; i < kTargetPoints; ++i) {
            if (vis.size() == 5 && !vis[static_cast<std::size_t>(i)]) continue;
            EXPECT_NEAR(t.points_px[static_cast<std::size_t>(i)].x(), pts[static_cast<std::size_t>(2 * i)], 1e-6)
                << line.substr(0, 30);
            EXPECT_NEAR(t.points_px[static_cast<std::size_t>(i)].y(), pts[static_cast<std::size_t>(2 * i + 1)], 1e-6);
            if (minor.size() == 5) {
                EXPECT_NEAR(t.ring_minor_px[static_cast<std::size_t>(i)], minor[static_cast<std::size_t>(i)], 0.01)
                    << line.substr(0, 30);
            }
        }
        if (vis.size() == 5) {
            for (int i = 0; i < kTargetPoints; ++i) {
                EXPECT_EQ(t.visible[static_cast<std::size_t>(i)], vis[static_cast<std::size_t>(i)])
                    << line.substr(0, 30) << " ring " << i;
            }
        }
        ++frames;
    }
    EXPECT_GT(frames, 0);
}

// The independent renderer's frames and ours, at the same poses, put the rings in the same
// place: the darkness centroid of each ring (perspective-biased, the same bias in both) agrees.
// A half-pixel shift, a swapped axis or a mirrored target would show up at once.
TEST(SyntheticRenderer, RingsLandWhereTheEvalSampleHasThem) {
    CameraModel cam;
    std::ifstream truth(shared_dir() + "/eval-sample/truth.jsonl");
    if (!truth || !load_eval_camera(cam)) GTEST_SKIP() << "no eval-sample (configure with -DTELEAID_SHARED_DIR=DIR)";
    const TargetModel tm;
    SyntheticRenderer r(cam, tm);
    Image ours(cam.width, cam.height), theirs;
    std::vector<double> diffs;
    std::string line;
    while (std::getline(truth, line)) {
        if (line.find('{') == std::string::npos) continue;
        const std::size_t q = line.find("\"image\"");
        ASSERT_NE(q, std::string::npos);
        const std::size_t a = line.find('"', line.find(':', q) + 1), b = line.find('"', a + 1);
        ASSERT_TRUE(read_pgm(shared_dir() + "/eval-sample/" + line.substr(a + 1, b - a - 1), theirs));
        ASSERT_EQ(theirs.width(), cam.width);
        SceneParams s;
        s.T_camera_target = transform_from_row_major(json_numbers(line, "T_camera_target", 16));
        s.noise_sigma = 0.0;
        s.clutter = s.decoys = 0;
        const std::vector<double> c = json_numbers(line, "contrast", 1), bl = json_numbers(line, "blur_sigma", 1);
        if (c.size() == 1) s.contrast = c[0];
        if (bl.size() == 1) s.blur_sigma_px = bl[0];
        const RenderTruth t = r.render(s, ours.mutable_view());
        const Eigen::Matrix3d R = s.T_camera_target.linear();
        const Eigen::Vector3d tr = s.T_camera_target.translation();
        for (int i = 0; i < kTargetPoints; ++i) {
            const Eigen::Vector2d pc = t.points_px[static_cast<std::size_t>(i)];
            const Eigen::Vector2d P = tm.points_mm[static_cast<std::size_t>(i)].head<2>();
            // Pixels whose centre sees the card within 15 mm of the ring's centre.
            std::vector<std::pair<int, int>> mask;
            const int u0 = static_cast<int>(pc.x()), v0 = static_cast<int>(pc.y());
            for (int v = std::max(0, v0 - 45); v <= std::min(cam.height - 1, v0 + 45); ++v)
                for (int u = std::max(0, u0 - 45); u <= std::min(cam.width - 1, u0 + 45); ++u) {
                    Eigen::Vector2d xy;
                    if (!cam.normalized_from_pixel(Eigen::Vector2d(u, v), xy)) continue;
                    const Eigen::Vector3d d(xy.x(), xy.y(), 1.0);
                    const Eigen::Vector3d X = R.transpose() * (R.col(2).dot(tr) / R.col(2).dot(d) * d - tr);
                    if ((X.head<2>() - P).norm() < 15.0) mask.emplace_back(u, v);
                }
            ASSERT_GT(mask.size(), 50u);
            std::array<Eigen::Vector2d, 2> cent;
            for (int k = 0; k < 2; ++k) {
                const Image& im = k == 0 ? ours : theirs;
                std::vector<double> vals;
                for (const auto& [u, v] : mask) vals.push_back(im.at(u, v));
                std::nth_element(vals.begin(), vals.begin() + static_cast<std::ptrdiff_t>(vals.size() * 3 / 4),
                                 vals.end());
                const double white = vals[vals.size() * 3 / 4];
                double sw = 0, su = 0, sv = 0;
                for (const auto& [u, v] : mask) {
                    const double w = std::max(0.0, white - im.at(u, v));
                    sw += w;
                    su += w * u;
                    sv += w * v;
                }
                cent[static_cast<std::size_t>(k)] = Eigen::Vector2d(su / sw, sv / sw);
            }
            diffs.push_back((cent[0] - cent[1]).norm());
        }
    }
    ASSERT_GE(diffs.size(), 5u);
    std::sort(diffs.begin(), diffs.end());
    // Their frames carry noise, shading, vignetting and clutter; measured: median 0.022 px.
    EXPECT_LT(diffs[diffs.size() / 2], 0.06);
    EXPECT_LT(diffs[diffs.size() * 9 / 10], 0.3);
}

}  // namespace
}  // namespace teleaid
