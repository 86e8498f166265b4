// The synthetic camera (renderer.hpp).
//
// Radiance model. Every image sample position (u, v) of the distorted image is mapped to its
// undistorted normalized ray (x, y, 1); the ray meets the target plane z = 0 of {S} where
// X·r1 + Y·r2 + t = s·(x, y, 1) (R = [r1 r2 r3], t from T_camera_target), i.e. through the
// homography H = [r1 r2 t]: (X, Y, 1) ∝ H⁻¹ (x, y, 1), in front of the camera iff the third
// component is positive. The reflectance of the plane point comes from a painter's list of shapes
// drawn on the panel (clutter, decoys, extra CCCs), then the white card, then the five rings.
//
// Pixel area. A pixel is the mean of N×N samples on a regular grid in its square
// [u−½, u+½]×[v−½, v+½]. Only pixels whose footprint on the plane can touch a shape boundary are
// supersampled: the footprint is bounded by a disk around the centre's plane point, of radius
// from the pixel corners' plane points with a margin for the map's curvature; where no boundary
// passes within that disk every sample has the centre's value, exactly. The per-pixel work runs
// in 16×16 tiles, each with the short list of shapes whose bounding circle meets the tile.
//
// Sub-sample rays (LocalUndistortion), the plane map, the ray tables and the finishing (defocus,
// noise, quantization) are the kernel both synthetic cameras share (render_kernel.hpp).
#include "teleaid/sim/renderer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "teleaid/sim/rng.hpp"

