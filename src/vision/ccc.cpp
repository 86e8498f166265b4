#include "teleaid/vision/ccc.hpp"

#include <algorithm>
#include <cmath>

#include <Eigen/LU>

namespace teleaid {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr int kMaxWindowSamples = 32;  // per boundary window

// Distance along `d` from `c0` to the ellipse {p : (p − m)ᵀ Q (p − m) = 1}; < 0 if none.
double ray_to_ellipse(const Eigen::Vector2d& c0, const Eigen::Vector2d& d, const Eigen::Vector2d& m,
                      const Eigen::Matrix2d& Q) {
    const Eigen::Vector2d o = c0 - m;
    const double a = d.dot(Q * d), b = d.dot(Q * o), c = o.dot(Q * o) - 1.0;
    const double disc = b * b - a * c;
    if (a <= 0.0 || disc < 0.0) return -1.0;
    return (-b + std::sqrt(disc)) / a;
}

// Q of the boundary ellipse of a filled region with pixel covariance Σ: a uniform ellipse with
// semi-axes a, b has Σ = diag(a², b²) / 4. The 1/12 is the variance of a pixel's own extent.
Eigen::Matrix2d boundary_form(Eigen::Matrix2d cov) {
    cov.diagonal().array() += 1.0 / 12.0;
    return (4.0 * cov).inverse();
}

std::int64_t filled_area_of(const Component& ring, const Component& hole) { return ring.area + hole.area; }

double ellipse_area_from_cov(const Component& c) {
    const double det = c.covariance().determinant();
    return det > 0.0 ? 4.0 * kPi * std::sqrt(det) : 0.0;
}

// Undistorts many pixels near one point: Newton starts from the point's solution moved by the
// lens's local inverse Jacobian, so it needs a step or two.
class LocalUndistorter {
public:
    LocalUndistorter(const CameraModel& camera, const Eigen::Vector2d& near_px) : camera_(camera) {
        d0_ = Eigen::Vector2d((near_px.x() - camera.cx) / camera.fx, (near_px.y() - camera.cy) / camera.fy);
        ok_ = camera.undistort_normalized(d0_, xy0_);
        Eigen::Matrix2d J;
        camera.distort_normalized(xy0_, J);
        Jinv_ = J.inverse();
    }
    bool ok() const { return ok_; }
    bool ideal(const Eigen::Vector2d& uv, Eigen::Vector2d& out) const {
        const Eigen::Vector2d d((uv.x() - camera_.cx) / camera_.fx, (uv.y() - camera_.cy) / camera_.fy);
        Eigen::Vector2d xy;
        // 1e-4 px: two orders below the centre's accuracy, and one Newton step fewer.
        if (!camera_.undistort_normalized_from(d, xy0_ + Jinv_ * (d - d0_), xy, 1e-4 / camera_.fx)) return false;
        out = Eigen::Vector2d(camera_.fx * xy.x() + camera_.cx, camera_.fy * xy.y() + camera_.cy);
        return true;
    }

private:
    const CameraModel& camera_;
    Eigen::Vector2d d0_, xy0_;
    Eigen::Matrix2d Jinv_;
    bool ok_ = false;
};

Eigen::Vector2d pixel_from_ideal(const CameraModel& camera, const Eigen::Vector2d& ideal) {
    return camera.pixel_from_normalized(
        Eigen::Vector2d((ideal.x() - camera.cx) / camera.fx, (ideal.y() - camera.cy) / camera.fy));
}

// Median of a small scratch array (reorders it).
float median_of(float* v, int n) {
    if (n <= 0) return 0.0f;
    std::nth_element(v, v + n / 2, v + n);
    return v[n / 2];
}

// Fits an ellipse to points (ideal px), dropping outliers once.
bool robust_fit(const std::vector<Eigen::Vector2d>& pts, int n, const Eigen::Vector2d& origin, double scale,
                Conic& conic, float* scratch) {
    EllipseFitter fitter(origin, scale);
    for (int i = 0; i < n; ++i) fitter.add(pts[i]);
    if (!fitter.fit(conic)) return false;
    for (int i = 0; i < n; ++i)
        scratch[i] = static_cast<float>(std::abs(conic_distance(conic, fitter.to_local(pts[i]))) * scale);
    float* tmp = scratch + n;
    std::copy(scratch, scratch + n, tmp);
    const double med = median_of(tmp, n);
    const double limit = std::max(0.35, 4.0 * 1.4826 * med);
    EllipseFitter refit = fitter;
    for (int i = 0; i < n; ++i)
        if (scratch[i] > limit) refit.remove(pts[i]);
    if (refit.count() == n) return true;
    if (refit.count() < std::max(8, n / 2)) return false;
    return refit.fit(conic);
}

// Converts a local-coordinates conic of `fitter`-style (origin, scale) to ellipse parameters in
// ideal pixels.
bool ellipse_in_pixels(const Conic& local, const Eigen::Vector2d& origin, double scale, EllipseParams& out) {
    if (!ellipse_params(local, out)) return false;
    out.centre = out.centre * scale + origin;
    out.semi_major *= scale;
    out.semi_minor *= scale;
    return true;
}

}  // namespace

