// The calibration grid's synthetic camera (grid_renderer.hpp).
//
// Every sample position (u, v) of the distorted image maps to its undistorted normalized ray
// (x, y, 1), which meets the target plane z = 0 through the inverse of H = [r1 r2 t]. A pixel is
// the mean of N×N samples over its square when a shape boundary passes within its footprint on
// the plane (a disk around the centre's plane point, from the corners' plane points with a margin
// for the map's curvature); elsewhere every sample has the centre's value exactly. The plane map,
// the ray tables, the sub-sample rays and the finishing (defocus, noise, quantization) are the
// synthetic cameras' shared kernel (sim/render_kernel.hpp).
#include "teleaid/calib/grid_renderer.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <Eigen/LU>

#include "teleaid/sim/rng.hpp"

namespace teleaid {
namespace {

constexpr double kPi = kSimPi;
constexpr int kMaxSupersample = 16;
constexpr int kMaxBlurRadius = 24;
constexpr int kOutlinePoints = 48;

inline double norm2(double x, double y) { return std::sqrt(x * x + y * y); }  // std::hypot is slow

// A CCC on the panel: a white square (half size `half`, rotated) with a ring at its centre.
struct Decoy {
    double x = 0, y = 0, cs = 1, sn = 0, half = 0, ro = 0, ri = 0;
};

// What the plane looks like: the card with the grid, the decoys, the panel.
class Plane {
public:
    Plane(const GridTarget& t, double margin, bool grid_present, double ink, double panel)
        : t_(t), grid_(grid_present), ink_(ink), panel_(panel) {
        x0_ = t.nominal_point(0, 0).x() - margin;
        y0_ = t.nominal_point(0, 0).y() - margin;
        x1_ = t.nominal_point(t.rows - 1, t.cols - 1).x() + margin;
        y1_ = t.nominal_point(t.rows - 1, t.cols - 1).y() + margin;
        gx0_ = t.nominal_point(0, 0).x();
        gy0_ = t.nominal_point(0, 0).y();
    }
    std::vector<Decoy> decoys;

