#include "teleaid/vision/detector.hpp"

#include "teleaid/geometry/transform.hpp"
#include "teleaid/vision/card_outline.hpp"
#include "teleaid/vision/ring_model_fit.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>

namespace teleaid {

namespace {

using Clock = std::chrono::steady_clock;

double us_since(Clock::time_point t0, Clock::time_point t1) {
    return std::chrono::duration<double, std::micro>(t1 - t0).count();
}

double cross2(const Eigen::Vector2d& a, const Eigen::Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }

// |det| of the homography's Jacobian at p: the local area magnification.
double homography_area_scale(const Eigen::Matrix3d& H, const Eigen::Vector2d& p) {
    const Eigen::Vector3d q = H * Eigen::Vector3d(p.x(), p.y(), 1.0);
    const double w = q.z();
    Eigen::Matrix2d J;
    J << (H(0, 0) * w - q.x() * H(2, 0)) / (w * w), (H(0, 1) * w - q.x() * H(2, 1)) / (w * w),
        (H(1, 0) * w - q.y() * H(2, 0)) / (w * w), (H(1, 1) * w - q.y() * H(2, 1)) / (w * w);
    return std::abs(J.determinant());
}

// Where the missing lower corner (model index 2 or 3) of four CCCs is, when P1, P5, P2 remain:
// collinear, P5 between them at t5 of the way. `ccc_of` gives each model point's CCC; the
// prediction is in the ideal image and `radius` grows by the search's margin. False where the
// four do not fit.
bool predict_on_the_line(std::span<const Ccc> cccs, const std::array<int, kTargetPoints>& ccc_of, int missing,
                         double rmax, double t5, const TargetParams& tp, Eigen::Vector2d& predicted, double& radius) {
    auto at = [&](int m) -> const Eigen::Vector2d& { return cccs[ccc_of[m]].centre_ideal_px; };
    const Eigen::Vector2d dir = at(1) - at(0);
    const double len = dir.norm();
    if (len < 4.0 * rmax) return false;
    const Eigen::Vector2d u = dir / len;
    const double s5 = (at(4) - at(0)).dot(u);
    if (std::abs(cross2(u, at(4) - at(0))) > tp.p5_tolerance_rel * rmax + 1.0) return false;
    if (std::abs(s5 / len - t5) > 0.35) return false;
    const double r0 = ring_radius_px(cccs[ccc_of[0]]), r1 = ring_radius_px(cccs[ccc_of[1]]),
                 r4 = ring_radius_px(cccs[ccc_of[4]]);
    // Along the line the size changes monotonically: P5's between its ends'.
    if (r4 < 0.75 * std::min(r0, r1) || r4 > 1.33 * std::max(r0, r1)) return false;
    const int corner = missing == 2 ? 3 : 2;  // the remaining lower corner
    if (cross2(dir, at(corner) - at(0)) <= 0.0) return false;
    // Vanishing point of the P1–P2 direction from the three collinear points (1-D homography);
    // the missing corner lies on the line from the other lower corner towards it, near the
    // parallelogram's fourth corner.
    const double cc = (s5 - len * t5) / (t5 * (len - s5));
    const Eigen::Vector2d guess =
        missing == 2 ? Eigen::Vector2d(at(1) + at(3) - at(0)) : Eigen::Vector2d(at(0) + at(2) - at(1));
    Eigen::Vector2d line_dir = u;
    if (std::abs(cc) > 1e-9) {
        const Eigen::Vector2d vp = at(0) + (len * (cc + 1.0) / cc) * u;
        if ((vp - at(corner)).norm() > 1e-6) line_dir = (vp - at(corner)).normalized();
    }
    predicted = at(corner) + (guess - at(corner)).dot(line_dir) * line_dir;
    radius += 0.12 * len;
    return true;
}

// Where the missing ring of four CCCs is, by the homography of the four (`model_of`: their
// model indices in boundary order), in the ideal image. False where the four are not convex
// and clockwise, or their sizes are not what the homography makes them.
bool predict_by_homography(const TargetModel& target, const TargetParams& tp, std::span<const Ccc> cccs,
                           const std::array<int, kTargetPoints>& ccc_of, const std::array<int, 4>& model_of,
                           int missing, Eigen::Vector2d& predicted) {
    const auto& P = target.points_mm;
    std::array<Eigen::Vector2d, 4> src, dst;
    for (int k = 0; k < 4; ++k) {
        src[k] = P[model_of[k]].head<2>();
        dst[k] = cccs[ccc_of[model_of[k]]].centre_ideal_px;
    }
    for (int k = 0; k < 4; ++k)
        if (!(cross2(dst[(k + 1) % 4] - dst[k], dst[(k + 2) % 4] - dst[(k + 1) % 4]) > 0.0)) return false;
    Eigen::Matrix3d H;
    if (!homography_4pt(src, dst, H)) return false;
    const Eigen::Vector3d q = H * Eigen::Vector3d(P[missing].x(), P[missing].y(), 1.0);
    if (!(q.z() > 0.0)) return false;
    predicted = q.head<2>() / q.z();
    // Each of the four rings as large as the homography makes it there.
    const double ring_area_mm2 = target.ring_outer_area_mm2();
    for (int k = 0; k < 4; ++k) {
        const Ccc& r = cccs[ccc_of[model_of[k]]];
        const double predicted_area = ring_area_mm2 * homography_area_scale(H, src[k]);
        if (!(std::abs(std::sqrt(ring_area_px2(r) / predicted_area) - 1.0) <= tp.max_size_mismatch)) return false;
    }
    return true;
}

// A smeared ring's guess from its dark component's moments; false where it is too small.
bool guess_from_component(const Component& c, double k, BlurredRingGuess& guess, double& radius) {
    const Eigen::Matrix2d cov = c.covariance();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(cov);
    const double l_minor = std::max(0.25, es.eigenvalues()(0)), l_major = std::max(l_minor, es.eigenvalues()(1));
    // Across the streak the band spans the ring: a filled disk of radius R has R²/4, an
    // annulus (1 + k²) R²/4; between the two for a partly filled hole.
    radius = 2.0 * std::sqrt(l_minor / (1.0 + 0.5 * k * k));
    if (radius < 2.5) return false;
    guess.centre_px = c.centroid();
    guess.streak_px = std::sqrt(12.0 * std::max(0.0, l_major - l_minor)) * es.eigenvectors().col(1);
    guess.uncertainty_px = 0.25 * radius + 2.0;
    return true;
}

// Measures the guess; a fragment of a smeared ring (the threshold cuts it into strips) or a
// blob at the wrong scale is measured again at the size the moments gave (radius follows).
bool measure_at_its_size(BlurredRingMeter& meter, ImageView image, const BlurredRingLimits& limits,
                         BlurredRingGuess& guess, double& radius, BlurredRing& ring) {
    guess.outer_form = Eigen::Matrix2d::Identity() / (radius * radius);
    bool measured = meter.measure(image, guess, limits, ring);
    for (int pass = 0; pass < 2 && ring.radius_px > 0.0 && std::abs(ring.radius_px / radius - 1.0) > 0.2; ++pass) {
        radius = std::clamp(ring.radius_px, 0.5 * radius, 3.0 * radius);
        guess.outer_form = Eigen::Matrix2d::Identity() / (radius * radius);
        if (ring.centre_px.allFinite() && ring.centre_px.x() > 0.0) guess.centre_px = ring.centre_px;
        guess.streak_px = ring.streak_px;
        guess.uncertainty_px = 0.25 * radius + 2.0;
        measured = meter.measure(image, guess, limits, ring);
    }
    return measured;
}

// A CCC from a ring measured by its symmetry (circular, of the measured radius or else
// fallback_radius); the caller sets its streak and component. False where its centre cannot
// be undistorted.
bool ccc_from_blurred_ring(const CameraModel& camera, const BlurredRing& ring, double fallback_radius, double k,
                           Ccc& ccc) {
    ccc.centre_px = ring.centre_px;
    ccc.centroid_px = ring.centre_px;
    Eigen::Vector2d xy;
    if (!camera.normalized_from_pixel(ring.centre_px, xy)) return false;
    ccc.centre_ideal_px = Eigen::Vector2d(camera.fx * xy.x() + camera.cx, camera.fy * xy.y() + camera.cy);
    ccc.outer.centre = ccc.inner.centre = ccc.centre_ideal_px;
    const double radius = ring.radius_px > 0.0 ? ring.radius_px : fallback_radius;
    ccc.outer.semi_major = ccc.outer.semi_minor = radius;
    ccc.inner.semi_major = ccc.inner.semi_minor = k * radius;
    ccc.dark_level = ring.background - ring.darkness;
    ccc.bright_level = ring.background;
    ccc.from_symmetry = true;
    ccc.profile.rays = 0;
    ccc.hole_component = UINT32_MAX;
    return true;
}

bool any_within(std::span<const Ccc> cccs, const Eigen::Vector2d& centre_px, double distance_px) {
    for (const Ccc& other : cccs)
        if ((other.centre_px - centre_px).norm() < distance_px) return true;
    return false;
}

// The median streak of the CCCs (each turned to agree with the first's direction).
Eigen::Vector2d median_streak(std::span<const Ccc> cccs) {
    double sx[64], sy[64];
    int m = 0;
    const Eigen::Vector2d ref = cccs[0].streak_px;
    for (const Ccc& c : cccs) {
        if (m >= 64) break;
        const Eigen::Vector2d s = c.streak_px.dot(ref) < 0.0 ? Eigen::Vector2d(-c.streak_px) : c.streak_px;
        sx[m] = s.x();
        sy[m] = s.y();
        ++m;
    }
    std::nth_element(sx, sx + m / 2, sx + m);
    std::nth_element(sy, sy + m / 2, sy + m);
    return Eigen::Vector2d(sx[m / 2], sy[m / 2]);
}

}  // namespace

Detector::Detector(const CameraModel& camera, const TargetModel& target, const DetectorParams& params)
    : camera_(camera), target_(target), params_(params), symmetry_(200 * 200), rings_fit_(camera, target) {
    symmetric_cccs_.reserve(2 * static_cast<std::size_t>(std::max(0, params.ccc.symmetry_candidates)));
    symmetric_order_.reserve(4096);
    blobs_.reserve(8192);
    ring_blobs_.reserve(8192);
    blob_cccs_.reserve(kMaxRankedBlobs);
    const double k = target.ring_inner_over_outer();
    for (std::size_t t = 0; t < kRadii.size(); ++t) {
        template_half_[t] = static_cast<int>(std::lround(kRadii[t] + 2.0));
        ring_template(kRadii[t], k, 1.2, template_half_[t], ring_templates_[t]);
        double sum = 0.0, sum2 = 0.0;
        for (float v : ring_templates_[t]) {
            sum += v;
            sum2 += double(v) * v;
        }
        const double N = double(ring_templates_[t].size());
        template_mean_[t] = sum / N;
        template_var_[t] = sum2 - sum * sum / N;
    }
    integral_.assign(static_cast<std::size_t>(camera.width + 1) * static_cast<std::size_t>(camera.height + 1), 0u);
    threshold_.configure(camera.width, camera.height, params.threshold);
    components_.configure(camera.width, camera.height);
    card_scratch_.components.configure(camera.width / 2, camera.height / 2);
    cccs_.configure(params.ccc);
    window_.configure(kMaxWindowPx, params);
}

const Detection& Detector::detect(ImageView image, const DetectHint& hint) {
    hint_ = hint;
    Detection& out = result_;
    out.found = false;
    out.reason = "";
    out.ccc_count = 0;
    out.times = StageTimes{};
    last_cccs_ = {};
    if (image.width != camera_.width || image.height != camera_.height) {
        out.reason = "image size differs from the camera's in the config";
        return out;
    }
    const auto t0 = Clock::now();
    deadline_ = Deadline(params_.ccc.time_budget_ms);
    const TileThresholds thresholds = threshold_.compute(image);
    const auto t1 = Clock::now();
    components_.label(image, thresholds);
    const auto t2 = Clock::now();
    last_cccs_ =
        cccs_.extract(image, components_, Eigen::Vector2i::Zero(), camera_, target_, params_.components, deadline_);
    const auto t3 = Clock::now();
    out.ccc_count = static_cast<int>(last_cccs_.size());
    out.times.threshold_us = us_since(t0, t1);
    out.times.components_us = us_since(t1, t2);
    out.times.ccc_us = us_since(t2, t3);
    out.completed = false;
    out.symmetric = false;
    if (!solve(last_cccs_, out) && last_cccs_.size() >= 4 && last_cccs_.size() <= kMaxCompletionCccs)
        complete_from_four(image, last_cccs_, out);
    if (!out.found && params_.ccc.symmetry_candidates > 0) {
        const char* reason = out.reason;
        const auto ts = Clock::now();
        if (!detect_symmetric(image, out)) out.reason = reason;
        out.times.ccc_us += us_since(ts, Clock::now());
    }
    out.out_of_time = !out.found && deadline_.expired();
    if (out.out_of_time) out.reason = "the frame's time budget ran out";
    out.times.total_us = us_since(t0, Clock::now());
    return out;
}

bool Detector::complete_from_four(ImageView image, std::span<const Ccc> cccs, Detection& out) {
    const auto& P = target_.points_mm;
    // The model's boundary, clockwise in the image (y down): P1, P5, P2, P3, P4.
    constexpr std::array<int, 5> kBoundary{0, 4, 1, 2, 3};
    const Eigen::Vector2d p12 = (P[1] - P[0]).head<2>();
    const double t5 = (P[4] - P[0]).head<2>().dot(p12) / p12.squaredNorm();
    const int n = static_cast<int>(cccs.size());
    int searches = 0;
    const char* reason = out.reason;
    for (int a = 0; a < n; ++a)
        for (int b = a + 1; b < n; ++b)
            for (int c = b + 1; c < n; ++c)
                for (int d = c + 1; d < n; ++d) {
                    if (deadline_.passed_every(16)) return false;
                    std::array<int, 4> sub{a, b, c, d};
                    // Similar sizes only (perspective changes them by a few times at most).
                    double rmin = INFINITY, rmax = 0.0;
                    Eigen::Vector2d centroid = Eigen::Vector2d::Zero();
                    for (int i : sub) {
                        rmin = std::min(rmin, ring_radius_px(cccs[i]));
                        rmax = std::max(rmax, ring_radius_px(cccs[i]));
                        centroid += cccs[i].centre_ideal_px / 4.0;
                    }
                    if (rmax > 4.0 * rmin) continue;
                    // Clockwise around their centroid.
                    std::sort(sub.begin(), sub.end(), [&](int i, int j) {
                        const Eigen::Vector2d u = cccs[i].centre_ideal_px - centroid,
                                              v = cccs[j].centre_ideal_px - centroid;
                        return std::atan2(u.y(), u.x()) < std::atan2(v.y(), v.x());
                    });
                    for (int missing = 0; missing < kTargetPoints; ++missing) {
                        std::array<int, 4> model_of{};  // model index for each of the four, boundary order
                        for (int k = 0, j = 0; k < 5; ++k)
                            if (kBoundary[k] != missing) model_of[j++] = kBoundary[k];
                        for (int rot = 0; rot < 4; ++rot) {
                            std::array<int, kTargetPoints> ccc_of{-1, -1, -1, -1, -1};
                            for (int k = 0; k < 4; ++k) ccc_of[model_of[k]] = sub[(k + rot) % 4];
                            Eigen::Vector2d predicted;
                            double radius = 3.0 * rmax;
                            const bool fits = missing == 2 || missing == 3
                                                  ? predict_on_the_line(cccs, ccc_of, missing, rmax, t5, params_.target,
                                                                        predicted, radius)
                                                  : predict_by_homography(target_, params_.target, cccs, ccc_of,
                                                                          model_of, missing, predicted);
                            if (!fits) continue;
                            // Back to the distorted image, where the window is searched.
                            const Eigen::Vector2d pixel = camera_.pixel_from_normalized(Eigen::Vector2d(
                                (predicted.x() - camera_.cx) / camera_.fx, (predicted.y() - camera_.cy) / camera_.fy));
                            if (!(pixel.x() >= 0 && pixel.y() >= 0 && pixel.x() < image.width &&
                                  pixel.y() < image.height))
                                continue;
                            WindowLevels levels;
                            for (int i : sub) {
                                levels.dark_level += cccs[i].dark_level / 4.0;
                                levels.bright_level += cccs[i].bright_level / 4.0;
                            }
                            if (++searches > kMaxCompletionSearches) {
                                out.reason = reason;
                                return false;
                            }
                            // The four's grey levels first; where light varies across the card, the
                            // window's own Otsu threshold.
                            Ccc found;
                            if (!window_.search(image, pixel, radius, levels, camera_, target_, found) &&
                                !window_.search(image, pixel, radius, WindowLevels{}, camera_, target_, found))
                                continue;
                            std::array<Ccc, kTargetPoints> five;
                            for (int m = 0; m < kTargetPoints; ++m) five[m] = m == missing ? found : cccs[ccc_of[m]];
                            if (solve(five, out, cccs)) {
                                out.completed = true;
                                return true;
                            }
                        }
                    }
                }
    out.reason = reason;
    return false;
}

void Detector::blob_candidates(ImageView image) {
    blobs_.clear();
    const int W = image.width, H = image.height, S = W + 1;
    for (int y = 0; y < H; ++y) {
        const std::uint8_t* row = image.row(y);
        std::uint32_t run = 0;
        std::uint32_t* dst = integral_.data() + static_cast<std::size_t>(y + 1) * S + 1;
        const std::uint32_t* above = dst - S;
        for (int x = 0; x < W; ++x) {
            run += row[x];
            dst[x] = above[x] + run;
        }
    }
    auto box = [&](int x0, int y0, int x1, int y1) {  // inclusive
        const std::uint32_t* I = integral_.data();
        return double(I[(y1 + 1) * S + x1 + 1]) - double(I[y0 * S + x1 + 1]) - double(I[(y1 + 1) * S + x0]) +
               double(I[y0 * S + x0]);
    };
    const double sigma = std::max(1.0, threshold_.last_noise_sigma());
    for (const double R : kRadii) {
        const int h1 = std::max(1, static_cast<int>(std::lround(0.75 * R))),
                  h2 = static_cast<int>(std::lround(2.0 * R));
        const int h0 = std::max(0, static_cast<int>(std::lround(0.3 * R)));
        const double a0 = double(2 * h0 + 1) * (2 * h0 + 1);
        const double a1 = double(2 * h1 + 1) * (2 * h1 + 1), a2 = double(2 * h2 + 1) * (2 * h2 + 1);
        const int step = std::max(1, static_cast<int>(R / 2.0));
        // A ring's inner box is (1 − k²) dark at best; demand a response well above the noise.
        const double min_response = std::max(4.0, 3.5 * sigma / std::sqrt(a1));
        const int gw = (W - 2 * h2 - 2) / step, gh = (H - 2 * h2 - 2) / step;
        if (gw < 3 || gh < 3) continue;
        auto response = [&](int gx, int gy) {
            const int x = h2 + 1 + gx * step, y = h2 + 1 + gy * step;
            const double inner = box(x - h1, y - h1, x + h1, y + h1);
            const double outer = box(x - h2, y - h2, x + h2, y + h2);
            return (outer - inner) / (a2 - a1) - inner / a1;
        };
        for (int gy = 1; gy + 1 < gh && !deadline_.passed_every(4); ++gy)
            for (int gx = 1; gx + 1 < gw; ++gx) {
                const double r = response(gx, gy);
                if (r < min_response) continue;
                bool peak = true;
                for (int dy = -1; dy <= 1 && peak; ++dy)
                    for (int dx = -1; dx <= 1 && peak; ++dx)
                        if ((dx || dy) && response(gx + dx, gy + dy) > r) peak = false;
                if (!peak || blobs_.size() >= blobs_.capacity()) continue;
                // A CCC's hole is lighter than its band even where blur has half filled it; a
                // dark dot or the corner of a dark shape is darkest there (ring_blobs_ below).
                const int x = h2 + 1 + gx * step, y = h2 + 1 + gy * step;
                const double hole = box(x - h0, y - h0, x + h0, y + h0);
                const double band = box(x - h1, y - h1, x + h1, y + h1) - hole;
                const double hole_contrast = hole / a0 - band / (a1 - a0);
                blobs_.push_back(
                    {r / (sigma / std::sqrt(a1)), Eigen::Vector2d(x, y), R, hole_contrast / (sigma / std::sqrt(a1))});
            }
    }
    ring_blobs_.assign(blobs_.begin(), blobs_.end());  // ranked later, if the frame gets that far
    std::sort(blobs_.begin(), blobs_.end(),
              [](const BlobCandidate& a, const BlobCandidate& b) { return a.score > b.score; });
    keep_strongest_per_place(blobs_);
}

void Detector::rank_ring_blobs(ImageView image) {
    // The ring-shaped ones, for the ring model: the box filter finds dark things; a ring's shape
    // ranks them. The strongest by response and hole together are each moved to where a
    // blurred ring of its scale correlates best (normalised, so a faint ring ranks with a dark
    // one), and scored by that correlation.
    // By response alone: under 1.5–2 px of blur a 6 px ring's hole box is darker than its band,
    // so the hole score would rank the true rings last.
    std::sort(ring_blobs_.begin(), ring_blobs_.end(),
              [](const BlobCandidate& a, const BlobCandidate& b) { return a.score > b.score; });
    if (ring_blobs_.size() > kMaxRankedBlobs) ring_blobs_.resize(kMaxRankedBlobs);
    for (BlobCandidate& b : ring_blobs_) {
        const std::size_t t =
            static_cast<std::size_t>(std::find(kRadii.begin(), kRadii.end(), b.radius_px) - kRadii.begin());
        b.score = best_ring_correlation(image, t, b.centre_px, 2, b.centre_px);
    }
    std::sort(ring_blobs_.begin(), ring_blobs_.end(),
              [](const BlobCandidate& a, const BlobCandidate& b) { return a.score > b.score; });
    while (!ring_blobs_.empty() && ring_blobs_.back().score < kMinRingCorrelation) ring_blobs_.pop_back();
    keep_strongest_per_place(ring_blobs_);
}

double Detector::best_ring_correlation(ImageView image, std::size_t t, Eigen::Vector2d centre_px, int reach,
                                       Eigen::Vector2d& best_at) const {
    const int W = image.width, H = image.height;
    const std::vector<float>& tpl = ring_templates_[t];
    const int half = template_half_[t], n = 2 * half + 1;
    const int bx = static_cast<int>(centre_px.x()), by = static_cast<int>(centre_px.y());
    double best = -1.0;
    best_at = centre_px;
    for (int dy = -reach; dy <= reach; ++dy)
        for (int dx = -reach; dx <= reach; ++dx) {
            const int x0 = bx + dx - half, y0 = by + dy - half;
            if (x0 < 0 || y0 < 0 || x0 + n > W || y0 + n > H) continue;
            double sw = 0.0, sww = 0.0, swt = 0.0;
            for (int j = 0; j < n; ++j) {
                const std::uint8_t* row = image.row(y0 + j) + x0;
                const float* trow = tpl.data() + static_cast<std::size_t>(j) * n;
                for (int i = 0; i < n; ++i) {
                    const double w = row[i];
                    sw += w;
                    sww += w * w;
                    swt += w * trow[i];
                }
            }
            const double var_w = sww - sw * sw / (double(n) * n);
            if (var_w <= 0.0) continue;
            // The template is dark where P is 1: correlate with −P.
            const double ncc = -(swt - sw * template_mean_[t]) / std::sqrt(var_w * template_var_[t]);
            if (ncc > best) {
                best = ncc;
                best_at = Eigen::Vector2d(bx + dx, by + dy);
            }
        }
    return best;
}

void Detector::keep_strongest_per_place(std::vector<BlobCandidate>& blobs) {
    // One per place: the strongest scale.
    std::size_t kept = 0;
    for (std::size_t i = 0; i < blobs.size(); ++i) {
        bool near = false;
        for (std::size_t j = 0; j < kept && !near; ++j)
            near = (blobs[j].centre_px - blobs[i].centre_px).norm() < std::max(blobs[j].radius_px, blobs[i].radius_px);
        if (!near) blobs[kept++] = blobs[i];
    }
    blobs.resize(kept);
}

bool Detector::fit_small_target(ImageView image, std::size_t n_blobs, int max_layouts, const Deadline& deadline,
                                Detection& out) {
    const double k = target_.ring_inner_over_outer();
    blob_cccs_.clear();
    for (std::size_t q = 0; q < n_blobs; ++q) {
        const BlobCandidate& b = ring_blobs_[q];
        Ccc c;
        c.centre_px = c.centroid_px = b.centre_px;
        Eigen::Vector2d xy;
        if (!camera_.normalized_from_pixel(b.centre_px, xy)) continue;
        c.centre_ideal_px = Eigen::Vector2d(camera_.fx * xy.x() + camera_.cx, camera_.fy * xy.y() + camera_.cy);
        c.outer.centre = c.inner.centre = c.centre_ideal_px;
        c.outer.semi_major = c.outer.semi_minor = b.radius_px;
        c.inner.semi_major = c.inner.semi_minor = k * b.radius_px;
        c.from_symmetry = true;  // sizes only roughly known: the five must agree with each other
        c.profile.rays = 0;
        c.ring_component = c.hole_component = UINT32_MAX;
        blob_cccs_.push_back(c);
    }
    if (blob_cccs_.size() < static_cast<std::size_t>(kTargetPoints)) return false;
    // The layout at the blobs' centres, which are a pixel off at worst: looser than solve()'s.
    TargetParams loose = params_.target;
    loose.p5_tolerance_rel = std::max(loose.p5_tolerance_rel, 0.7);
    loose.max_size_mismatch = std::max(loose.max_size_mismatch, 0.4);
    // The layouts that fit best, then ranked with the five blobs' ring correlation too: among
    // many blobs, clutter forms layouts as well as the target does, but of poorer rings.
    std::array<TargetMatch, kSmallLayoutsRanked> layouts{};
    const int n_found = find_affine_target_matches(blob_cccs_, target_, loose, layouts, deadline);
    for (int m = 0; m < n_found; ++m)
        for (int i = 0; i < kTargetPoints; ++i)
            layouts[m].score += 1.0 - ring_blobs_[static_cast<std::size_t>(layouts[m].ccc[i])].score;
    std::sort(layouts.begin(), layouts.begin() + n_found,
              [](const TargetMatch& a, const TargetMatch& b) { return a.score < b.score; });
    const int n_layouts = std::min(max_layouts, n_found);
    for (int m = 0; m < n_layouts && !deadline.passed() && !deadline_.passed(); ++m) {
        std::array<Eigen::Vector2d, kTargetPoints> rough;
        for (int i = 0; i < kTargetPoints; ++i)
            rough[i] = blob_cccs_[static_cast<std::size_t>(layouts[m].ccc[i])].centre_px;
        PlanarPose guess;
        if (!estimate_planar_pose(camera_, target_.points_mm, rough, params_.pose, guess)) continue;
        if (guess.rms_px > 1.5 || !faces_the_camera(guess.T_camera_target)) continue;
        if (fit_small_from(image, guess, out)) return true;
    }
    return false;
}

bool Detector::fit_small_from(ImageView image, const PlanarPose& guess, Detection& out) {
    const double k = target_.ring_inner_over_outer();
    const double noise = threshold_.last_noise_sigma();
    // Rings a few pixels across barely show the card's tilt: the layout's two poses (IPPE's
    // minima) may both fit. Both are fitted; where they explain the pixels alike, the
    // orientation is not known and nothing is reported.
    TargetRingsFit fit, other;
    const bool ok = rings_fit_.fit(image, guess.T_camera_target, noise, TargetRingsLimits{}, fit);
    const bool other_ok =
        guess.distinct_minima && rings_fit_.fit(image, guess.alternative, noise, TargetRingsLimits{}, other);
    if (!ok && !other_ok) return false;
    if (ok && other_ok) {
        const double angle_deg = rotation_angle_between(fit.T_camera_target.linear(), other.T_camera_target.linear()) *
                                 180.0 / std::numbers::pi;
        if (angle_deg > kSamePoseDeg && std::abs(fit.cost - other.cost) < kPoseEvidenceSigma2 * noise * noise)
            return false;
        if (other.cost < fit.cost) fit = other;
    } else if (other_ok) {
        if (other.cost > fit.cost + kPoseEvidenceSigma2 * noise * noise && fit.cost > 0.0)
            return false;  // the better one failed a check
        fit = other;
    } else if (guess.distinct_minima && other.cost > 0.0 &&
               other.cost < fit.cost + kPoseEvidenceSigma2 * noise * noise) {
        return false;  // the other pose fits as well, though a check refused it
    }
    // A far, small target's orientation may be too uncertain to show: 3σ within 5°.
    if (fit.rotation_sigma_deg > kMaxSmallRotationSigmaDeg) return false;
    std::array<Ccc, kTargetPoints> five;
    for (int i = 0; i < kTargetPoints; ++i) {
        Ccc& c = five[i];
        c.centre_px = c.centroid_px = fit.centre_px[i];
        Eigen::Vector2d xy;
        if (!camera_.normalized_from_pixel(fit.centre_px[i], xy)) return false;
        c.centre_ideal_px = Eigen::Vector2d(camera_.fx * xy.x() + camera_.cx, camera_.fy * xy.y() + camera_.cy);
        c.outer = fit.outer[i];  // a ring this small has the same shape in ideal coordinates
        c.outer.centre = c.centre_ideal_px;
        c.inner = c.outer;
        c.inner.semi_major *= k;
        c.inner.semi_minor *= k;
        c.dark_level = fit.background[i] - fit.darkness[i];
        c.bright_level = fit.background[i];
        c.from_symmetry = true;  // measured without a threshold; no streak
        c.profile.rays = 0;
        c.ring_component = c.hole_component = UINT32_MAX;
    }
    // The same checks as every other path: layout, pose fit, the card clear of other rings.
    if (!solve(five, out, symmetric_cccs_)) return false;
    last_cccs_ = {out.cccs.data(), out.cccs.size()};
    out.symmetric = true;
    return true;
}

bool Detector::fit_small_on_cards(ImageView image, const Deadline& deadline, Detection& out) {
    const int n_cards =
        find_card_quads(image, camera_, threshold_.last_noise_sigma(), CardOutlineLimits{}, card_scratch_, cards_);
    Eigen::Vector2d lo, hi;
    target_.centres_rectangle_mm(target_.card_margin_mm, lo, hi);
    // P1 P2 P3 P4's order (clockwise in the image): the long sides first and third.
    const std::array<Eigen::Vector3d, 4> card_mm{
        Eigen::Vector3d(lo.x(), lo.y(), 0.0), Eigen::Vector3d(hi.x(), lo.y(), 0.0),
        Eigen::Vector3d(hi.x(), hi.y(), 0.0), Eigen::Vector3d(lo.x(), hi.y(), 0.0)};
    for (int q = 0; q < n_cards && !deadline.passed() && !deadline_.passed(); ++q) {
        const std::array<Eigen::Vector2d, 4>& c = cards_[static_cast<std::size_t>(q)].corners_px;
        const double first = (c[0] - c[1]).norm() + (c[2] - c[3]).norm();
        const double second = (c[1] - c[2]).norm() + (c[3] - c[0]).norm();
        // The card's long sides look longer unless it is steeply tilted about them: those
        // assignments first, the others only where the sides look alike.
        const int start = first >= second ? 0 : 1;
        const int n_shifts =
            std::max(first, second) < CardOutlineLimits{}.sides_alike * std::min(first, second) ? 4 : 2;
        for (int t = 0; t < n_shifts && !deadline_.passed(); ++t) {
            const int shift = (start + (t % 2) * 2 + t / 2) % 4;
            std::array<Eigen::Vector2d, 4> corners;
            for (int i = 0; i < 4; ++i)
                corners[static_cast<std::size_t>(i)] = c[static_cast<std::size_t>((i + shift) % 4)];
            PlanarPose guess;
            if (!estimate_planar_pose(camera_, card_mm, corners, params_.pose, guess)) continue;
            if (guess.rms_px > 3.0 || !faces_the_camera(guess.T_camera_target)) continue;
            // The corners only start it: the card's whole outline gives the pose.
            const CardQuad& quad = cards_[static_cast<std::size_t>(q)];
            if (!fit_card_pose(camera_, card_mm, quad, shift, card_pose_scratch_, guess.T_camera_target)) continue;
            if (!faces_the_camera(guess.T_camera_target)) continue;
            // Each ring is then looked for where the card puts it (a pixel or two off: the
            // card's few edge pixels leave its scale a few % unsure), and the five found start
            // the joint fit; the card's own pose, if they do not.
            std::array<Eigen::Vector2d, kTargetPoints> found;
            for (int i = 0; i < kTargetPoints; ++i) {
                const Eigen::Vector3d X = guess.T_camera_target * target_.points_mm[static_cast<std::size_t>(i)];
                const Eigen::Vector2d at = camera_.project(X);
                const double radius_px = camera_.fx * target_.ring_outer_radius_mm() / X.z();
                std::size_t scale = 0;  // the nearest template's
                for (std::size_t r = 1; r < kRadii.size(); ++r)
                    if (std::abs(kRadii[r] - radius_px) < std::abs(kRadii[scale] - radius_px)) scale = r;
                best_ring_correlation(image, scale, at, kCardRingReachPx, found[static_cast<std::size_t>(i)]);
            }
            PlanarPose rings;
            if (estimate_planar_pose(camera_, target_.points_mm, found, params_.pose, rings) && rings.rms_px < 1.5 &&
                faces_the_camera(rings.T_camera_target) && fit_small_from(image, rings, out))
                return true;
            // Else the rings where the card's pose puts them, as a layout: its two planar poses
            // (a far card's tilt is as ambiguous as its rings') are both fitted, as the blobs' are.
            std::array<Eigen::Vector2d, kTargetPoints> placed;
            for (int i = 0; i < kTargetPoints; ++i)
                placed[static_cast<std::size_t>(i)] =
                    camera_.project(guess.T_camera_target * target_.points_mm[static_cast<std::size_t>(i)]);
            PlanarPose layout;
            if (estimate_planar_pose(camera_, target_.points_mm, placed, params_.pose, layout) &&
                faces_the_camera(layout.T_camera_target) && fit_small_from(image, layout, out))
                return true;
        }
    }
    return false;
}

bool Detector::detect_symmetric(ImageView image, Detection& out) {
    const auto comps = components_.components();
    const double k = target_.ring_inner_over_outer();
    order_smeared_components(image);
    if (deadline_.passed()) return false;
    blob_candidates(image);
    symmetric_cccs_.clear();
    // First, in a share of the budget, a target too small and dim for the measurement below
    // (issue 11): its five rings fitted together. A share, because smeared rings need the rest.
    const bool small_possible = !(hint_.recent_ring_radius_px > kRecentlyLargerThanSmall * kRadii.back());
    bool small_done = !small_possible;
    if (small_possible && !deadline_.passed()) {
        rank_ring_blobs(image);
        const Deadline share(params_.ccc.time_budget_ms > 0.0 ? kSmallTargetShare * params_.ccc.time_budget_ms : 0.0);
        if (fit_small_on_cards(image, share, out)) return true;
        if (fit_small_target(image, std::min(ring_blobs_.size(), kMaxLayoutBlobs), 16, share, out)) return true;
        small_done = !share.expired();
    }
    // The operator's contrast control holds here too: a threshold pushed below the rings'
    // grey (a negative offset) asks for rings at least that much darker than their card.
    BlurredRingLimits limits;
    limits.min_darkness = std::max(limits.min_darkness, double(-params_.threshold.threshold_offset));
    std::array<SymmetryRetry, 16> retries{};
    int n_retries = 0;
    const std::size_t limit = static_cast<std::size_t>(params_.ccc.symmetry_candidates);
    const std::size_t n_components = std::min(symmetric_order_.size(), limit);
    const std::size_t n_blobs = std::min(blobs_.size(), limit);
    if (n_components + n_blobs < static_cast<std::size_t>(kTargetPoints)) return false;
    // Components first (smeared rings), then the blobs (small faint ones), up to `limit` each.
    for (std::size_t q = 0; q < n_components + n_blobs && !deadline_.passed(); ++q) {
        BlurredRingGuess guess;
        guess.inner_over_outer = k;
        double radius = 0.0;
        std::uint32_t index = UINT32_MAX;
        if (q < n_components) {
            index = symmetric_order_[q].second;
            if (!guess_from_component(comps[index], k, guess, radius)) continue;
        } else {
            const BlobCandidate& b = blobs_[q - n_components];
            bool known = false;  // already measured from a component
            for (const Ccc& other : symmetric_cccs_)
                known = known || (other.centre_px - b.centre_px).norm() < other.outer.semi_major;
            if (known) continue;
            radius = b.radius_px;
            guess.centre_px = b.centre_px;
            guess.uncertainty_px = 0.5 * radius + 1.0;
        }
        BlurredRing ring;
        if (!measure_at_its_size(symmetry_, image, limits, guess, radius, ring)) {
            if (n_retries < static_cast<int>(retries.size()))
                retries[static_cast<std::size_t>(n_retries++)] = {guess, radius, index};
            continue;
        }
        Ccc ccc;
        if (!ccc_from_blurred_ring(camera_, ring, radius, k, ccc)) continue;
        ccc.streak_px = ring.streak_px;
        ccc.ring_component = index;
        // One ring measured twice (two fragments of a smear) counts once.
        if (any_within(symmetric_cccs_, ccc.centre_px, 0.5 * radius)) continue;
        symmetric_cccs_.push_back(ccc);
        // Done as soon as five of them make the target (the largest components come first, and
        // the target's rings are usually among them); a long list is solved once, at the end.
        const std::size_t n = symmetric_cccs_.size();
        if (n >= static_cast<std::size_t>(kTargetPoints) && n <= kEarlySolveCccs &&
            solve(symmetric_cccs_, out, last_cccs_)) {
            last_cccs_ = {symmetric_cccs_.data(), symmetric_cccs_.size()};
            out.symmetric = true;
            return true;
        }
    }
    if (symmetric_cccs_.size() >= 2 && symmetric_cccs_.size() < static_cast<std::size_t>(kTargetPoints) + 4)
        retry_with_common_streak(image, limits,
                                 std::span<SymmetryRetry>(retries.data(), static_cast<std::size_t>(n_retries)));
    // The threshold path's CCCs (still in last_cccs_) are evidence too: a sharp ring on the card.
    if (symmetric_cccs_.size() >= static_cast<std::size_t>(kTargetPoints) && solve(symmetric_cccs_, out, last_cccs_)) {
        last_cccs_ = {symmetric_cccs_.data(), symmetric_cccs_.size()};
        out.symmetric = true;
        return true;
    }
    // Where its share ran out and time is left, the small target's remaining layouts.
    if (small_done || deadline_.passed()) return false;
    return fit_small_target(image, std::min(ring_blobs_.size(), kMaxLayoutBlobs), 16, Deadline{}, out);
}

void Detector::order_smeared_components(ImageView image) {
    // Candidates: dark components of a ring's size; the smeared ones (a stadium) first.
    const auto comps = components_.components();
    symmetric_order_.clear();
    for (std::uint32_t i = 0; i < comps.size(); ++i) {
        const Component& c = comps[i];
        if (!c.dark || c.area < params_.components.min_ring_area_px) continue;
        if (c.touches_border(image.width, image.height)) continue;
        const int w = c.x_max - c.x_min + 1, h = c.y_max - c.y_min + 1;
        if (w < 4 || h < 4 || w > kMaxWindowPx / 2 || h > kMaxWindowPx / 2) continue;
        // A ring's band, smeared or not, covers a good part of its box (not a thin curve or a frame).
        if (double(c.area) < 0.2 * w * h) continue;
        symmetric_order_.emplace_back(-double(c.area), i);
    }
    std::sort(symmetric_order_.begin(), symmetric_order_.end());
}

void Detector::retry_with_common_streak(ImageView image, const BlurredRingLimits& limits,
                                        std::span<SymmetryRetry> retries) {
    // The target's rings share one streak: candidates refused on their own streak estimate
    // (a smeared card corner lengthens it) are measured again with the others' median.
    const double k = target_.ring_inner_over_outer();
    const Eigen::Vector2d common = median_streak(symmetric_cccs_);
    for (std::size_t ri = 0; ri < retries.size() && !deadline_.passed(); ++ri) {
        SymmetryRetry& r = retries[ri];
        r.guess.streak_px = common;
        BlurredRing ring;
        if (!symmetry_.measure(image, r.guess, limits, ring)) continue;
        if (any_within(symmetric_cccs_, ring.centre_px, 0.5 * r.radius) ||
            symmetric_cccs_.size() >= symmetric_cccs_.capacity())
            continue;
        Ccc ccc;
        if (!ccc_from_blurred_ring(camera_, ring, r.radius, k, ccc)) continue;
        ccc.streak_px = common;
        ccc.ring_component = r.component;
        symmetric_cccs_.push_back(ccc);
    }
}

bool Detector::card_is_clear(std::span<const Ccc> cccs, std::span<const Ccc> five,
                             const Transform& T_camera_target) const {
    // The rings' rectangle on the target plane, grown by one ring diameter.
    Eigen::Vector2d lo, hi;
    target_.centres_rectangle_mm(target_.ring_outer_diameter_mm, lo, hi);
    const Eigen::Matrix3d R_target_camera = T_camera_target.linear().transpose();
    const Eigen::Vector3d origin = -(R_target_camera * T_camera_target.translation());  // camera centre, target frame
    double mean_radius = 0.0;
    for (const Ccc& f : five) mean_radius += ring_radius_px(f) / kTargetPoints;
    for (const Ccc& c : cccs) {
        // Only rings of the five's size count (not, say, the card's own outline around its face),
        // and only rings with a hole or a measured symmetry: the threshold path's hole-less
        // blobs include stray ones on a blank card.
        if (!c.from_symmetry && c.hole_component == UINT32_MAX) continue;
        const double radius = ring_radius_px(c);
        if (radius < 0.5 * mean_radius || radius > 2.0 * mean_radius) continue;
        bool one_of_five = false;  // the same ring, measured by the other path
        for (const Ccc& f : five)  // a smear's fragments lie along its streak
            one_of_five =
                one_of_five || (c.centre_px - f.centre_px).norm() < ring_radius_px(f) + 0.5 * f.streak_px.norm();
        if (one_of_five) continue;
        Eigen::Vector2d xy;
        if (!camera_.normalized_from_pixel(c.centre_px, xy)) continue;
        const Eigen::Vector3d ray = R_target_camera * Eigen::Vector3d(xy.x(), xy.y(), 1.0);
        if (!(std::abs(ray.z()) > 1e-12)) continue;
        const double s = -origin.z() / ray.z();
        if (!(s > 0.0)) continue;
        const Eigen::Vector2d on_plane = (origin + s * ray).head<2>();
        if ((on_plane.array() >= lo.array()).all() && (on_plane.array() <= hi.array()).all()) return false;
    }
    return true;
}

bool Detector::solve(std::span<const Ccc> cccs, Detection& out, std::span<const Ccc> others) {
    const auto t0 = Clock::now();
    out.found = false;
    if (static_cast<int>(cccs.size()) < kTargetPoints) {
        out.reason = cccs.empty() ? "no CCC in view" : "fewer than five CCCs in view";
        out.times.target_us = us_since(t0, Clock::now());
        return false;
    }
    const int matches = find_target_matches(cccs, target_, params_.target, matches_, deadline_);
    const auto t1 = Clock::now();
    out.times.target_us = us_since(t0, t1);
    if (matches == 0) {
        out.reason = "no five CCCs form the target";
        out.times.pose_us = 0.0;
        return false;
    }
    out.reason = "the target's pose does not fit its points";
    for (int k = 0; k < matches; ++k) {
        std::array<Eigen::Vector2d, kTargetPoints> pts;
        for (int i = 0; i < kTargetPoints; ++i) pts[i] = cccs[matches_[k].ccc[i]].centre_px;
        PlanarPose pose;
        if (!estimate_planar_pose(camera_, target_.points_mm, pts, params_.pose, pose)) continue;
        // A good correspondence fits to a small fraction of a pixel; allow more for large
        // (blurred, near) rings whose centres are harder.
        double mean_radius = 0.0;
        for (int i = 0; i < kTargetPoints; ++i) {
            const Ccc& c = cccs[matches_[k].ccc[i]];
            mean_radius += ring_radius_px(c) / kTargetPoints;
        }
        if (pose.rms_px > params_.target.max_reprojection_rms_px + 0.02 * mean_radius) continue;
        if (!faces_the_camera(pose.T_camera_target)) continue;
        std::array<Ccc, kTargetPoints> five;
        for (int i = 0; i < kTargetPoints; ++i) five[i] = cccs[matches_[k].ccc[i]];
        if (!card_is_clear(cccs, five, pose.T_camera_target) || !card_is_clear(others, five, pose.T_camera_target))
            continue;
        out.found = true;
        out.reason = "";
        out.points_px = pts;
        out.cccs = five;
        out.pose = pose;
        break;
    }
    out.times.pose_us = us_since(t1, Clock::now());
    return out.found;
}

}  // namespace teleaid