float sample_bilinear(ImageView image, double u, double v) {
    u = std::clamp(u, 0.0, double(image.width - 1));
    v = std::clamp(v, 0.0, double(image.height - 1));
    const int x0 = static_cast<int>(u), y0 = static_cast<int>(v);
    const int x1 = std::min(x0 + 1, image.width - 1), y1 = std::min(y0 + 1, image.height - 1);
    const float fx = static_cast<float>(u - x0), fy = static_cast<float>(v - y0);
    const std::uint8_t* r0 = image.row(y0);
    const std::uint8_t* r1 = image.row(y1);
    const float top = r0[x0] + fx * (r0[x1] - r0[x0]);
    const float bottom = r1[x0] + fx * (r1[x1] - r1[x0]);
    return top + fy * (bottom - top);
}

namespace {

// n bilinear samples along a ray, at c0 + (r0 + j·step)·d. Where the whole segment lies inside
// the image (convex: both ends suffice) no sample needs clamping.
void sample_ray(ImageView image, const Eigen::Vector2d& c0, const Eigen::Vector2d& d, double r0, double step, int n,
                float* out) {
    if (n <= 0) return;
    const double u0 = c0.x() + r0 * d.x(), v0 = c0.y() + r0 * d.y();
    const double u1 = u0 + (n - 1) * step * d.x(), v1 = v0 + (n - 1) * step * d.y();
    const double w = image.width - 1, h = image.height - 1;
    if (!(std::min(u0, u1) >= 0.0 && std::max(u0, u1) < w && std::min(v0, v1) >= 0.0 && std::max(v0, v1) < h)) {
        for (int j = 0; j < n; ++j) out[j] = sample_bilinear(image, u0 + j * step * d.x(), v0 + j * step * d.y());
        return;
    }
    const double du = step * d.x(), dv = step * d.y();
    for (int j = 0; j < n; ++j) {
        const double u = u0 + j * du, v = v0 + j * dv;
        const int x = static_cast<int>(u), y = static_cast<int>(v);
        const float fx = static_cast<float>(u - x), fy = static_cast<float>(v - y);
        const std::uint8_t* r0p = image.row(y) + x;
        const std::uint8_t* r1p = r0p + image.stride;
        const float top = r0p[0] + fx * (r0p[1] - r0p[0]);
        const float bottom = r1p[0] + fx * (r1p[1] - r1p[0]);
        out[j] = top + fy * (bottom - top);
    }
}

// One ray's two sample windows, about its predicted inner and outer boundaries.
struct RayWindows {
    double r_in0, r_out0, r_in_pred, r_out_pred;
    int n_in, n_out;
    bool ok;
};

// The grey levels a ring's boundaries are found at: medians over its rays.
struct RingLevels {
    float dark = 0.0f, bright_in = 0.0f, bright_out = 0.0f;
};

// The boundary points found, and the sums of their distances along the rays.
struct BoundaryPoints {
    int n_in = 0, n_out = 0;
    double sum_r_in = 0.0, sum_r_out = 0.0;
};

// Pass 1 of a refinement: both boundary windows of every ray sampled into `prof` (the
// extractor's profile scratch), and the grey levels the boundaries are found at. False where
// fewer than half the rays have a prediction.
bool sample_ray_windows(ImageView image, const Eigen::Vector2d& c0, const double* inner_pred, const double* outer_pred,
                        int rays, double step_px, const Eigen::Vector2d* dirs, float* prof, RayWindows* win,
                        RingLevels& levels) {
    float* dark_v = prof + rays * 2 * kMaxWindowSamples;
    float* bin_v = dark_v + rays;
    float* bout_v = bin_v + rays;
    int level_count = 0;
    for (int k = 0; k < rays; ++k) {
        const Eigen::Vector2d& d = dirs[k];
        RayWindows& w = win[k];
        w.ok = false;
        const double ri = inner_pred[k], ro = outer_pred[k];
        if (ri <= 0.0 || ro <= ri + 0.5) continue;
        const double band = ro - ri;
        const double half_in = std::clamp(0.35 * band, 1.0, 2.75), half_out = half_in;
        w.r_in_pred = ri;
        w.r_out_pred = ro;
        w.r_in0 = std::max(0.0, ri - half_in);
        w.r_out0 = ro - half_out;
        w.n_in = std::min(kMaxWindowSamples, static_cast<int>((ri + half_in - w.r_in0) / step_px) + 1);
        w.n_out = std::min(kMaxWindowSamples, static_cast<int>(2.0 * half_out / step_px) + 1);
        float* s_in = prof + k * 2 * kMaxWindowSamples;
        float* s_out = s_in + kMaxWindowSamples;
        float lo = 255.0f, hi_in = 0.0f, hi_out = 0.0f;
        sample_ray(image, c0, d, w.r_in0, step_px, w.n_in, s_in);
        sample_ray(image, c0, d, w.r_out0, step_px, w.n_out, s_out);
        for (int j = 0; j < w.n_in; ++j) {
            lo = std::min(lo, s_in[j]);
            hi_in = std::max(hi_in, s_in[j]);
        }
        for (int j = 0; j < w.n_out; ++j) {
            lo = std::min(lo, s_out[j]);
            hi_out = std::max(hi_out, s_out[j]);
        }
        const double mid = 0.5 * (ri + ro);
        lo = std::min(lo, sample_bilinear(image, c0.x() + mid * d.x(), c0.y() + mid * d.y()));
        dark_v[level_count] = lo;
        bin_v[level_count] = hi_in;
        bout_v[level_count] = hi_out;
        ++level_count;
        w.ok = true;
    }
    if (level_count < rays / 2) return false;
    levels.dark = median_of(dark_v, level_count);
    levels.bright_in = median_of(bin_v, level_count);
    levels.bright_out = median_of(bout_v, level_count);
    return true;
}

// Pass 2: on each ray, the mid-level crossing nearest each predicted boundary; into the profile
// (distances along the rays) and, undistorted, into inner_points / outer_points.
BoundaryPoints find_boundaries(const Eigen::Vector2d& c0, int rays, double step_px, const Eigen::Vector2d* dirs,
                               const float* prof, const RayWindows* win, const RingLevels& levels,
                               const LocalUndistorter& undistort, RingProfile& profile,
                               std::vector<Eigen::Vector2d>& inner_points, std::vector<Eigen::Vector2d>& outer_points) {
    const float level_in = 0.5f * (levels.dark + levels.bright_in),
                level_out = 0.5f * (levels.dark + levels.bright_out);
    BoundaryPoints points;
    for (int k = 0; k < rays; ++k) {
        const RayWindows& w = win[k];
        if (k < profile.rays) profile.inner_px[k] = profile.outer_px[k] = -1.0f;
        if (!w.ok) continue;
        const Eigen::Vector2d& d = dirs[k];
        const float* s_in = prof + k * 2 * kMaxWindowSamples;
        const float* s_out = s_in + kMaxWindowSamples;
        double best_in = -1.0, best_out = -1.0;
        for (int j = 0; j + 1 < w.n_in; ++j) {
            if (s_in[j] >= level_in && s_in[j + 1] < level_in) {
                const double r = w.r_in0 + step_px * (j + (s_in[j] - level_in) / (s_in[j] - s_in[j + 1]));
                if (best_in < 0.0 || std::abs(r - w.r_in_pred) < std::abs(best_in - w.r_in_pred)) best_in = r;
            }
        }
        for (int j = 0; j + 1 < w.n_out; ++j) {
            if (s_out[j] < level_out && s_out[j + 1] >= level_out) {
                const double r = w.r_out0 + step_px * (j + (level_out - s_out[j]) / (s_out[j + 1] - s_out[j]));
                if (best_out < 0.0 || std::abs(r - w.r_out_pred) < std::abs(best_out - w.r_out_pred)) best_out = r;
            }
        }
        if (k < profile.rays) {
            profile.inner_px[k] = static_cast<float>(best_in);
            profile.outer_px[k] = static_cast<float>(best_out);
        }
        Eigen::Vector2d ideal;
        if (best_in > 0.0 && undistort.ideal(c0 + best_in * d, ideal)) {
            inner_points[points.n_in++] = ideal;
            points.sum_r_in += best_in;
        }
        if (best_out > 0.0 && undistort.ideal(c0 + best_out * d, ideal)) {
            outer_points[points.n_out++] = ideal;
            points.sum_r_out += best_out;
        }
    }
    return points;
}

}  // namespace

