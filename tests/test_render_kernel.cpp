// The synthetic cameras' shared kernel (sim/render_kernel.hpp, sim/rng.hpp): the plane map, the
// ray tables, sub-sample rays, defocus and quantization, and the generator's determinism.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/sim/render_kernel.hpp"
#include "teleaid/sim/rng.hpp"

namespace teleaid {
namespace {

CameraModel lens_camera() {
    CameraModel cam;
    cam.width = 160;
    cam.height = 120;
    cam.fx = 150.0;
    cam.fy = 151.0;
    cam.cx = 80.3;
    cam.cy = 59.1;
    cam.distortion = {-0.25, 0.08, 0.0005, -0.0003, 0.0};
    return cam;
}

TEST(RenderKernel, PlaneMapInvertsTheProjectionOfPlanePoints) {
    const Transform T = make_transform(rotation_from_pitch_yaw_roll({0.4, -0.3, 0.2}), Eigen::Vector3d(10, -5, 400));
    const PlaneMap pm(T);
    ASSERT_TRUE(pm.ok);
    for (const Eigen::Vector3d& P :
         {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(80, -30, 0), Eigen::Vector3d(-55, 41, 0)}) {
        const Eigen::Vector3d Pc = T * P;
        double X = 0.0, Y = 0.0;
        ASSERT_TRUE(pm.map(Pc.x() / Pc.z(), Pc.y() / Pc.z(), X, Y));
        EXPECT_NEAR(X, P.x(), 1e-9);
        EXPECT_NEAR(Y, P.y(), 1e-9);
    }
    // A steep plane has a horizon: rays on one side of it meet the plane, on the other its
    // extension behind the camera (no point).
    double X = 0.0, Y = 0.0;
    const PlaneMap steep(make_transform(rotation_from_pitch_yaw_roll({1.4, 0.0, 0.0}), Eigen::Vector3d(0, 0, 400)));
    EXPECT_NE(steep.map(0.0, -3.0, X, Y), steep.map(0.0, 3.0, X, Y));
}

TEST(RenderKernel, PlaneMapRefusesAPlaneThroughTheCameraAndNonFinitePoses) {
    // The plane z = 0 of {S} contains the camera centre when t lies in it.
    EXPECT_FALSE(
        PlaneMap(make_transform(rotation_from_pitch_yaw_roll({1.5707963267948966, 0, 0}), Eigen::Vector3d(0, 0, 0)))
            .ok);
    Transform bad = Transform::Identity();
    bad.translation() = Eigen::Vector3d(0, 0, std::numeric_limits<double>::quiet_NaN());
    const PlaneMap pm(bad);
    double X = 0.0, Y = 0.0;
    EXPECT_FALSE(pm.ok);
    EXPECT_FALSE(pm.map(0.0, 0.0, X, Y));
}

TEST(RenderKernel, PixelRaysProjectBackToTheirPixels) {
    const CameraModel cam = lens_camera();
    const PixelRays rays(cam);
    ASSERT_EQ(rays.centres.size(), 2u * 160 * 120);
    ASSERT_EQ(rays.corners.size(), 2u * 161 * 121);
    for (const auto& [i, j] : {std::pair{0, 0}, std::pair{80, 60}, std::pair{159, 119}, std::pair{3, 110}}) {
        const std::size_t k = 2 * (static_cast<std::size_t>(j) * 160 + i);
        const Eigen::Vector2d uv = cam.pixel_from_normalized(Eigen::Vector2d(rays.centres[k], rays.centres[k + 1]));
        EXPECT_NEAR(uv.x(), i, 1e-4);  // float storage
        EXPECT_NEAR(uv.y(), j, 1e-4);
        const std::size_t c = 2 * (static_cast<std::size_t>(j) * 161 + i);
        const Eigen::Vector2d corner = cam.pixel_from_normalized(Eigen::Vector2d(rays.corners[c], rays.corners[c + 1]));
        EXPECT_NEAR(corner.x(), i - 0.5, 1e-4);
        EXPECT_NEAR(corner.y(), j - 0.5, 1e-4);
    }
}

TEST(RenderKernel, LocalUndistortionMatchesTheExactInverseAcrossAPixel) {
    const CameraModel cam = lens_camera();
    for (const Eigen::Vector2d& centre : {Eigen::Vector2d(2, 3), Eigen::Vector2d(80, 60), Eigen::Vector2d(157, 116)}) {
        Eigen::Vector2d xc;
        ASSERT_TRUE(cam.normalized_from_pixel(centre, xc));
        const LocalUndistortion local(cam, xc.x(), xc.y());
        for (const double du : {-0.47, 0.0, 0.31})
            for (const double dv : {-0.44, 0.12, 0.47}) {
                const Eigen::Vector2d uv = centre + Eigen::Vector2d(du, dv);
                double x = 0.0, y = 0.0;
                local.ray((uv.x() - cam.cx) / cam.fx, (uv.y() - cam.cy) / cam.fy, x, y);
                const Eigen::Vector2d back = cam.pixel_from_normalized(Eigen::Vector2d(x, y));
                EXPECT_NEAR(back.x(), uv.x(), 4e-6);
                EXPECT_NEAR(back.y(), uv.y(), 4e-6);
            }
    }
}

TEST(RenderKernel, DefocusKeepsFlatImagesAndTheSumAndSpreadsAnImpulse) {
    const int W = 31, H = 21;
    std::vector<float> img(W * H, 0.0f), tmp(W * H), line(W + 2 * kMaxDefocusRadiusPx);
    img[10 * W + 15] = 1000.0f;
    defocus_gaussian(img.data(), W, H, 1.5, kMaxDefocusRadiusPx, tmp.data(), line.data());
    EXPECT_NEAR(std::accumulate(img.begin(), img.end(), 0.0), 1000.0, 1e-2);
    EXPECT_GT(img[10 * W + 15], img[10 * W + 16]);
    EXPECT_NEAR(img[10 * W + 14], img[10 * W + 16], 1e-4);  // symmetric
    EXPECT_GT(img[13 * W + 15], 0.0f);                      // reaches 3 rows away
    std::vector<float> flat(W * H, 87.5f);
    defocus_gaussian(flat.data(), W, H, 4.0, kMaxDefocusRadiusPx, tmp.data(), line.data());
    for (const float v : flat) ASSERT_NEAR(v, 87.5f, 1e-3);
}

TEST(RenderKernel, DefocusBelowATenthOfAPixelIsNone) {
    const int W = 9, H = 7;
    std::vector<float> img(W * H), tmp(W * H), line(W + 2 * kMaxDefocusRadiusPx);
    for (int k = 0; k < W * H; ++k) img[k] = static_cast<float>((k * 37) % 251);
    const std::vector<float> before = img;
    defocus_gaussian(img.data(), W, H, 0.1, kMaxDefocusRadiusPx, tmp.data(), line.data());
    EXPECT_EQ(img, before);
    // The radius cap bounds the kernel: σ 30 with a 3 px cap is σ 1.
    std::vector<float> a(W * H, 0.0f), b(W * H, 0.0f);
    a[3 * W + 4] = b[3 * W + 4] = 100.0f;
    defocus_gaussian(a.data(), W, H, 30.0, 3, tmp.data(), line.data());
    defocus_gaussian(b.data(), W, H, 1.0, 3, tmp.data(), line.data());
    EXPECT_EQ(a, b);
}

TEST(RenderKernel, PixelSamplesAreAnEvenGridInsideThePixel) {
    const PixelSamples four(4, 16);
    ASSERT_EQ(four.n, 4);
    EXPECT_DOUBLE_EQ(four.offsets[0], -0.375);
    EXPECT_DOUBLE_EQ(four.offsets[3], 0.375);
    EXPECT_DOUBLE_EQ(four.offsets[2] - four.offsets[1], 0.25);
    EXPECT_DOUBLE_EQ(four.inv_count, 1.0 / 16.0);
    EXPECT_EQ(PixelSamples(40, 16).n, 16);  // the renderer's cap
    EXPECT_EQ(PixelSamples(0, 16).n, 1);    // at least the centre
    EXPECT_DOUBLE_EQ(PixelSamples(0, 16).offsets[0], 0.0);
    EXPECT_EQ(PixelSamples(99, 99).n, kMaxSamplesPerAxis);
}

TEST(RenderKernel, ImageRampRunsFromMinusOneToOneAcrossTheImage) {
    const ImageRamp along_u(101, 51, 0.2, 0.0);
    EXPECT_DOUBLE_EQ(along_u.factor(0, 7), 0.8);
    EXPECT_DOUBLE_EQ(along_u.factor(50, 40), 1.0);
    EXPECT_DOUBLE_EQ(along_u.factor(100, 0), 1.2);
    // Diagonal: the extreme corners reach ±shading, the centre none.
    const ImageRamp diagonal(101, 51, 0.3, 0.7);
    EXPECT_NEAR(diagonal.factor(0, 0), 0.7, 1e-12);
    EXPECT_NEAR(diagonal.factor(100, 50), 1.3, 1e-12);
    EXPECT_NEAR(diagonal.factor(50, 25), 1.0, 1e-12);
    EXPECT_DOUBLE_EQ(ImageRamp(1, 1, 0.5, 0.0).factor(0, 0), 1.0);  // a single pixel: no ramp
}

TEST(RenderKernel, QuantizeRoundsClampsMapsNanToZeroAndNoiseIsSeeded) {
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const std::vector<float> radiance{-4.0f, 0.49f, 0.5f, 127.4f, 254.6f, 300.0f, nan, 12.0f};
    Image out(8, 1);
    quantize_with_noise(radiance.data(), 0.0, 1, out.mutable_view());
    const std::uint8_t* p = out.view().row(0);
    EXPECT_EQ(std::vector<int>(p, p + 8), (std::vector<int>{0, 0, 1, 127, 255, 255, 0, 12}));
    const std::vector<float> grey(64 * 64, 128.0f);
    Image a(64, 64), b(64, 64), c(64, 64);
    quantize_with_noise(grey.data(), 3.0, 5, a.mutable_view());
    quantize_with_noise(grey.data(), 3.0, 5, b.mutable_view());
    quantize_with_noise(grey.data(), 3.0, 6, c.mutable_view());
    double sum = 0.0, sum2 = 0.0;
    int same_ab = 0, same_ac = 0;
    for (int j = 0; j < 64; ++j)
        for (int i = 0; i < 64; ++i) {
            const double v = a.view().row(j)[i];
            sum += v;
            sum2 += v * v;
            same_ab += a.view().row(j)[i] == b.view().row(j)[i];
            same_ac += a.view().row(j)[i] == c.view().row(j)[i];
        }
    EXPECT_EQ(same_ab, 64 * 64);
    EXPECT_LT(same_ac, 64 * 64 / 2);
    const double mean = sum / (64 * 64), sd = std::sqrt(sum2 / (64 * 64) - mean * mean);
    EXPECT_NEAR(mean, 128.0, 0.3);
    EXPECT_NEAR(sd, 3.0, 0.2);
}

TEST(RenderKernel, RngIsTheDocumentedXoshiroStream) {
    // splitmix64 from 0: the reference sequence's first value.
    std::uint64_t x = 0;
    EXPECT_EQ(splitmix64(x), 0xE220A8397B1DCDAFull);
    Rng a(42), b(42);
    for (int k = 0; k < 100; ++k) ASSERT_EQ(a.next(), b.next());
    Rng r(7);
    for (int k = 0; k < 1000; ++k) {
        const double u = r.uniform();
        ASSERT_GE(u, 0.0);
        ASSERT_LT(u, 1.0);
        const int n = r.below(5);
        ASSERT_GE(n, 0);
        ASSERT_LT(n, 5);
        const int m = r.integer(-2, 2);
        ASSERT_GE(m, -2);
        ASSERT_LE(m, 2);
    }
    EXPECT_NE(derive_seed(1, 1), derive_seed(1, 2));
    EXPECT_NE(derive_seed(1, 1), derive_seed(2, 1));
}

TEST(RenderKernel, FootprintRadiusHoldsTheCornersAndIsTheirDistanceForAnAffineMap) {
    // An affine map (a unit square scaled by 2): no curvature, so the radius is 1.25 × the
    // farthest corner plus the rounding margin.
    const PixelCornersOnPlane sq{-1.0, -1.0, 1.0, -1.0, -1.0, 1.0, 1.0, 1.0};
    EXPECT_DOUBLE_EQ(footprint_radius(sq, 0.0, 0.0, 0.0), 1.25 * std::sqrt(2.0));
    EXPECT_DOUBLE_EQ(footprint_radius(sq, 0.0, 0.0, 1e-6), 1.25 * std::sqrt(2.0) + 1e-6);
    // A bent quadrilateral: the curvature widens the disk beyond its corners.
    const PixelCornersOnPlane bent{-1.0, -1.0, 1.0, -1.0, -1.2, 1.0, 1.4, 1.1};
    EXPECT_GT(footprint_radius(bent, 0.0, 0.0, 0.0), 1.25 * std::hypot(1.4, 1.1));
}

TEST(RenderKernel, RaysMapToThePlaneOrSayWhyNot) {
    const Transform T = make_transform(rotation_from_pitch_yaw_roll({0.3, 0.0, 0.0}), Eigen::Vector3d(0, 0, 400));
    const PlaneMap pm(T);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    // A ray that meets the plane, one beyond its horizon (far down: the plane tilts away), none.
    const float rays[6] = {0.01f, -0.02f, 0.0f, 50.0f, nan, nan};
    double out[6];
    map_rays_to_plane(rays, 3, pm, out);
    double X = 0.0, Y = 0.0;
    ASSERT_TRUE(pm.map(rays[0], rays[1], X, Y));
    EXPECT_EQ(out[0], X);
    EXPECT_EQ(out[1], Y);
    EXPECT_TRUE(std::isnan(out[2]));
    EXPECT_EQ(out[3], std::numeric_limits<double>::infinity());
    EXPECT_TRUE(std::isnan(out[4]));
    EXPECT_TRUE(std::isnan(out[5]));
}

TEST(RenderKernel, ARandomPixelsPlanePointIsWhereItsCentreRaySees) {
    const CameraModel cam = lens_camera();
    const PixelRays rays(cam);
    const PlaneMap pm(make_transform(Eigen::Matrix3d::Identity(), Eigen::Vector3d(0, 0, 300)));
    Rng a(5), b(5);
    for (int n = 0; n < 20; ++n) {
        double X = 0.0, Y = 0.0;
        ASSERT_TRUE(random_pixel_plane_point(a, rays, pm, X, Y));
        const int i = b.below(cam.width), j = b.below(cam.height);  // the same draws: u, then v
        Eigen::Vector2d xy;
        ASSERT_TRUE(cam.normalized_from_pixel(Eigen::Vector2d(i, j), xy));
        EXPECT_NEAR(X, 300.0 * xy.x(), 1e-3);
        EXPECT_NEAR(Y, 300.0 * xy.y(), 1e-3);
    }
}

}  // namespace
}  // namespace teleaid