    double card_distance(double X, double Y) const {
        const double dx = std::max({x0_ - X, 0.0, X - x1_}), dy = std::max({y0_ - Y, 0.0, Y - y1_});
        return std::sqrt(dx * dx + dy * dy);
    }
    double reflectance(double X, double Y) const {
        if (grid_ && X >= x0_ && X <= x1_ && Y >= y0_ && Y <= y1_) {
            int id = -1;
            double d2 = 0.0;
            nearest_circle(X, Y, id, d2);
            if (id >= 0) {
                const double ro = 0.5 * t_.outer_diameters_mm[static_cast<std::size_t>(id)];
                const double ri = 0.5 * t_.inner_diameters_mm[static_cast<std::size_t>(id)];
                if (d2 <= ro * ro && d2 >= ri * ri) return ink_;
            }
            return 1.0;
        }
        for (const Decoy& d : decoys) {
            const double dx = X - d.x, dy = Y - d.y;
            const double lx = d.cs * dx + d.sn * dy, ly = -d.sn * dx + d.cs * dy;
            if (std::abs(lx) > d.half || std::abs(ly) > d.half) continue;
            const double r2 = dx * dx + dy * dy;
            return (r2 <= d.ro * d.ro && r2 >= d.ri * d.ri) ? ink_ : 1.0;
        }
        return panel_;
    }
    // Distance from (X, Y) to the nearest edge of anything drawn.
    double boundary_distance(double X, double Y) const {
        double best = std::numeric_limits<double>::infinity();
        if (grid_) {
            const double ex = std::min(std::abs(X - x0_), std::abs(X - x1_)),
                         ey = std::min(std::abs(Y - y0_), std::abs(Y - y1_));
            const bool in_x = X >= x0_ && X <= x1_, in_y = Y >= y0_ && Y <= y1_;
            if (in_x && in_y)
                best = std::min(ex, ey);
            else if (in_x)
                best = ey;
            else if (in_y)
                best = ex;
            else
                best = std::sqrt(ex * ex + ey * ey);
            int c, r;
            const bool near_rim = cell_of(X, Y, c, r);
            for (int rr = std::max(0, r - near_rim); rr <= std::min(t_.rows - 1, r + near_rim); ++rr)
                for (int cc = std::max(0, c - near_rim); cc <= std::min(t_.cols - 1, c + near_rim); ++cc) {
                    const std::size_t id = static_cast<std::size_t>(t_.id(rr, cc));
                    const Eigen::Vector3d& p = t_.points_mm[id];
                    const double d = std::sqrt((X - p.x()) * (X - p.x()) + (Y - p.y()) * (Y - p.y()));
                    best = std::min({best, std::abs(d - 0.5 * t_.outer_diameters_mm[id]),
                                     std::abs(d - 0.5 * t_.inner_diameters_mm[id])});
                }
        }
        for (const Decoy& d : decoys) {
            const double dx = X - d.x, dy = Y - d.y;
            const double lx = d.cs * dx + d.sn * dy, ly = -d.sn * dx + d.cs * dy;
            const double qx = std::abs(lx) - d.half, qy = std::abs(ly) - d.half;
            const double box = (qx > 0.0 || qy > 0.0) ? norm2(std::max(qx, 0.0), std::max(qy, 0.0)) : -std::max(qx, qy);
            const double r = norm2(dx, dy);
            best = std::min({best, box, std::abs(r - d.ro), std::abs(r - d.ri)});
        }
        return best;
    }

private:
    // The grid cell whose nominal centre is nearest; true when (X, Y) lies far enough from it
    // (≥ 0.3 pitch) that a neighbour's circle could reach it (centres sit within 0.1 pitch of
    // nominal, outer radii ≤ 0.45 pitch) and the 3×3 cells must be searched.
    bool cell_of(double X, double Y, int& c, int& r) const {
        const double fc = (X - gx0_) / t_.pitch_mm, fr = (Y - gy0_) / t_.pitch_mm;
        c = std::clamp(static_cast<int>(std::floor(fc + 0.5)), 0, t_.cols - 1);
        r = std::clamp(static_cast<int>(std::floor(fr + 0.5)), 0, t_.rows - 1);
        const double dc = fc - c, dr = fr - r;
        return dc * dc + dr * dr >= 0.09;
    }
    void nearest_circle(double X, double Y, int& id, double& d2) const {
        int c, r;
        const int n = cell_of(X, Y, c, r) ? 1 : 0;
        id = -1;
        d2 = std::numeric_limits<double>::infinity();
        for (int rr = std::max(0, r - n); rr <= std::min(t_.rows - 1, r + n); ++rr)
            for (int cc = std::max(0, c - n); cc <= std::min(t_.cols - 1, c + n); ++cc) {
                const Eigen::Vector3d& p = t_.points_mm[static_cast<std::size_t>(t_.id(rr, cc))];
                const double e = (X - p.x()) * (X - p.x()) + (Y - p.y()) * (Y - p.y());
                if (e < d2) {
                    d2 = e;
                    id = t_.id(rr, cc);
                }
            }
    }
    const GridTarget& t_;
    bool grid_;
    double ink_, panel_;
    double x0_, y0_, x1_, y1_, gx0_, gy0_;
};

double card_margin(const GridScene& s, const GridTarget& t) {
    return s.card_margin_mm >= 0.0 ? s.card_margin_mm : t.pitch_mm;
}

// Decoys at the plane points of random pixels, clear of the card and of each other.
void place_decoys(const GridScene& scene, const GridTarget& t, const PixelRays& rays, const PlaneMap& pm,
                  Plane& plane) {
    Rng rng(derive_seed(scene.seed, 1));
    const double gap = 0.25 * t.pitch_mm;
    for (int n = 0; n < std::clamp(scene.decoys, 0, 32); ++n) {
        Decoy d;
        const std::size_t kind = static_cast<std::size_t>(n) % t.kind_ratio_sq.size();
        d.ro = 0.5 * t.ring_outer_diameter_mm * rng.uniform(0.9, 1.1);
        d.ri = d.ro / std::sqrt(t.kind_ratio_sq[kind]);
        d.half = 0.8 * t.pitch_mm;
        const double a = rng.uniform(0.0, kPi);
        d.cs = std::cos(a);
        d.sn = std::sin(a);
        for (int tries = 0; tries < 64; ++tries) {
            double X, Y;
            if (!random_pixel_plane_point(rng, rays, pm, X, Y)) continue;
            if (scene.grid_present && plane.card_distance(X, Y) < d.half * std::sqrt(2.0) + gap) continue;
            bool clear = true;
            for (const Decoy& o : plane.decoys)
                clear = clear && norm2(X - o.x, Y - o.y) > (d.half + o.half) * std::sqrt(2.0) + gap;
            if (!clear) continue;
            d.x = X;
            d.y = Y;
            plane.decoys.push_back(d);
            break;
        }
    }
}

}  // namespace

GridRenderer::GridRenderer(const CameraModel& camera, const GridTarget& target)
    : camera_(camera), target_(target), rays_(camera) {
    const int W = camera_.width, H = camera_.height;
    if (W <= 0 || H <= 0) throw std::invalid_argument("GridRenderer: empty camera");
    if (target_.kind_ratio_sq.empty())
        throw std::invalid_argument("GridRenderer: target not finished (finish_grid_target)");
    radiance_.assign(static_cast<std::size_t>(W) * H, 0.0f);
    scratch_.assign(static_cast<std::size_t>(W) * H + defocus_line_floats(W, H, kMaxBlurRadius), 0.0f);
}

GridTruth GridRenderer::truth(const GridScene& scene) const {
    GridTruth out;
    out.T_camera_target = scene.T_camera_target;
    const std::size_t n = static_cast<std::size_t>(target_.size());
    out.points_px.assign(n, Eigen::Vector2d::Constant(std::numeric_limits<double>::quiet_NaN()));
    out.visible.assign(n, 0);
    if (!scene.grid_present) return out;
    for (std::size_t i = 0; i < n; ++i) {
        const Eigen::Vector3d& P = target_.points_mm[i];
        const Eigen::Vector3d Pc = scene.T_camera_target * P;
        if (!(Pc.z() > 0.0)) continue;
        out.points_px[i] = camera_.project(Pc);
        bool visible = true;
        const double ro = 0.5 * target_.outer_diameters_mm[i];
        for (int k = 0; k < kOutlinePoints && visible; ++k) {
            const Eigen::Vector3d Q = circle_point_in_camera(scene.T_camera_target, P, ro, k, kOutlinePoints);
            if (!(Q.z() > 0.0)) {
                visible = false;
                break;
            }
            const Eigen::Vector2d xn(Q.x() / Q.z(), Q.y() / Q.z());
            visible = seen_in_image(camera_, xn, camera_.pixel_from_normalized(xn));
        }
        out.visible[i] = visible ? 1 : 0;
        out.visible_count += visible ? 1 : 0;
    }
    return out;
}

GridTruth GridRenderer::render(const GridScene& scene, MutableImageView out) {
    const int W = camera_.width, H = camera_.height;
    require_camera_sized(camera_, out, "GridRenderer::render");
    GridTruth result = truth(scene);
    const PlaneMap pm(scene.T_camera_target);
    const double ink = std::clamp(1.0 - scene.contrast, 0.0, 1.0);
    Plane plane(target_, card_margin(scene, target_), scene.grid_present, ink, scene.panel_level);
    place_decoys(scene, target_, rays_, pm, plane);
    for (const Decoy& d : plane.decoys) {
        const Eigen::Vector3d Pc = scene.T_camera_target * Eigen::Vector3d(d.x, d.y, 0.0);
        if (Pc.z() > 0.0) result.decoys_px.push_back(camera_.project(Pc));
    }

    const PixelSamples samples(scene.supersample, kMaxSupersample);
    const ImageRamp ramp(W, H, scene.shading, scene.shading_dir);
    const double gain = scene.white_level - scene.black_level;
    const auto reflectance = [&plane](double X, double Y) { return plane.reflectance(X, Y); };

    // Plane points of the pixel corners, two rows at a time (NaN: the corner misses the plane).
    std::vector<double>& corners = corner_plane_;
    corners.assign(4 * static_cast<std::size_t>(W + 1), 0.0);
    const auto map_corner_row = [&](int row, double* dst) {
        map_rays_to_plane(&rays_.corners[2 * static_cast<std::size_t>(row) * (W + 1)], W + 1, pm, dst);
    };
    map_corner_row(0, corners.data());
    for (int j = 0; j < H; ++j) {
        float* rad_row = radiance_.data() + static_cast<std::size_t>(j) * W;
        const double* c0 = corners.data() + 2 * static_cast<std::size_t>(j % 2) * (W + 1);
        double* c1 = corners.data() + 2 * static_cast<std::size_t>((j + 1) % 2) * (W + 1);
        map_corner_row(j + 1, c1);
        for (int i = 0; i < W; ++i) {
            const std::size_t k = 2 * (static_cast<std::size_t>(j) * W + i);
            const double xc = rays_.centres[k], yc = rays_.centres[k + 1];
            double X = 0.0, Y = 0.0, rho = std::numeric_limits<double>::infinity();
            const bool centre_ok = !std::isnan(xc) && pm.map(xc, yc, X, Y);
            const double* p = c0 + 2 * i;
            const double* q = c1 + 2 * i;
            if (centre_ok && !std::isnan(p[0]) && !std::isnan(p[2]) && !std::isnan(q[0]) && !std::isnan(q[2]))
                rho = footprint_radius({p[0], p[1], p[2], p[3], q[0], q[1], q[2], q[3]}, X, Y, 1e-9);
            double refl;
            if (std::isfinite(rho) && plane.boundary_distance(X, Y) > rho)
                refl = plane.reflectance(X, Y);
            else if (std::isfinite(rho))
                refl = pixel_mean_near_centre(camera_, samples, pm, i, j, xc, yc, scene.panel_level, reflectance);
            else
                refl = pixel_mean_exact(camera_, samples, pm, i, j, scene.panel_level, reflectance);
            const double shade = ramp.factor(i, j);
            rad_row[i] = static_cast<float>(scene.black_level + gain * refl * shade);
        }
    }

    float* line = scratch_.data() + static_cast<std::size_t>(W) * H;
    defocus_gaussian(radiance_.data(), W, H, scene.blur_sigma_px, kMaxBlurRadius, scratch_.data(), line);
    quantize_with_noise(radiance_.data(), scene.noise_sigma, scene.seed, out);
    return result;
}

CameraModel simulated_calibration_camera() {
    CameraModel c;
    c.fx = 580.0;
    c.fy = 578.0;
    c.cx = 322.3;
    c.cy = 236.8;
    c.distortion = {-0.25, 0.08, 0.0, 0.0, 0.0};
    return c;
}

GridScene calibration_test_scene(const std::vector<Transform>& poses, int k) {
    const int count = static_cast<int>(poses.size());
    GridScene s;
    s.T_camera_target = poses[static_cast<std::size_t>(k % count)];
    s.noise_sigma = 2.0;
    s.blur_sigma_px = 0.8;
    s.decoys = k % 4 == 3 || k == count ? 5 : 0;
    s.grid_present = k < count;
    s.seed = static_cast<std::uint64_t>(k + 1);
    return s;
}

std::vector<Transform> sample_calibration_poses(const CameraModel& camera, const GridTarget& target, int count,
                                                std::uint64_t seed) {
    (void)target;
    // Where the grid's centre goes, as fractions of the image: the middle, the corners, the edges.
    static constexpr double kAnchors[9][2] = {{0.5, 0.5},  {0.2, 0.2},  {0.8, 0.8},  {0.8, 0.2}, {0.2, 0.8},
                                              {0.5, 0.15}, {0.85, 0.5}, {0.5, 0.85}, {0.15, 0.5}};
    Rng rng(derive_seed(seed, 3));
    std::vector<Transform> out;
    for (int k = 0; k < count; ++k) {
        const double fu = kAnchors[k % 9][0] + rng.uniform(-0.05, 0.05),
                     fv = kAnchors[k % 9][1] + rng.uniform(-0.05, 0.05);
        Eigen::Vector2d xy;
        if (!camera.normalized_from_pixel(Eigen::Vector2d(fu * (camera.width - 1), fv * (camera.height - 1)), xy))
            xy = Eigen::Vector2d::Zero();
        const double depth = rng.uniform(230.0, 420.0);
        const double tilt = rng.uniform(15.0, 45.0) * kPi / 180.0;
        const double axis = k * 2.399963 + rng.uniform(-0.3, 0.3);  // golden angle: axes spread evenly
        const double roll = rng.uniform(-kPi, kPi);
        const Eigen::Matrix3d R = rotation_from_vector(Eigen::Vector3d(std::cos(axis), std::sin(axis), 0.0) * tilt) *
                                  Eigen::AngleAxisd(roll, Eigen::Vector3d::UnitZ()).toRotationMatrix();
        out.push_back(make_transform(R, depth * Eigen::Vector3d(xy.x(), xy.y(), 1.0)));
    }
    return out;
}

}  // namespace teleaid