void CccExtractor::configure(const CccParams& params, int max_candidates_hint) {
    params_ = params;
    const std::size_t cap = static_cast<std::size_t>(std::max(params.max_candidates, max_candidates_hint));
    cccs_.reserve(cap);
    candidates_.reserve(4096);
    const std::size_t rays = static_cast<std::size_t>(std::max(params.rays, 16));
    inner_points_.resize(rays);
    outer_points_.resize(rays);
    profile_.resize(rays * (2 * kMaxWindowSamples + 8) + 4 * rays);
    const int n = ccc_ray_count(params);
    directions_.resize(static_cast<std::size_t>(n));
    inner_pred_.resize(static_cast<std::size_t>(n));
    outer_pred_.resize(static_cast<std::size_t>(n));
    for (int k = 0; k < n; ++k)
        directions_[k] = Eigen::Vector2d(std::cos(2.0 * kPi * k / n), std::sin(2.0 * kPi * k / n));
}

std::span<const Ccc> CccExtractor::extract(ImageView image, const ConnectedComponents& cc, Eigen::Vector2i origin,
                                           const CameraModel& camera, const TargetModel& target,
                                           const ComponentParams& cparams, const Deadline& deadline) {
    stats_ = Stats{};
    cccs_.clear();
    candidates_.clear();
    if (directions_.size() != static_cast<std::size_t>(ccc_ray_count(params_))) configure(params_);
    const auto comps = cc.components();
    for (std::uint32_t i = 0; i < comps.size(); ++i) {
        const Component& ring = comps[i];
        if (!ring.dark || ring.area < cparams.min_ring_area_px) continue;
        if (ring.touches_border(cc.width(), cc.height())) continue;
        if (ring.x_max - ring.x_min < 3 || ring.y_max - ring.y_min < 3) continue;
        ++stats_.rings_considered;
        const Eigen::Vector2d c = ring.centroid();
        const int px = static_cast<int>(std::lround(c.x())), py = static_cast<int>(std::lround(c.y()));
        // The hole: the bright component under the ring's centroid (or next to it, for tiny holes).
        std::uint32_t hole_index = UINT32_MAX;
        for (int k = 0; k < 9 && hole_index == UINT32_MAX; ++k) {
            const int x = px + (k % 3 == 1 ? -1 : k % 3 == 2 ? 1 : 0), y = py + (k / 3 == 1 ? -1 : k / 3 == 2 ? 1 : 0);
            if (x <= ring.x_min || x >= ring.x_max || y <= ring.y_min || y >= ring.y_max) continue;
            const std::uint32_t h = cc.component_at(x, y);
            if (!comps[h].dark) hole_index = h;
        }
        if (hole_index == UINT32_MAX || comps[hole_index].area < params_.min_hole_area_px) {
            // No hole in the binary image: a small ring whose hole blur has filled. Keep it if it
            // is an ellipse; refine() then demands a bright bump at its centre.
            if (ring.area > params_.max_blob_area_px) continue;
            const double fill = double(ring.area) / std::max(1.0, ellipse_area_from_cov(ring));
            if (std::abs(fill - 1.0) > params_.ellipse_fill_tolerance) continue;
            candidates_.emplace_back(i, UINT32_MAX);
            continue;
        }
        const Component& hole = comps[hole_index];
        if (hole.x_min <= ring.x_min || hole.x_max >= ring.x_max || hole.y_min <= ring.y_min ||
            hole.y_max >= ring.y_max)
            continue;
        // The paper's rule: the centroids coincide.
        const double tol =
            params_.centroid_tolerance_px + params_.centroid_tolerance_rel * std::sqrt(double(ring.area));
        if ((hole.centroid() - c).norm() > tol) {
            ++stats_.rejected_centroid;
            continue;
        }
        const double ratio = double(ring.area) / double(hole.area);
        if (ratio < params_.min_area_ratio || ratio > params_.max_area_ratio) {
            // Too small a hole for a ring this size: blur closing it, or not a CCC at all. Small
            // ones go the blob way (they must show a bright bump at the centre).
            if (ratio > params_.max_area_ratio && ring.area <= params_.max_blob_area_px) {
                const double fill = double(filled_area_of(ring, hole)) /
                                    std::max(1.0, ellipse_area_from_cov(merge_moments(ring, hole)));
                if (std::abs(fill - 1.0) <= params_.ellipse_fill_tolerance) {
                    candidates_.emplace_back(i, UINT32_MAX);
                    continue;
                }
            }
            ++stats_.rejected_area_ratio;
            continue;
        }
        // Shape: the filled ring is an ellipse.
        const Component filled = merge_moments(ring, hole);
        const double fill = double(filled.area) / std::max(1.0, ellipse_area_from_cov(filled));
        bool shape_ok = std::abs(fill - 1.0) <= params_.ellipse_fill_tolerance;
        if (shape_ok && hole.area >= 20) {
            const double hole_fill = double(hole.area) / std::max(1.0, ellipse_area_from_cov(hole));
            shape_ok = std::abs(hole_fill - 1.0) <= 1.5 * params_.ellipse_fill_tolerance;
        }
        if (!shape_ok) {
            ++stats_.rejected_shape;
            continue;
        }
        candidates_.emplace_back(i, hole_index);
    }
    stats_.paper_rule_candidates = static_cast<int>(candidates_.size());
    std::sort(candidates_.begin(), candidates_.end(),
              [&](const auto& a, const auto& b) { return comps[a.first].area > comps[b.first].area; });
    const std::size_t limit = std::min(candidates_.size(), static_cast<std::size_t>(params_.max_candidates));
    for (std::size_t k = 0; k < limit && !deadline.passed(); ++k) {
        const bool has_hole = candidates_[k].second != UINT32_MAX;
        Component ring = comps[candidates_[k].first], hole = has_hole ? comps[candidates_[k].second] : Component{};
        // Move the moments into full-image coordinates.
        const std::int64_t ox = origin.x(), oy = origin.y();
        for (Component* c : {&ring, &hole}) {
            c->sxx += 2 * ox * c->sx + ox * ox * c->area;
            c->syy += 2 * oy * c->sy + oy * oy * c->area;
            c->sxy += ox * c->sy + oy * c->sx + ox * oy * c->area;
            c->sx += ox * c->area;
            c->sy += oy * c->area;
            c->x_min += origin.x();
            c->x_max += origin.x();
            c->y_min += origin.y();
            c->y_max += origin.y();
        }
        Ccc ccc;
        ccc.ring_component = candidates_[k].first;
        ccc.hole_component = candidates_[k].second;
        if (refine(image, ring, hole, camera, target, ccc)) {
            cccs_.push_back(ccc);
            ++stats_.refined;
        }
    }
    return {cccs_.data(), cccs_.size()};
}

