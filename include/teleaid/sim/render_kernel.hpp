// What both synthetic cameras share — the target's (sim/renderer.hpp) and the calibration
// grid's (calib/grid_renderer.hpp): the map from a pixel's ray to the target plane, the per-pixel
// ray tables, the footprint of a pixel on the plane, the mean over a supersampled pixel, the
// truth's outline points, and the finishing of an image of radiance (defocus, sensor noise,
// quantization). Scene content is each renderer's own.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "teleaid/geometry/camera_model.hpp"
#include "teleaid/geometry/transform.hpp"
#include "teleaid/image/image.hpp"
#include "teleaid/sim/rng.hpp"

namespace teleaid {

inline constexpr double kSimPi = 3.14159265358979323846;

// Throws std::invalid_argument ("<who>: output must be camera.width x camera.height") unless
// `out` is an image of the camera's size.
void require_camera_sized(const CameraModel& camera, const MutableImageView& out, const char* who);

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
    int width = 0, height = 0;
    std::vector<float> centres;
    std::vector<float> corners;
    explicit PixelRays(const CameraModel& camera);
};

// The plane points of `count` rays (x, y pairs as in PixelRays) into `dst` (X, Y pairs):
// (NaN, +∞) where the ray misses the plane, (NaN, NaN) where there is no ray (beyond the fold).
template <class Coordinate>
void map_rays_to_plane(const float* rays, int count, const PlaneMap& pm, Coordinate* dst) {
    const Coordinate nan = std::numeric_limits<Coordinate>::quiet_NaN();
    for (int i = 0; i < count; ++i) {
        double X, Y;
        if (!std::isnan(rays[2 * i]) && pm.map(rays[2 * i], rays[2 * i + 1], X, Y)) {
            dst[2 * i] = static_cast<Coordinate>(X);
            dst[2 * i + 1] = static_cast<Coordinate>(Y);
        } else {
            dst[2 * i] = nan;
            dst[2 * i + 1] = std::isnan(rays[2 * i]) ? nan : std::numeric_limits<Coordinate>::infinity();
        }
    }
}

// The plane point of the centre of a pixel drawn at random (its u, then its v, from `rng`);
// false where that pixel has no ray or its ray misses the plane. How both renderers place
// things on the panel where the camera sees them.
inline bool random_pixel_plane_point(Rng& rng, const PixelRays& rays, const PlaneMap& pm, double& X, double& Y) {
    const int i = rng.below(rays.width), j = rng.below(rays.height);
    const std::size_t k = 2 * (static_cast<std::size_t>(j) * rays.width + i);
    return !std::isnan(rays.centres[k]) && pm.map(rays.centres[k], rays.centres[k + 1], X, Y);
}

// The radius of a disk about a pixel centre's plane point (X, Y) that holds the pixel's whole
// footprint on the plane, from its four corners' plane points (00 top left, 10 top right, 01
// bottom left, 11 bottom right): the farthest corner and a quarter more, twice the map's
// curvature over the pixel (the edge vectors' change and the centre's offset from the corners'
// mean, all zero for an affine map), and `rounding_margin` relative to the coordinates' size.
struct PixelCornersOnPlane {
    double x00, y00, x10, y10, x01, y01, x11, y11;
};
inline double footprint_radius(const PixelCornersOnPlane& p, double X, double Y, double rounding_margin) {
    const auto norm = [](double x, double y) { return std::sqrt(x * x + y * y); };  // std::hypot is slow
    const double d2 = std::max(std::max((p.x00 - X) * (p.x00 - X) + (p.y00 - Y) * (p.y00 - Y),
                                        (p.x10 - X) * (p.x10 - X) + (p.y10 - Y) * (p.y10 - Y)),
                               std::max((p.x01 - X) * (p.x01 - X) + (p.y01 - Y) * (p.y01 - Y),
                                        (p.x11 - X) * (p.x11 - X) + (p.y11 - Y) * (p.y11 - Y)));
    const double curvature =
        norm((p.x10 - p.x00) - (p.x11 - p.x01), (p.y10 - p.y00) - (p.y11 - p.y01)) +
        norm((p.x01 - p.x00) - (p.x11 - p.x10), (p.y01 - p.y00) - (p.y11 - p.y10)) +
        4.0 * norm(0.25 * (p.x00 + p.x10 + p.x01 + p.x11) - X, 0.25 * (p.y00 + p.y10 + p.y01 + p.y11) - Y);
    return 1.25 * std::sqrt(d2) + 2.0 * curvature + rounding_margin * (1.0 + std::abs(X) + std::abs(Y));
}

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

