// What both synthetic cameras share — the target's (sim/renderer.hpp) and the calibration
// grid's (calib/grid_renderer.hpp): the map from a pixel's ray to the target plane, the per-pixel
// ray tables, the sub-pixel rays of a supersampled pixel, and the finishing of an image of
// radiance (defocus, sensor noise, quantization). Scene content is each renderer's own.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"

namespace teleaid {

// Normalized undistorted ray (x, y, 1) → point (X, Y) of the target plane z = 0 of {S}: the ray
// meets it where X·r1 + Y·r2 + t = s·(x, y, 1), i.e. (X, Y, 1) ∝ H⁻¹ (x, y, 1), H = [r1 r2 t]
// (R = [r1 r2 r3], t from T_camera_target); in front of the camera iff the third component is
// positive.
struct PlaneMap {
    double h[9] = {};
    bool ok = false;  // false: the plane passes through the camera, or the pose is not finite
    explicit PlaneMap(const Transform& T_camera_target) {
        const Eigen::Matrix3d R = T_camera_target.linear();
        const Eigen::Vector3d t = T_camera_target.translation();
        // det [r1 r2 t] = t · (r1 × r2) = t · r3: zero when the plane passes through the camera.
        if (!(std::abs(R.col(2).dot(t)) > 1e-9) || !R.allFinite() || !t.allFinite()) return;
        Eigen::Matrix3d H;
        H.col(0) = R.col(0);
        H.col(1) = R.col(1);
        H.col(2) = t;
        const Eigen::Matrix3d Hi = H.inverse();
        for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) h[3 * r + c] = Hi(r, c);
        ok = Hi.allFinite();
    }
    bool map(double x, double y, double& X, double& Y) const {
        const double c = h[6] * x + h[7] * y + h[8];
        if (!ok || !(c > 0.0)) return false;  // parallel, behind the camera or beyond the horizon
        const double ic = 1.0 / c;
        X = (h[0] * x + h[1] * y + h[2]) * ic;
        Y = (h[3] * x + h[4] * y + h[5]) * ic;
        return std::isfinite(X) && std::isfinite(Y);
    }
};

// The undistorted normalized rays (x, y) of every pixel centre (width × height, row-major) and
// every pixel corner ((width + 1) × (height + 1); corner (i, j) is the pixel point
// (i − ½, j − ½)); NaN where the lens model has none (beyond its fold). Computed once per camera.
struct PixelRays {
    std::vector<float> centres;
    std::vector<float> corners;
    explicit PixelRays(const CameraModel& camera);
};

// The rays of sample points near one pixel centre, whose ray (xc, yc) is known: a linear step
// with the inverse distortion Jacobian at the centre, then one chord-Newton correction against
// the exact forward model (error below 4e-6 px even for k1 = −0.4 in the image corners).
class LocalUndistortion {
public:
    LocalUndistortion(const CameraModel& camera, double xc, double yc) : d_(camera.distortion), xc_(xc), yc_(yc) {
        if (!camera.has_distortion()) return;
        distorted_ = true;
        Eigen::Matrix2d J;
        const Eigen::Vector2d d = camera.distort_normalized(Eigen::Vector2d(xc, yc), J);
        xdc_ = d.x();
        ydc_ = d.y();
        const Eigen::Matrix2d Ji = J.inverse();
        j00_ = Ji(0, 0);
        j01_ = Ji(0, 1);
        j10_ = Ji(1, 0);
        j11_ = Ji(1, 1);
    }
    // (ud, vd): the sample's distorted normalized coordinates ((u − cx)/fx, (v − cy)/fy).
    void ray(double ud, double vd, double& x, double& y) const {
        if (!distorted_) {
            x = ud;
            y = vd;
            return;
        }
        const double ex = ud - xdc_, ey = vd - ydc_;
        x = xc_ + j00_ * ex + j01_ * ey;
        y = yc_ + j10_ * ex + j11_ * ey;
        const double r2 = x * x + y * y;
        const double radial = 1.0 + r2 * (d_[0] + r2 * (d_[1] + r2 * d_[4]));
        const double rx = x * radial + 2.0 * d_[2] * x * y + d_[3] * (r2 + 2.0 * x * x) - ud;
        const double ry = y * radial + d_[2] * (r2 + 2.0 * y * y) + 2.0 * d_[3] * x * y - vd;
        x -= j00_ * rx + j01_ * ry;
        y -= j10_ * rx + j11_ * ry;
    }

private:
    const std::array<double, 5>& d_;  // plumb_bob k1, k2, p1, p2, k3
    double xc_, yc_, xdc_ = 0.0, ydc_ = 0.0;
    double j00_ = 1.0, j01_ = 0.0, j10_ = 0.0, j11_ = 1.0;
    bool distorted_ = false;
};

// The N×N sample positions of a supersampled pixel: offsets (k + ½)/N − ½ from its centre on
// each axis, N = requested clamped to 1..max_n (max_n ≤ kMaxSamplesPerAxis).
inline constexpr int kMaxSamplesPerAxis = 32;
struct PixelSamples {
    int n = 1;
    std::array<double, kMaxSamplesPerAxis> offsets{};
    double inv_count = 1.0;  // 1 / N²
    PixelSamples(int requested, int max_n) {
        n = std::clamp(requested, 1, std::clamp(max_n, 1, kMaxSamplesPerAxis));
        for (int k = 0; k < n; ++k) offsets[static_cast<std::size_t>(k)] = (k + 0.5) / n - 0.5;
        inv_count = 1.0 / (n * n);
    }
};

// Uneven light across the image: a linear ramp from −1 to 1 along `direction` (radians, from u
// towards v) over the image; light × (1 + shading · ramp).
struct ImageRamp {
    double cs, sn;          // the direction
    double half_w, half_h;  // the image centre, px
    double scale;           // shading / the ramp's half extent
    ImageRamp(int width, int height, double shading, double direction)
        : cs(std::cos(direction)), sn(std::sin(direction)), half_w(0.5 * (width - 1)), half_h(0.5 * (height - 1)) {
        const double extent = std::abs(cs) * half_w + std::abs(sn) * half_h;
        scale = extent > 0.0 ? shading / extent : 0.0;
    }
    double factor(int i, int j) const { return 1.0 + scale * ((i - half_w) * cs + (j - half_h) * sn); }
};

// The largest defocus kernel radius (px) either renderer allows.
inline constexpr int kMaxDefocusRadiusPx = 64;

// Defocus: a separable Gaussian of σ = sigma_px (σ at most max_radius_px / 3; no blur below
// σ 0.05), border clamp, in place on `image` (width × height floats). Taps below 1e-9 of the
// centre's are dropped (at σ ≈ 0.1 they are denormal floats: slow, and below a grey level's
// rounding). `tmp` holds width × height floats, `line` width + 2 · max_radius_px.
void defocus_gaussian(float* image, int width, int height, double sigma_px, int max_radius_px, float* tmp,
                      float* line);

// Sensor noise, rounding, clamping: out = clamp(round(radiance + noise_sigma · N(0, 1)), 0, 255),
// the noise drawn from stream 2 of `seed` (derive_seed) pixel by pixel in row order; NaN
// radiance gives 0. `radiance` is out.width × out.height, row-major.
void quantize_with_noise(const float* radiance, double noise_sigma, std::uint64_t seed, MutableImageView out);

}  // namespace teleaid