bool CccExtractor::refine(ImageView image, const Component& ring, const Component& hole, const CameraModel& camera,
                          const TargetModel& target, Ccc& out) {
    int* reject = nullptr;
    if (refine_impl(image, ring, hole, camera, target, out, reject)) return true;
    if (reject) ++*reject;
    return false;
}

bool CccExtractor::refine_impl(ImageView image, const Component& ring, const Component& hole, const CameraModel& camera,
                               const TargetModel& target, Ccc& out, int*& reject) {
    const bool has_hole = hole.area > 0;
    const Component filled = has_hole ? merge_moments(ring, hole) : ring;
    const Eigen::Vector2d m_o = filled.centroid();
    const Eigen::Matrix2d Q_o = boundary_form(filled.covariance());
    // Without a hole, expect the inner boundary at the model's diameter ratio.
    const double k_sq = target.ring_ratio_sq();
    const Eigen::Vector2d m_i = has_hole ? hole.centroid() : m_o;
    const Eigen::Matrix2d Q_i = has_hole ? boundary_form(hole.covariance()) : Eigen::Matrix2d(Q_o * k_sq);
    const Eigen::Vector2d& c0 = m_i;
    out.centroid_px = m_o;
    const int rays = ccc_ray_count(params_);
    for (int k = 0; k < rays; ++k) {
        inner_pred_[k] = ray_to_ellipse(c0, directions_[k], m_i, Q_i);
        outer_pred_[k] = ray_to_ellipse(c0, directions_[k], m_o, Q_o);
    }
    return refine_rays(image, c0, inner_pred_.data(), outer_pred_.data(), has_hole, camera, target, out, reject);
}