namespace teleaid {
namespace {

constexpr double kPi = kSimPi;
constexpr int kTile = 16;
constexpr int kMaxShapes = 256;
constexpr int kMaxSupersample = 32;
constexpr int kMaxMotionSamples = 4096;
constexpr int kCirclePoints = 64;
constexpr float kInf = std::numeric_limits<float>::infinity();

inline double norm2d(double x, double y) { return std::sqrt(x * x + y * y); }

enum class Kind : std::uint8_t { kBox, kDisk, kRing };

// A shape on the target plane (mm). Box: centre (x, y), rotation (cs, sn), half extents (a, b).
// Disk: centre, radius a. Ring: outer disk centre (x, y) radius a with a hole of radius hr centred
// at (hx, hy) (concentric for a CCC); hole_refl is the hole's reflectance.
struct Shape {
    Kind kind = Kind::kDisk;
    double x = 0.0, y = 0.0;
    double cs = 1.0, sn = 0.0;
    double a = 0.0, b = 0.0;
    double hx = 0.0, hy = 0.0, hr = 0.0;
    double refl = 0.0, hole_refl = 1.0;
    double bound = 0.0;  // bounding radius about (x, y)
};

inline bool shade(const Shape& s, double px, double py, double& refl) {
    const double dx = px - s.x, dy = py - s.y;
    switch (s.kind) {
        case Kind::kBox: {
            const double lx = s.cs * dx + s.sn * dy, ly = -s.sn * dx + s.cs * dy;
            if (std::abs(lx) <= s.a && std::abs(ly) <= s.b) {
                refl = s.refl;
                return true;
            }
            return false;
        }
        case Kind::kDisk:
            if (dx * dx + dy * dy <= s.a * s.a) {
                refl = s.refl;
                return true;
            }
            return false;
        case Kind::kRing:
            if (dx * dx + dy * dy <= s.a * s.a) {
                const double ex = px - s.hx, ey = py - s.hy;
                refl = (ex * ex + ey * ey < s.hr * s.hr) ? s.hole_refl : s.refl;
                return true;
            }
            return false;
    }
    return false;
}

// Distance from (px, py) to the nearest boundary of the shape (hidden ones included).
inline double boundary_distance(const Shape& s, double px, double py) {
    const double dx = px - s.x, dy = py - s.y;
    switch (s.kind) {
        case Kind::kBox: {
            const double lx = s.cs * dx + s.sn * dy, ly = -s.sn * dx + s.cs * dy;
            const double qx = std::abs(lx) - s.a, qy = std::abs(ly) - s.b;
            if (qx > 0.0 || qy > 0.0) {
                const double ox = std::max(qx, 0.0), oy = std::max(qy, 0.0);
                return std::sqrt(ox * ox + oy * oy);
            }
            return -std::max(qx, qy);
        }
        case Kind::kDisk: return std::abs(std::sqrt(dx * dx + dy * dy) - s.a);
        case Kind::kRing: {
            const double ex = px - s.hx, ey = py - s.hy;
            return std::min(std::abs(std::sqrt(dx * dx + dy * dy) - s.a),
                            std::abs(std::sqrt(ex * ex + ey * ey) - s.hr));
        }
    }
    return 0.0;
}

struct ShapeList {
    std::array<Shape, kMaxShapes> items;
    int n = 0;
    bool push(const Shape& s) {
        if (n >= kMaxShapes) return false;
        items[static_cast<std::size_t>(n++)] = s;
        return true;
    }
};

struct CardRect {
    double x0, x1, y0, y1;
    // Distance from a point to the card (0 inside).
    double distance(double x, double y) const {
        const double dx = std::max({x0 - x, 0.0, x - x1});
        const double dy = std::max({y0 - y, 0.0, y - y1});
        return std::sqrt(dx * dx + dy * dy);
    }
};

CardRect card_rect(const TargetModel& target, double margin) {
    CardRect c{std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
               std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()};
    for (const auto& p : target.points_mm) {
        c.x0 = std::min(c.x0, p.x());
        c.x1 = std::max(c.x1, p.x());
        c.y0 = std::min(c.y0, p.y());
        c.y1 = std::max(c.y1, p.y());
    }
    c.x0 -= margin;
    c.x1 += margin;
    c.y0 -= margin;
    c.y1 += margin;
    return c;
}

Shape make_box(double x, double y, double angle, double a, double b, double refl) {
    Shape s;
    s.kind = Kind::kBox;
    s.x = x;
    s.y = y;
    s.cs = std::cos(angle);
    s.sn = std::sin(angle);
    s.a = a;
    s.b = b;
    s.refl = refl;
    s.bound = std::sqrt(a * a + b * b);
    return s;
}

Shape make_disk(double x, double y, double r, double refl) {
    Shape s;
    s.kind = Kind::kDisk;
    s.x = x;
    s.y = y;
    s.a = r;
    s.refl = refl;
    s.bound = r;
    return s;
}

Shape make_ring(double x, double y, double ro, double hx, double hy, double hr, double refl, double hole_refl) {
    Shape s;
    s.kind = Kind::kRing;
    s.x = x;
    s.y = y;
    s.a = ro;
    s.hx = hx;
    s.hy = hy;
    s.hr = hr;
    s.refl = refl;
    s.hole_refl = hole_refl;
    s.bound = ro;
    return s;
}

// The panel's shapes (clutter below, then decoys and extra CCCs), placed at the plane points of
// random pixels so that they land in view, never overlapping the card.
void build_panel_shapes(const SceneParams& scene, const TargetModel& target, const PixelRays& rays, const PlaneMap& pm,
                        const CardRect& card, ShapeList& list) {
    Rng rng(derive_seed(scene.seed, 1));
    constexpr double kGap = 2.0;  // mm between panel shapes and the card
    const double ro_model = target.ring_outer_radius_mm();
    const double ri_model = target.ring_inner_radius_mm();
    const double ink = std::clamp(1.0 - scene.contrast, 0.0, 1.0);

    auto plane_point = [&](double& X, double& Y) {
        for (int tries = 0; tries < 16; ++tries)
            if (random_pixel_plane_point(rng, rays, pm, X, Y)) return true;
        return false;
    };

    // Clutter: rectangles, bars and dots of random reflectance.
    for (int n = 0; n < std::max(0, scene.clutter); ++n) {
        const int type = rng.below(3);
        const double angle = rng.uniform(0.0, kPi);
        const double refl = rng.uniform(0.03, 1.0);
        Shape s;
        if (type == 0)
            s = make_box(0, 0, angle, rng.uniform(4.0, 35.0), rng.uniform(4.0, 35.0), refl);
        else if (type == 1)
            s = make_box(0, 0, angle, rng.uniform(20.0, 100.0), rng.uniform(0.6, 2.5), refl);
        else
            s = make_disk(0, 0, rng.uniform(1.5, 12.0), refl);
        for (int tries = 0; tries < 40; ++tries) {
            double X, Y;
            if (!plane_point(X, Y)) break;
            if (card.distance(X, Y) <= s.bound + kGap) continue;
            s.x = X;
            s.y = Y;
            list.push(s);
            break;
        }
    }

    // Decoys and extra CCCs: each a group (optional white backing square, then the ring/dot),
    // kept apart from the card and from each other.
    std::array<double, 3 * 64> groups{};  // x, y, radius
    int ngroups = 0;
    const int ndecoys = std::clamp(scene.decoys, 0, 48);
    const int nextra = std::clamp(scene.extra_cccs, 0, 64 - ndecoys);
    for (int n = 0; n < ndecoys + nextra; ++n) {
        const bool genuine = n >= ndecoys;
        const int type = genuine ? -1 : rng.below(3);
        double ro = ro_model, hr = ri_model, off = 0.0;
        if (type == 0) {  // hole off-centre by 15–40 % of the outer radius
            ro = ro_model * rng.uniform(0.8, 1.3);
            hr = ro * rng.uniform(0.35, 0.55);
            off = ro * rng.uniform(0.15, 0.40);
        } else if (type == 1) {  // concentric, wrong diameter ratio
            ro = ro_model * rng.uniform(0.8, 1.3);
            const double model_ratio = ri_model / ro_model;
            double ratio = rng.uniform(0.15, 0.85);
            while (std::abs(ratio - model_ratio) < 0.15) ratio = rng.uniform(0.15, 0.85);
            hr = ro * ratio;
        } else if (type == 2) {  // filled dot
            ro = ro_model * rng.uniform(0.6, 1.3);
            hr = 0.0;
        }
        const double off_dir = rng.uniform(0.0, 2.0 * kPi);
        const bool backing = genuine || rng.uniform() < 0.75;
        const double half = ro * rng.uniform(1.3, 1.8);
        const double back_angle = rng.uniform(0.0, kPi);
        const double back_refl = genuine ? 1.0 : rng.uniform(0.85, 1.0);
        const double bound = backing ? half * std::sqrt(2.0) : ro;
        for (int tries = 0; tries < 40; ++tries) {
            double X, Y;
            if (!plane_point(X, Y)) break;
            if (card.distance(X, Y) <= bound + kGap) continue;
            bool clear = true;
            for (int g = 0; g < ngroups && clear; ++g) {
                const double gx = groups[3 * g], gy = groups[3 * g + 1], gr = groups[3 * g + 2];
                clear = norm2d(X - gx, Y - gy) > bound + gr + kGap;
            }
            if (!clear) continue;
            if (list.n + 2 > kMaxShapes) break;
            if (backing) list.push(make_box(X, Y, back_angle, half, half, back_refl));
            const double hx = X + off * std::cos(off_dir), hy = Y + off * std::sin(off_dir);
            if (hr > 0.0)
                list.push(make_ring(X, Y, ro, hx, hy, hr, ink, genuine ? 1.0 : back_refl));
            else
                list.push(make_disk(X, Y, ro, ink));
            groups[static_cast<std::size_t>(3 * ngroups)] = X;
            groups[static_cast<std::size_t>(3 * ngroups + 1)] = Y;
            groups[static_cast<std::size_t>(3 * ngroups + 2)] = bound;
            ++ngroups;
            break;
        }
    }
}

inline double eval_radiance(const ShapeList& shapes, const std::uint16_t* rel, int nrel, double X, double Y,
                            double panel) {
    double refl;
    for (int k = nrel - 1; k >= 0; --k)
        if (shade(shapes.items[rel[k]], X, Y, refl)) return refl;
    return panel;
}

// The floats of one band of tiles' plane points in the scratch (render_radiance): the corners'
// (X, Y) of kTile + 1 rows, then the centres' (X, Y, ρ) of kTile rows.
std::size_t band_floats(int W) {
    return 2 * static_cast<std::size_t>(W + 1) * (kTile + 1) + 3 * static_cast<std::size_t>(W) * kTile;
}

// The painter's list: the panel's shapes, the card, the rings.
void build_painter_list(const SceneParams& scene, const TargetModel& target, const PixelRays& rays, const PlaneMap& pm,
                        ShapeList& shapes) {
    const CardRect card = card_rect(target, scene.card_margin_mm);
    build_panel_shapes(scene, target, rays, pm, card, shapes);
    shapes.push(make_box(0.5 * (card.x0 + card.x1), 0.5 * (card.y0 + card.y1), 0.0, 0.5 * (card.x1 - card.x0),
                         0.5 * (card.y1 - card.y0), 1.0));
    const double ro = target.ring_outer_radius_mm(), ri = target.ring_inner_radius_mm();
    const double ink = std::clamp(1.0 - scene.contrast, 0.0, 1.0);
    for (int i = 0; i < kTargetPoints; ++i) {
        if (!scene.ring_present[static_cast<std::size_t>(i)]) continue;
        const Eigen::Vector3d& P = target.points_mm[static_cast<std::size_t>(i)];
        shapes.push(make_ring(P.x(), P.y(), ro, P.x(), P.y(), ri, ink, 1.0));
    }
}

// The plane points of a band of `rows` pixel rows from row j0: the corners' (X, Y) into
// corner_pts ((rows + 1) × (W + 1) × 2), the centres' (X, Y) and footprint radii ρ into
// centre_pts (rows × W × 3). ρ is ∞ where the pixel needs the careful path, −1 where it lies
// wholly beyond the plane's horizon.
void map_band_to_plane(const PixelRays& rays, const PlaneMap& pm, int j0, int rows, float* corner_pts,
                       float* centre_pts) {
    const int W = rays.width;
    for (int r = 0; r <= rows; ++r)
        map_rays_to_plane(&rays.corners[2 * static_cast<std::size_t>(j0 + r) * (W + 1)], W + 1, pm,
                          corner_pts + 2 * static_cast<std::size_t>(r) * (W + 1));
    for (int r = 0; r < rows; ++r) {
        const float* ray = &rays.centres[2 * static_cast<std::size_t>(j0 + r) * W];
        const float* c0 = corner_pts + 2 * static_cast<std::size_t>(r) * (W + 1);
        const float* c1 = c0 + 2 * (W + 1);
        float* dst = centre_pts + 3 * static_cast<std::size_t>(r) * W;
        for (int i = 0; i < W; ++i) {
            double X, Y;
            float rho = kInf;
            if (!std::isnan(ray[2 * i]) && pm.map(ray[2 * i], ray[2 * i + 1], X, Y)) {
                const float* p = c0 + 2 * i;
                const float* q = c1 + 2 * i;
                if (!std::isnan(p[0]) && !std::isnan(p[2]) && !std::isnan(q[0]) && !std::isnan(q[2]))
                    rho = static_cast<float>(
                        footprint_radius({p[0], p[1], p[2], p[3], q[0], q[1], q[2], q[3]}, X, Y, 1e-6));
            } else {
                X = Y = 0.0;
                // Centre and corners all miss the plane: the pixel lies beyond the plane's
                // horizon (a straight line of the undistorted image), all panel level.
                if (!std::isnan(ray[2 * i]) && c0[2 * i + 1] == kInf && c0[2 * i + 3] == kInf &&
                    c1[2 * i + 1] == kInf && c1[2 * i + 3] == kInf)
                    rho = -1.0f;
            }
            dst[3 * i] = static_cast<float>(X);
            dst[3 * i + 1] = static_cast<float>(Y);
            dst[3 * i + 2] = rho;
        }
    }
}

// The shapes of the painter's list whose bounding circle meets the plane disk of a tile (cols ×
// rows pixels from column i0 of the band's centre_pts), in painting order into `rel`; all of
// them when some pixel of the tile needs the careful path. Returns how many.
int shapes_near_tile(const ShapeList& shapes, const float* centre_pts, int W, int i0, int rows, int cols,
                     bool supersample_all, std::uint16_t* rel) {
    // The tile's plane disk: around a valid centre, covering every pixel's footprint disk.
    double ax = 0.0, ay = 0.0;
    bool have_anchor = false, all_valid = true;
    {
        const int rm = rows / 2, cm = cols / 2;
        const float* p = centre_pts + 3 * (static_cast<std::size_t>(rm) * W + i0 + cm);
        if (p[2] >= 0.0f && p[2] < kInf) {
            ax = p[0];
            ay = p[1];
            have_anchor = true;
        }
    }
    double R = 0.0;
    for (int r = 0; r < rows && all_valid; ++r)
        for (int c = 0; c < cols; ++c) {
            const float* p = centre_pts + 3 * (static_cast<std::size_t>(r) * W + i0 + c);
            if (p[2] < 0.0f && !supersample_all) continue;  // beyond the horizon
            if (!(p[2] >= 0.0f && p[2] < kInf)) {
                all_valid = false;
                break;
            }
            if (!have_anchor) {
                ax = p[0];
                ay = p[1];
                have_anchor = true;
            }
            R = std::max(R, norm2d(p[0] - ax, p[1] - ay) + p[2]);
        }
    int nrel = 0;
    for (int k = 0; k < shapes.n; ++k) {
        const Shape& s = shapes.items[static_cast<std::size_t>(k)];
        if (!all_valid || norm2d(s.x - ax, s.y - ay) <= s.bound + R)
            rel[static_cast<std::size_t>(nrel++)] = static_cast<std::uint16_t>(k);
    }
    return nrel;
}

// One tile's shapes (shapes_near_tile) and how its pixels are sampled.
struct TileScene {
    const CameraModel& camera;
    const PixelRays& rays;
    const PlaneMap& pm;
    const PixelSamples& samples;
    const ShapeList& shapes;
    const std::uint16_t* rel;
    int nrel;
    double panel;
    bool supersample_all;