// A supersampled pixel (i, j): the mean of reflectance(X, Y) over its samples' plane points,
// `miss` for a sample whose ray misses the plane. Each sample's ray comes from the centre's ray
// (xc, yc) by LocalUndistortion: for pixels whose centre and corners all meet the plane.
template <class Reflectance>
double pixel_mean_near_centre(const CameraModel& camera, const PixelSamples& samples, const PlaneMap& pm, int i, int j,
                              double xc, double yc, double miss, const Reflectance& reflectance) {
    const LocalUndistortion local(camera, xc, yc);
    double sum = 0.0;
    for (int sy = 0; sy < samples.n; ++sy) {
        const double vd = (j + samples.offsets[static_cast<std::size_t>(sy)] - camera.cy) / camera.fy;
        for (int sx = 0; sx < samples.n; ++sx) {
            const double ud = (i + samples.offsets[static_cast<std::size_t>(sx)] - camera.cx) / camera.fx;
            double x, y;
            local.ray(ud, vd, x, y);
            double X, Y;
            sum += pm.map(x, y, X, Y) ? reflectance(X, Y) : miss;
        }
    }
    return sum * samples.inv_count;
}

// The same mean by the careful path: the full inverse lens model per sample (pixels at the
// lens's fold or touching the plane's horizon, where the local step does not hold).
template <class Reflectance>
double pixel_mean_exact(const CameraModel& camera, const PixelSamples& samples, const PlaneMap& pm, int i, int j,
                        double miss, const Reflectance& reflectance) {
    double sum = 0.0;
    Eigen::Vector2d xy;
    for (int sy = 0; sy < samples.n; ++sy)
        for (int sx = 0; sx < samples.n; ++sx) {
            const Eigen::Vector2d uv(i + samples.offsets[static_cast<std::size_t>(sx)],
                                     j + samples.offsets[static_cast<std::size_t>(sy)]);
            double X, Y;
            const bool hit = camera.normalized_from_pixel(uv, xy) && xy.allFinite() && pm.map(xy.x(), xy.y(), X, Y);
            sum += hit ? reflectance(X, Y) : miss;
        }
    return sum * samples.inv_count;
}

// Point k of n on the circle of radius r about P on the target plane, in the camera frame (the
// truth's outline of a ring).
inline Eigen::Vector3d circle_point_in_camera(const Transform& T_camera_target, const Eigen::Vector3d& P, double r,
                                              int k, int n) {
    const double a = 2.0 * kSimPi * k / n;
    return T_camera_target * (P + Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.0));
}

// Whether the image point uv, the projection of the normalized ray xn, is seen: at least 1 px
// inside the image and, with distortion, not beyond the lens's fold (where a point can project
// back into the image).
inline bool seen_in_image(const CameraModel& camera, const Eigen::Vector2d& xn, const Eigen::Vector2d& uv) {
    if (!(uv.x() >= 1.0 && uv.x() <= camera.width - 2.0 && uv.y() >= 1.0 && uv.y() <= camera.height - 2.0))
        return false;
    if (!camera.has_distortion()) return true;
    Eigen::Vector2d back;
    return camera.normalized_from_pixel(uv, back) && (back - xn).norm() < 1e-7;
}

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
void defocus_gaussian(float* image, int width, int height, double sigma_px, int max_radius_px, float* tmp, float* line);
// The floats defocus_gaussian's `line` needs for an image of width × height (either axis).
inline std::size_t defocus_line_floats(int width, int height, int max_radius_px) {
    return static_cast<std::size_t>(std::max(width, height)) + 2 * static_cast<std::size_t>(max_radius_px) + 2;
}

// Sensor noise, rounding, clamping: out = clamp(round(radiance + noise_sigma · N(0, 1)), 0, 255),
// the noise drawn from stream 2 of `seed` (derive_seed) pixel by pixel in row order; NaN
// radiance gives 0. `radiance` is out.width × out.height, row-major.
void quantize_with_noise(const float* radiance, double noise_sigma, std::uint64_t seed, MutableImageView out);

}  // namespace teleaid