bool CccExtractor::track(ImageView image, const RingProfile& previous, const Eigen::Vector2d& shift_px,
                         double uncertainty_px, const CameraModel& camera, const TargetModel& target, Ccc& out) {
    if (previous.rays < 8 || previous.rays > RingProfile::kMaxRays) return false;
    if (directions_.size() != static_cast<std::size_t>(ccc_ray_count(params_))) configure(params_);
    const int rays = static_cast<int>(directions_.size());
    const double inner_over_outer = target.ring_inner_over_outer();
    // The previous distances at this extractor's ray angles (the profile may have other rays).
    const auto at = [&](const std::array<float, RingProfile::kMaxRays>& r, int k) {
        const double pos = double(k) * previous.rays / rays;
        const int k0 = static_cast<int>(pos) % previous.rays, k1 = (k0 + 1) % previous.rays;
        const double a = r[k0], b = r[k1], f = pos - std::floor(pos);
        return a > 0.0 && b > 0.0 ? a + f * (b - a) : std::max(a, b);
    };
    int holes_seen = 0;
    for (int k = 0; k < previous.rays; ++k) holes_seen += previous.inner_px[k] > 0.0f;
    const bool has_hole = holes_seen >= previous.rays / 2;
    for (int k = 0; k < rays; ++k) {
        outer_pred_[k] = at(previous.outer_px, k);
        inner_pred_[k] = has_hole ? at(previous.inner_px, k) : -1.0;
        if (outer_pred_[k] > 0.0 && inner_pred_[k] <= 0.0) inner_pred_[k] = inner_over_outer * outer_pred_[k];
    }

    // Re-centre on the outer boundary (dark to bright going out) with eight rays: moved by e
    // from where the profile was taken, a ray in direction d meets it at r − e·d. The window
    // starts no further in than halfway into the hole and takes the crossing nearest the
    // prediction: from inside the hole the only outward dark-to-bright crossing is the outer
    // edge (the inner edge's polarity differs), as long as the origin is still in the hole.
    Eigen::Vector2d c0 = previous.origin_px + shift_px;
    const float level_out = 0.5f * (previous.dark_level + previous.bright_outer_level);
    if (!(previous.bright_outer_level - previous.dark_level >= 4.0f)) return false;
    constexpr int kCentringRays = 8;
    constexpr double kCentringStepPx = 0.5;
    constexpr int kMaxCentringSamples = 256;
    Eigen::Vector2d moved = Eigen::Vector2d::Zero();
    double uncertainty = uncertainty_px;
    for (int iteration = 0; iteration < 3; ++iteration) {
        Eigen::Matrix2d A = Eigen::Matrix2d::Zero();
        Eigen::Vector2d b = Eigen::Vector2d::Zero();
        int found = 0;
        for (int j = 0; j < kCentringRays; ++j) {
            const int k = j * rays / kCentringRays;
            const double ro = outer_pred_[k], ri = inner_pred_[k];
            if (ro <= 0.0 || ri <= 0.0 || ro <= ri + 0.5) continue;
            const Eigen::Vector2d& d = directions_[k];
            const double r0 = std::max(0.5 * ri, ro - uncertainty - 1.0);
            const double r1 = ro + std::min(uncertainty + 1.0, ri);
            float samples[kMaxCentringSamples];
            const int n = std::min(kMaxCentringSamples, static_cast<int>((r1 - r0) / kCentringStepPx) + 1);
            sample_ray(image, c0, d, r0, kCentringStepPx, n, samples);
            double best = -1.0;
            for (int i = 1; i < n; ++i) {
                const float prev_v = samples[i - 1], v = samples[i];
                if (prev_v < level_out && v >= level_out) {
                    const double x = r0 + kCentringStepPx * (i - (v - level_out) / (v - prev_v));
                    if (best < 0.0 || std::abs(x - ro) < std::abs(best - ro)) best = x;
                }
            }
            if (best < 0.0) continue;
            A += d * d.transpose();
            b += (best - ro) * d;
            ++found;
        }
        if (found < kCentringRays - 2) return false;
        const Eigen::Vector2d correction = A.inverse() * b;
        c0 += correction;
        moved += correction;
        if (correction.norm() < 0.25) break;
        uncertainty = std::min(uncertainty, 0.5 * correction.norm() + 0.5);
    }
    if (!(moved.norm() <= uncertainty_px + 2.0)) return false;
    out.centroid_px = c0;
    out.ring_component = out.hole_component = UINT32_MAX;
    int* reject = nullptr;
    return refine_rays(image, c0, inner_pred_.data(), outer_pred_.data(), has_hole, camera, target, out, reject);
}