    double reflectance(double X, double Y) const { return eval_radiance(shapes, rel, nrel, X, Y, panel); }
    // Whether a shape's boundary passes within ρ of the plane point (X, Y).
    bool boundary_within(double X, double Y, double rho) const {
        for (int k = 0; k < nrel; ++k) {
            const Shape& s = shapes.items[rel[static_cast<std::size_t>(k)]];
            const double dx = X - s.x, dy = Y - s.y, lim = s.bound + rho;
            if (dx * dx + dy * dy > lim * lim) continue;
            if (boundary_distance(s, X, Y) <= rho) return true;
        }
        return false;
    }
    // Pixel (i, j)'s mean reflectance from its centre's plane point and footprint radius ρ
    // (map_band_to_plane): the centre's where no boundary comes near, else supersampled.
    double pixel_reflectance(int i, int j, double X, double Y, double rho) const {
        const bool sky = rho < 0.0;
        const bool valid = rho >= 0.0 && rho < kInf;
        if (sky && !supersample_all) return panel;
        if (!supersample_all && valid && !boundary_within(X, Y, rho)) return reflectance(X, Y);
        const auto at = [this](double PX, double PY) { return reflectance(PX, PY); };
        if (valid) {
            const std::size_t idx = 2 * (static_cast<std::size_t>(j) * rays.width + i);
            return pixel_mean_near_centre(camera, samples, pm, i, j, rays.centres[idx], rays.centres[idx + 1], panel,
                                          at);
        }
        return pixel_mean_exact(camera, samples, pm, i, j, panel, at);
    }
};

// The light falling on pixel (i, j), relative to full: the image-wide ramp or the local one
// (SceneParams::shading_half_extent_px), times the vignetting.
class PixelLight {
public:
    PixelLight(const SceneParams& scene, int W, int H)
        : scene_(scene),
          ramp_(W, H, scene.shading, scene.shading_dir),
          local_ramp_(scene.shading_half_extent_px > 0.0),
          vignette_scale_(std::clamp(scene.vignetting, 0.0, 1.0) /
                          (ramp_.half_w * ramp_.half_w + ramp_.half_h * ramp_.half_h)) {}
    double factor(int i, int j) const {
        const double hw = ramp_.half_w, hh = ramp_.half_h;
        double f = local_ramp_ ? 1.0 + scene_.shading * std::clamp(((i - scene_.shading_centre_px[0]) * ramp_.cs +
                                                                    (j - scene_.shading_centre_px[1]) * ramp_.sn) /
                                                                       scene_.shading_half_extent_px,
                                                                   -1.0, 1.0)
                               : ramp_.factor(i, j);
        if (vignette_scale_ > 0.0) f *= 1.0 - vignette_scale_ * ((i - hw) * (i - hw) + (j - hh) * (j - hh));
        return f;
    }

private:
    const SceneParams& scene_;
    ImageRamp ramp_;
    bool local_ramp_;
    double vignette_scale_;
};

// The occluder, in front of everything: its coverage of each pixel from the signed distance (a
// box filter of the edge), blended over the radiance (W × H) towards `level`.
void draw_occluder(const ImageOccluder& oc, double level, float* radiance, int W, int H) {
    const double reach = std::hypot(oc.half_length_px, oc.half_width_px) + 1.0;
    const int u0 = std::max(0, static_cast<int>(std::floor(oc.u_px - reach)));
    const int u1 = std::min(W - 1, static_cast<int>(std::ceil(oc.u_px + reach)));
    const int v0 = std::max(0, static_cast<int>(std::floor(oc.v_px - reach)));
    const int v1 = std::min(H - 1, static_cast<int>(std::ceil(oc.v_px + reach)));
    for (int j = v0; j <= v1; ++j) {
        float* rad_row = radiance + static_cast<std::size_t>(j) * W;
        for (int i = u0; i <= u1; ++i) {
            const double cover = std::clamp(0.5 - oc.signed_distance_px(i, j), 0.0, 1.0);
            if (cover > 0.0) rad_row[i] = static_cast<float>(rad_row[i] + cover * (level - rad_row[i]));
        }
    }
}

// Motion blur of `img` (W × H) in place: the mean of the image shifted along the segment
// −m/2 … +m/2, m = (mu, mv) px (samples ≤ ¼ px apart, bilinear, border clamp); `tmp` holds W × H.
void motion_blur(float* img, float* tmp, int W, int H, double mu, double mv) {
    const std::size_t npix = static_cast<std::size_t>(W) * H;
    const double mlen = norm2d(mu, mv);
    if (!(std::isfinite(mlen) && mlen > 1e-6)) return;
    const int n = std::clamp(static_cast<int>(std::ceil(mlen / 0.25)) + 1, 2, kMaxMotionSamples);
    std::fill(tmp, tmp + npix, 0.0f);
    const float wk = 1.0f / static_cast<float>(n);
    for (int k = 0; k < n; ++k) {
        const double t = static_cast<double>(k) / (n - 1) - 0.5;
        const double sx = t * mu, sy = t * mv;
        const double fx0 = std::floor(sx), fy0 = std::floor(sy);
        const int ix = static_cast<int>(fx0), iy = static_cast<int>(fy0);
        const float ax = static_cast<float>(sx - fx0), ay = static_cast<float>(sy - fy0);
        const float w00 = wk * (1 - ax) * (1 - ay), w10 = wk * ax * (1 - ay);
        const float w01 = wk * (1 - ax) * ay, w11 = wk * ax * ay;
        for (int j = 0; j < H; ++j) {
            const float* r0 = img + static_cast<std::size_t>(std::clamp(j + iy, 0, H - 1)) * W;
            const float* r1 = img + static_cast<std::size_t>(std::clamp(j + iy + 1, 0, H - 1)) * W;
            float* dst = tmp + static_cast<std::size_t>(j) * W;
            for (int i = 0; i < W; ++i) {
                const int x0 = std::clamp(i + ix, 0, W - 1), x1 = std::clamp(i + ix + 1, 0, W - 1);
                dst[i] += w00 * r0[x0] + w10 * r0[x1] + w01 * r1[x0] + w11 * r1[x1];
            }
        }
    }
    std::copy(tmp, tmp + npix, img);
}

}  // namespace

double ImageOccluder::signed_distance_px(double u, double v) const {
    const double cs = std::cos(angle), sn = std::sin(angle);
    const double du = u - u_px, dv = v - v_px;
    const double qx = std::abs(cs * du + sn * dv) - half_length_px;
    const double qy = std::abs(-sn * du + cs * dv) - half_width_px;
    if (qx > 0.0 || qy > 0.0) return std::hypot(std::max(qx, 0.0), std::max(qy, 0.0));
    return std::max(qx, qy);
}

SyntheticRenderer::SyntheticRenderer(const CameraModel& camera, const TargetModel& target)
    : camera_(camera), target_(target), rays_(camera) {
    const int W = camera_.width, H = camera_.height;
    if (W <= 0 || H <= 0) throw std::invalid_argument("SyntheticRenderer: empty camera");
    radiance_.assign(static_cast<std::size_t>(W) * H, 0.0f);
    // The band's plane points (render_radiance), or the defocus's and motion blur's image, then
    // the defocus's line.
    scratch_.assign(
        std::max(band_floats(W), static_cast<std::size_t>(W) * H) + defocus_line_floats(W, H, kMaxDefocusRadiusPx),
        0.0f);
}

RenderTruth SyntheticRenderer::truth(const SceneParams& scene) const {
    RenderTruth out;
    out.T_camera_target = scene.T_camera_target;
    const double ro = target_.ring_outer_radius_mm();
    // Second moments of a regular 64-gon inscribed in an ellipse are (2 + cos(2π/64))/3 of the
    // ellipse's (exactly under affine maps): correct for it.
    const double polygon_factor = std::sqrt((2.0 + std::cos(2.0 * kPi / kCirclePoints)) / 3.0);
    out.target_present = true;
    for (int i = 0; i < kTargetPoints; ++i) {
        const Eigen::Vector3d& P = target_.points_mm[static_cast<std::size_t>(i)];
        const Eigen::Vector3d Pc = scene.T_camera_target * P;
        const auto ui = static_cast<std::size_t>(i);
        out.points_px[ui] = Pc.z() > 0.0 ? camera_.project(Pc)
                                         : Eigen::Vector2d(std::numeric_limits<double>::quiet_NaN(),
                                                           std::numeric_limits<double>::quiet_NaN());
        bool visible = scene.ring_present[ui] && Pc.z() > 0.0;
        bool all_front = Pc.z() > 0.0;
        std::array<Eigen::Vector2d, kCirclePoints> poly;
        for (int k = 0; k < kCirclePoints; ++k) {
            const Eigen::Vector3d Q = circle_point_in_camera(scene.T_camera_target, P, ro, k, kCirclePoints);
            if (!(Q.z() > 0.0)) {
                visible = false;
                all_front = false;
                break;
            }
            const Eigen::Vector2d xn(Q.x() / Q.z(), Q.y() / Q.z());
            const Eigen::Vector2d uv = camera_.pixel_from_normalized(xn);
            poly[static_cast<std::size_t>(k)] = uv;
            if (visible && !seen_in_image(camera_, xn, uv)) visible = false;
        }
        if (visible && scene.occluder.active()) {
            // Touched: the centre or an outline vertex within reach of the rectangle. The reach
            // adds half the vertex spacing so a thin bar cannot slip between two vertices.
            double spacing = 0.0;
            for (int k = 0; k < kCirclePoints; ++k)
                spacing = std::max(spacing, (poly[static_cast<std::size_t>((k + 1) % kCirclePoints)] -
                                             poly[static_cast<std::size_t>(k)])
                                                .norm());
            const double reach = 1.0 + 0.5 * spacing;
            const Eigen::Vector2d& c = out.points_px[ui];
            if (scene.occluder.signed_distance_px(c.x(), c.y()) <= reach) visible = false;
            for (int k = 0; k < kCirclePoints && visible; ++k) {
                const Eigen::Vector2d& q = poly[static_cast<std::size_t>(k)];
                if (scene.occluder.signed_distance_px(q.x(), q.y()) <= reach) visible = false;
            }
        }
        out.visible[ui] = visible;
        out.target_present = out.target_present && visible;
        double minor = 0.0;
        if (all_front) {
            // Area moments of the projected polygon (coordinates relative to its first vertex).
            const Eigen::Vector2d o = poly[0];
            double A = 0, Sx = 0, Sy = 0, Sxx = 0, Syy = 0, Sxy = 0;
            for (int k = 0; k < kCirclePoints; ++k) {
                const Eigen::Vector2d p = poly[static_cast<std::size_t>(k)] - o;
                const Eigen::Vector2d q = poly[static_cast<std::size_t>((k + 1) % kCirclePoints)] - o;
                const double cr = p.x() * q.y() - q.x() * p.y();
                A += cr;
                Sx += (p.x() + q.x()) * cr;
                Sy += (p.y() + q.y()) * cr;
                Sxx += (p.x() * p.x() + p.x() * q.x() + q.x() * q.x()) * cr;
                Syy += (p.y() * p.y() + p.y() * q.y() + q.y() * q.y()) * cr;
                Sxy += (p.x() * q.y() + 2.0 * p.x() * p.y() + 2.0 * q.x() * q.y() + q.x() * p.y()) * cr;
            }
            A *= 0.5;
            if (std::abs(A) > 1e-12) {
                const double mx = Sx / (6.0 * A), my = Sy / (6.0 * A);
                const double cxx = Sxx / (12.0 * A) - mx * mx;
                const double cyy = Syy / (12.0 * A) - my * my;
                const double cxy = Sxy / (24.0 * A) - mx * my;
                const double tr = 0.5 * (cxx + cyy);
                const double disc = std::sqrt(std::max(0.0, 0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy));
                const double lmin = std::max(0.0, tr - disc);
                minor = 4.0 * std::sqrt(lmin) / polygon_factor;
            }
        }
        out.ring_minor_px[ui] = minor;
    }
    return out;
}

RenderTruth SyntheticRenderer::render(const SceneParams& scene, MutableImageView out) {
    require_camera_sized(camera_, out, "SyntheticRenderer::render");
    RenderTruth result = truth(scene);
    render_radiance(scene);
    quantize_with_noise(radiance_.data(), scene.noise_sigma, scene.seed, out);
    return result;
}

RenderTruth SyntheticRenderer::render_exposure(const SceneParams& mid, std::span<const SceneParams> parts,
                                               MutableImageView out) {
    require_camera_sized(camera_, out, "SyntheticRenderer::render_exposure");
    if (parts.size() <= 1) return render(parts.empty() ? mid : parts[0], out);
    RenderTruth result = truth(mid);
    const std::size_t npix = static_cast<std::size_t>(camera_.width) * camera_.height;
    exposure_.assign(npix, 0.0f);
    const float w = 1.0f / static_cast<float>(parts.size());
    for (const SceneParams& part : parts) {
        render_radiance(part);
        for (std::size_t k = 0; k < npix; ++k) exposure_[k] += w * radiance_[k];
    }
    quantize_with_noise(exposure_.data(), mid.noise_sigma, mid.seed, out);
    return result;
}

void SyntheticRenderer::render_radiance(const SceneParams& scene) {
    const int W = camera_.width, H = camera_.height;
    const PlaneMap pm(scene.T_camera_target);
    ShapeList shapes;
    build_painter_list(scene, target_, rays_, pm, shapes);
    const PixelSamples samples(scene.supersample, kMaxSupersample);
    const PixelLight light(scene, W, H);
    const double gain = scene.white_level - scene.black_level;

    float* corner_pts = scratch_.data();  // (kTile + 1) rows × (W + 1) × (X, Y)
    float* centre_pts = corner_pts + 2 * static_cast<std::size_t>(W + 1) * (kTile + 1);  // kTile × W × (X, Y, ρ)
    std::array<std::uint16_t, kMaxShapes> rel{};
    for (int j0 = 0; j0 < H; j0 += kTile) {
        const int rows = std::min(kTile, H - j0);
        map_band_to_plane(rays_, pm, j0, rows, corner_pts, centre_pts);
        for (int i0 = 0; i0 < W; i0 += kTile) {
            const int cols = std::min(kTile, W - i0);
            const int nrel = shapes_near_tile(shapes, centre_pts, W, i0, rows, cols, scene.supersample_all, rel.data());
            const TileScene tile{
                camera_, rays_, pm, samples, shapes, rel.data(), nrel, scene.panel_level, scene.supersample_all};
            for (int r = 0; r < rows; ++r) {
                const int j = j0 + r;
                float* rad_row = radiance_.data() + static_cast<std::size_t>(j) * W;
                for (int c = 0; c < cols; ++c) {
                    const int i = i0 + c;
                    const float* p = centre_pts + 3 * (static_cast<std::size_t>(r) * W + i);
                    const double refl = tile.pixel_reflectance(i, j, p[0], p[1], p[2]);
                    rad_row[i] = static_cast<float>(scene.black_level + gain * refl * light.factor(i, j));
                }
            }
        }
    }

    if (scene.occluder.active())
        draw_occluder(scene.occluder, scene.black_level + gain * scene.occluder.reflectance, radiance_.data(), W, H);
    float* tmp = scratch_.data();
    float* line = scratch_.data() + std::max(static_cast<std::size_t>(W) * H, band_floats(W));
    defocus_gaussian(radiance_.data(), W, H, scene.blur_sigma_px, kMaxDefocusRadiusPx, tmp, line);
    motion_blur(radiance_.data(), tmp, W, H, scene.motion_blur_px[0], scene.motion_blur_px[1]);
}

}  // namespace teleaid