bool CccExtractor::refine_rays(ImageView image, const Eigen::Vector2d& c0, const double* inner_pred,
                               const double* outer_pred, bool has_hole, const CameraModel& camera,
                               const TargetModel& target, Ccc& out, int*& reject) {
    const int rays = ccc_ray_count(params_);
    const double step_px = std::clamp(params_.ray_step_px, 0.1, 1.0);
    RayWindows win[CccParams::kMaxRays];
    RingLevels levels;
    if (!sample_ray_windows(image, c0, inner_pred, outer_pred, rays, step_px, directions_.data(), profile_.data(), win,
                            levels))
        return reject = &stats_.rejected_levels, false;
    // A blurred small hole peaks at its centre, which the inner windows may not reach.
    if (!has_hole) levels.bright_in = std::max(levels.bright_in, sample_bilinear(image, c0.x(), c0.y()));
    const float dark = levels.dark, bright_in = levels.bright_in, bright_out = levels.bright_out;
    if (bright_out - dark < 4.0f || bright_in - dark < 2.0f) return reject = &stats_.rejected_levels, false;
    // A ring without a binary hole must still show its hole as a bright bump (a filled dot
    // does not).
    if (!has_hole && bright_in - dark < params_.min_blob_bump * (bright_out - dark))
        return reject = &stats_.rejected_levels, false;
    out.dark_level = dark;
    out.bright_level = bright_out;

    const LocalUndistorter undistort(camera, c0);
    if (!undistort.ok()) return reject = &stats_.rejected_edges, false;
    RingProfile& profile = out.profile;
    profile.rays = rays <= RingProfile::kMaxRays ? rays : 0;
    profile.origin_px = c0;
    profile.dark_level = dark;
    profile.bright_inner_level = bright_in;
    profile.bright_outer_level = bright_out;
    const BoundaryPoints points = find_boundaries(c0, rays, step_px, directions_.data(), profile_.data(), win, levels,
                                                  undistort, profile, inner_points_, outer_points_);
    if (points.n_out < std::max(8, rays / 2)) return reject = &stats_.rejected_edges, false;
    Eigen::Vector2d origin;
    if (!undistort.ideal(c0, origin)) return reject = &stats_.rejected_edges, false;
    const double scale = std::max(1.0, points.sum_r_out / points.n_out);
    const double mean_r_in = points.n_in ? points.sum_r_in / points.n_in : 0.0;
    if (!fit_boundaries(points.n_in, points.n_out, mean_r_in, scale, rays, origin, target, out, reject)) return false;
    out.centre_px = pixel_from_ideal(camera, out.centre_ideal_px);
    return std::isfinite(out.centre_px.x()) && std::isfinite(out.centre_px.y());
}

bool CccExtractor::fit_boundaries(int n_in, int n_out, double mean_r_in, double scale, int rays,
                                  const Eigen::Vector2d& origin, const TargetModel& target, Ccc& out, int*& reject) {
    float* scratch = profile_.data();  // profiles are no longer needed
    Conic outer_conic, inner_conic;
    if (!robust_fit(outer_points_, n_out, origin, scale, outer_conic, scratch))
        return reject = &stats_.rejected_fit, false;
    if (!ellipse_in_pixels(outer_conic, origin, scale, out.outer)) return reject = &stats_.rejected_fit, false;

    const double model_ratio_sq = target.ring_ratio_sq();
    out.concentric = false;
    if (n_in >= std::max(8, rays / 2) && mean_r_in >= 1.6 &&
        robust_fit(inner_points_, n_in, origin, scale, inner_conic, scratch) &&
        ellipse_in_pixels(inner_conic, origin, scale, out.inner)) {
        ConcentricCentre cc;
        if (concentric_centre(inner_conic, outer_conic, cc)) {
            out.ratio_sq = cc.ratio_sq;
            const bool concentric_pair = std::abs(cc.ratio_sq / model_ratio_sq - 1.0) <= params_.max_ratio_deviation &&
                                         cc.degeneracy <= params_.max_degeneracy;
            if (concentric_pair) {
                const Eigen::Vector2d centre = cc.centre * scale + origin;
                // The conic centre must lie inside the inner boundary (guards a degenerate solve).
                if ((centre - out.inner.centre).norm() > 0.5 * out.inner.semi_minor + 0.5)
                    return reject = &stats_.rejected_centre, false;
                out.centre_ideal_px = centre;
                out.concentric = true;
            } else if (out.inner.semi_minor >= params_.min_inner_fit_px &&
                       out.inner.semi_major < out.outer.semi_major && out.inner.semi_minor < out.outer.semi_minor) {
                // A hole large enough to measure that is not concentric with the model's ratio.
                return reject = &stats_.rejected_concentric, false;
            }
            // Else a hole too small and blurred for its boundary to be trusted: outer centre below.
        }
    }
    if (!out.concentric) {
        // Too small a hole to fit: the outer ellipse's centre, checked against the hole.
        if ((out.outer.centre - origin).norm() > 0.35 * out.outer.semi_minor + 0.75)
            return reject = &stats_.rejected_centre, false;
        out.centre_ideal_px = out.outer.centre;
    }
    return true;
}

}  // namespace teleaid
